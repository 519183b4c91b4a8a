"""Floating-base robots (``--root free-flyer``): derive time by phase and verify's errors.

Usage:

    python benchmarks/bench_floating.py [--robots solo12,anymal,go1,talos_full,icub]
                                        [--states 20] [--root free-flyer|fixed]

For each robot of example-robot-data, in a fresh compile cache: the symbolic build
(``load_tree`` + ``build_model``), the C emission (``generate_code``), the compile check and
write (``write_folder`` with the loader's compile), then ``armdyn verify`` of the folder
against Pinocchio's ``JointModelFreeFlyer`` model with ``--states`` random states (random
unit quaternions). Times are wall-clock on a shared machine: the load average is printed at
the start and the end; compare phases within one run, not across runs.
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

from helpers import example_robot_urdf  # noqa: E402

ROBOTS = {
    "solo12": "solo12.urdf",
    "anymal": "anymal.urdf",
    "go1": "go1.urdf",
    "talos_full": "talos_full_v2.urdf",
    "icub": "icub.urdf",
}
ROWS = ("m_positive_definite", "m_vs_crba", "skew", "yt_vs_pinocchio", "yt_vs_rnea", "fd_vs_aba")


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default=",".join(ROBOTS))
    parser.add_argument("--states", type=int, default=20)
    parser.add_argument(
        "--root",
        default="free-flyer",
        choices=("free-flyer", "fixed"),
        help="fixed: the same robots bolted down, for the time ratio",
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["ARMDYN_CACHE"] = str(Path(tmp) / "cache")
        from armdyn.atomic_write import write_folder
        from armdyn.derive.loader import compile_library
        from armdyn.derive.manifest import MANIFEST_FILE
        from armdyn.derive.pipeline import DeriveOptions, build_symbolic, generate_code
        from armdyn.derive.reader import load_tree
        from armdyn.derive.verify import run_checks

        print(f"load average (1, 5, 15 min) at the start: {_load()} ({os.cpu_count()} cores)")
        print(
            f"{'robot':<11} {'nq':>3} {'nv':>3} {'build s':>8} {'emit s':>7} {'cc s':>6} "
            f"{'total s':>8} {'verify s':>9}  " + "  ".join(f"{r:>19}" for r in ROWS)
        )
        options = DeriveOptions(root=args.root, inertia="warn")
        for key in args.robots.split(","):
            urdf = example_robot_urdf(ROBOTS[key])
            t0 = time.perf_counter()
            tree = load_tree(urdf, inertia="warn", root=args.root)
            sym = build_symbolic(tree, options)
            t1 = time.perf_counter()
            code = generate_code(urdf, key, options=options, model=sym)
            t2 = time.perf_counter()
            folder = write_folder(
                Path(tmp) / key, code.files, check=compile_library, marker=MANIFEST_FILE
            )
            t3 = time.perf_counter()
            report = run_checks(folder, n_states=args.states)
            t4 = time.perf_counter()
            errors = "  ".join(f"{report.check(r).error:19.3e}" for r in ROWS)
            print(
                f"{key:<11} {tree.nq:3d} {tree.nv:3d} {t1 - t0:8.1f} {t2 - t1:7.1f} "
                f"{t3 - t2:6.1f} {t3 - t0:8.1f} {t4 - t3:9.1f}  {errors}  "
                f"{'passed' if report.passed else 'FAILED'}",
                flush=True,
            )
        print(f"load average at the end: {_load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
