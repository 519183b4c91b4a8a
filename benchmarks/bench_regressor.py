"""The README's speed table: generated regressors against Pinocchio's, in the same run.

Usage (prerequisites in benchmarks/README.md):

    python benchmarks/bench_regressor.py [--out benchmarks/results.md] [--no-callgrind]

For arm3 (standard and base parameters, plus the hand-written closed form of the corrected
Eq. 12 as the floor), UR5 (standard, base) and Panda (standard): time per call of
``NAME_regressor`` and of Pinocchio's C++ ``computeJointTorqueRegressor`` (median of blocks,
both -O3), callgrind instructions per call, and derive + compile time and C size.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from armdyn.derive.loader import compile_library  # noqa: E402
from armdyn.derive.manifest import Manifest  # noqa: E402
from armdyn.derive.pipeline import DeriveOptions, derive  # noqa: E402
from conftest import example_robot_urdf  # noqa: E402

from benchmarks.harness import run  # noqa: E402

CASES = [
    ("arm3", ROOT / "urdf" / "arm3.urdf", "standard"),
    ("arm3", ROOT / "urdf" / "arm3.urdf", "base"),
    ("ur5", "ur5_robot.urdf", "standard"),
    ("ur5", "ur5_robot.urdf", "base"),
    ("panda", "panda.urdf", "standard"),
]


def _lumped_folder(tmp: Path) -> Path:
    """A folder the harness can load, holding the closed-form Eq. 12 regressor.

    Its manifest is arm3's with the six lumped parameters and the one hand-written entry
    point, written through ``derive.manifest.Manifest`` like any generated folder's.
    """
    from armdyn.derive.eq12 import LUMPED_NAMES, lumped_params

    folder = tmp / "arm3_lumped"
    folder.mkdir()
    sources = {f: (ROOT / "benchmarks" / f).read_bytes()
               for f in ("arm3_lumped.c", "arm3_lumped.h")}
    for fname, data in sources.items():
        (folder / fname).write_bytes(data)
    arm3 = Manifest.read(ROOT / "generated" / "arm3")
    layouts = {"regressor": {**arm3.layouts["regressor"], "shape": [3, 6]},
               **{k: arm3.layouts[k] for k in ("q", "dq", "v", "a")}}
    dataclasses.replace(
        arm3, name="arm3_lumped", command="hand-written: benchmarks/arm3_lumped.c",
        n_params=6, params="lumped Eq. 12", param_names=list(LUMPED_NAMES),
        theta=[float(x) for x in lumped_params()], base=None, friction=None,
        c_api={"regressor": "arm3_lumped_regressor"},
        c_files={"header": "arm3_lumped.h", "source": "arm3_lumped.c", "parts": 1},
        layouts=layouts, casadi_external={}).with_files(sources).write(folder)
    return folder


def _derive_cost(urdf: Path, params: str, tmp: Path) -> tuple[float, float, int]:
    """Seconds of derive (symbolic + C), of compiling, and bytes of C, in a fresh cache."""
    import os

    os.environ["ARMDYN_CACHE"] = str(tmp / f"cache-{urdf.stem}-{params}")
    t0 = time.perf_counter()
    folder = derive(urdf, out=tmp / f"gen-{params}", options=DeriveOptions(params=params)).folder
    total = time.perf_counter() - t0
    shutil.rmtree(os.environ["ARMDYN_CACHE"])
    t1 = time.perf_counter()
    compile_library(folder)
    compile_s = time.perf_counter() - t1
    size = sum(p.stat().st_size for p in folder.glob("*.c"))
    return total - compile_s, compile_s, size


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="also write the table to this file")
    parser.add_argument("--no-callgrind", action="store_true")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="armdyn-bench-") as tmp_s:
        tmp = Path(tmp_s)
        for robot, urdf, params in CASES:
            path = urdf if isinstance(urdf, Path) else example_robot_urdf(urdf)
            gen_s, cc_s, size = _derive_cost(path, params, tmp / robot)
            folder = tmp / robot / f"gen-{params}" / robot
            res = run(path, folder, callgrind=not args.no_callgrind, repeat=3)
            rows.append((robot, params, res, gen_s, cc_s, size))
            print(f"{robot} {params}: {res['ratios']}", file=sys.stderr)
        floor = run(ROOT / "urdf" / "arm3.urdf", _lumped_folder(tmp),
                    callgrind=not args.no_callgrind, repeat=3)
    lines = [f"Measured {datetime.date.today()} on {platform.processor() or platform.machine()}"
             f" ({_cpu()}), gcc -O3, median of 21 blocks, best of 3 runs.", "",
             "| robot | params | Y shape | armdyn ns | Pinocchio regressor ns | time ratio "
             "| armdyn instr | Pinocchio instr | instr ratio | derive s | compile s | C KiB |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for robot, params, res, gen_s, cc_s, size in rows:
        lines.append(_row(robot, params, res) + f" {gen_s:.2f} | {cc_s:.2f} | {size / 1024:.0f} |")
    lines.append(_row("arm3", "lumped Eq. 12 (hand-written floor)", floor) + " - | - | - |")
    text = "\n".join(lines)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")
    return 0


def _row(robot: str, params: str, res: dict) -> str:
    fa, fp = res["functions"]["armdyn_regressor"], res["functions"]["pinocchio_regressor"]
    ia, ip = fa.get("instructions_per_call"), fp.get("instructions_per_call")
    instr = f"{ia:.0f} | {ip:.0f} | {ia / ip:.3f}x" if ia and ip else "- | - | -"
    return (f"| {robot} | {params} | {fa['shape']} | {fa['ns_per_call']:.1f} | "
            f"{fp['ns_per_call']:.1f} | {fa['ns_per_call'] / fp['ns_per_call']:.3f}x | {instr} |")


def _cpu() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return "unknown CPU"
    for line in out.splitlines():
        if line.startswith("Model name:"):
            return line.split(":", 1)[1].strip() + ", 2 cores"
    return "unknown CPU"


if __name__ == "__main__":
    sys.exit(main())
