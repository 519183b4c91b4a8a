"""Coupled mimic joints (``--mimic couple``) against the independent model: size and speed.

Usage:

    python benchmarks/bench_mimic.py [--robots panda,pr2] [--no-callgrind]

For each example-robot-data robot with mimic joints: derive it twice into a temporary
folder (``--mimic independent`` and ``couple``; wall time of each derive, the C file's
size), then time the compiled entry points of both libraries with ``benchmarks/harness.py``
(the fastest block; with callgrind, instructions per call): the independent model's in one
process with their Pinocchio peers on its full model (``computeJointTorqueRegressor``,
``crba``, ``rnea``, alternating blocks), the coupled model's in a second.
Times are wall-clock on a shared machine (the load average is printed at the start and the
end): compare the ratios, and the instruction counts, which do not wander.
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
from benchmarks.timing import HEADLINE  # noqa: E402
from helpers import example_robot_urdf  # noqa: E402

ROBOTS = {"panda": "panda.urdf", "pr2": "pr2.urdf", "tiago_pro": "tiago_pro.urdf"}
FUNCTIONS = ("regressor", "mass_matrix", "torque")


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="panda,pr2")
    parser.add_argument("--no-callgrind", action="store_true")
    args = parser.parse_args()
    from armdyn.derive import DeriveOptions, derive

    print(f"load average at start: {_load()}")
    with tempfile.TemporaryDirectory(prefix="armdyn-bench-mimic-") as tmp:
        for key in args.robots.split(","):
            urdf = example_robot_urdf(ROBOTS[key])
            results = {}
            for mode in ("independent", "couple"):
                t0 = time.perf_counter()
                manifest = derive(
                    urdf, out=Path(tmp) / mode, options=DeriveOptions(mimic=mode, inertia="warn")
                )
                seconds = time.perf_counter() - t0
                size = (manifest.folder / f"{manifest.name}.c").stat().st_size
                results[mode] = (manifest, seconds, size)
            timed = {
                mode: run(
                    urdf,
                    results[mode][0].folder,
                    callgrind=not args.no_callgrind,
                    functions=FUNCTIONS,
                    pinocchio=(mode == "independent"),
                )
                for mode in ("independent", "couple")
            }
            pin = timed["independent"]["functions"]
            print(
                f"\n{key}: {results['independent'][0].nv} joints -> "
                f"{results['couple'][0].nv} coordinates"
            )
            print(f"{'':24}{'independent':>14}{'couple':>14}{'couple/indep.':>15}")
            d_i, d_c = results["independent"][1], results["couple"][1]
            print(f"{'derive s':24}{d_i:14.2f}{d_c:14.2f}{d_c / d_i:15.2f}")
            s_i, s_c = results["independent"][2], results["couple"][2]
            print(f"{'C file KB':24}{s_i / 1e3:14.0f}{s_c / 1e3:14.0f}{s_c / s_i:15.2f}")
            for fn in FUNCTIONS:
                a = timed["independent"]["functions"].get(f"armdyn_{fn}")
                b = timed["couple"]["functions"].get(f"armdyn_{fn}")
                if a is None or b is None:
                    continue
                print(
                    f"{fn + ' ns':24}{a[HEADLINE]:14.1f}{b[HEADLINE]:14.1f}"
                    f"{b[HEADLINE] / a[HEADLINE]:15.2f}"
                )
                ia, ib = a.get("instructions_per_call"), b.get("instructions_per_call")
                if ia and ib:
                    print(f"{fn + ' instr':24}{ia:14.0f}{ib:14.0f}{ib / ia:15.2f}")
            for label in ("pinocchio_regressor", "pinocchio_rnea"):
                if label in pin:
                    print(f"{label + ' ns (full)':24}{pin[label][HEADLINE]:14.1f}")
    print(f"\nload average at end: {_load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
