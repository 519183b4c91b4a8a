"""The regressor's two forms (``--regressor-form unrolled|loops``) against Pinocchio, by tree size.

Usage:

    python benchmarks/bench_loops.py [--robots panda,baxter,talos_reduced,talos_full]
        [--repeat 3] [--callgrind] [--params standard|base]

For each example-robot-data robot: derive it twice into a temporary folder (unrolled and
loops; wall time of each derive and the C file's size), then time ``NAME_regressor`` of each
library with ``benchmarks/harness.py`` (the library exactly as ``load()`` builds it) and
Pinocchio's ``computeJointTorqueRegressor`` in one process, in alternating blocks, the fastest
block of ``--repeat`` runs (with ``--params base``, Y_b against Pinocchio's standard Y, as
bench_regressor.py does). Fixed base only: the harness's Pinocchio driver has no free-flyer.
Prints the ratios against Pinocchio: issue 12's bar is loops <= 0.25x at
32 and 44 joints (Talos reduced and full). The load average is printed at the start and the
end; times on a shared machine wander, ratios much less.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

from benchmarks.harness import run  # noqa: E402
from benchmarks.machine import machine_line  # noqa: E402
from benchmarks.timing import HEADLINE  # noqa: E402
from helpers import example_robot_urdf  # noqa: E402

ROBOTS = {
    "panda": "panda.urdf",
    "baxter": "baxter.urdf",
    "pr2": "pr2.urdf",
    "talos_reduced": "talos_reduced.urdf",
    "talos_full": "talos_full_v2.urdf",
    "tiago": "tiago.urdf",
    "tiago_dual": "tiago_dual.urdf",
}
FORMS = ("unrolled", "loops")


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="panda,baxter,talos_reduced,talos_full")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--callgrind", action="store_true")
    parser.add_argument("--params", choices=("standard", "base"), default="standard")
    args = parser.parse_args()
    from armdyn.derive import DeriveOptions, derive

    print(machine_line())
    print(f"load average at start: {_load()}; --params {args.params}")
    print(
        "\n| robot | joints | form | derive s | C KiB | regressor ns | Pinocchio ns | ratio |"
        + (" instr | Pinocchio instr |" if args.callgrind else "")
    )
    print("|---|---|---|---|---|---|---|---|" + ("---|---|" if args.callgrind else ""))
    with tempfile.TemporaryDirectory(prefix="armdyn-bench-loops-") as tmp:
        for key in args.robots.split(","):
            urdf = example_robot_urdf(ROBOTS[key])
            for form in FORMS:
                t0 = time.perf_counter()
                manifest = derive(
                    urdf,
                    out=Path(tmp) / f"{key}-{form}",
                    options=DeriveOptions(regressor_form=form, inertia="warn", params=args.params),
                )
                seconds = time.perf_counter() - t0
                size = (manifest.folder / f"{manifest.name}.c").stat().st_size
                result = run(
                    urdf,
                    manifest.folder,
                    callgrind=args.callgrind,
                    functions=("regressor",),
                    repeat=args.repeat,
                )
                ours = result["functions"]["armdyn_regressor"]
                pin = result["functions"]["pinocchio_regressor"]
                ratio = ours[HEADLINE] / pin[HEADLINE]
                line = (
                    f"| {key} | {manifest.nv} | {form} | {seconds:.1f} | {size // 1024:,} | "
                    f"{ours[HEADLINE]:,.0f} | {pin[HEADLINE]:,.0f} | "
                    f"{ratio:.3f}x |"
                )
                if args.callgrind:
                    line += (
                        f" {ours.get('instructions_per_call', 0):,.0f} | "
                        f"{pin.get('instructions_per_call', 0):,.0f} |"
                    )
                print(line, flush=True)
    print(f"\nload average at the end: {_load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
