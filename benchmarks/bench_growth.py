"""How the pipeline's stages grow with the tree: symbolic build, C emission, compile.

Usage:

    python benchmarks/bench_growth.py [--robots talos_left_arm,talos_reduced,talos_full,tiago_dual]

For each robot (example-robot-data): the joints, the (joint, movable ancestor or itself)
pairs that the O(n²) outputs grow with, the time of the symbolic build
(``pipeline.build_symbolic``) and of the C emission (``codegen.generate``) in this process,
the CasADi instructions emitted, the C size, and the loader's compile of that C into an empty
cache (``cache.compile_cached`` with the manifest's flags: wall time and the compilers' CPU
time, user + system). The load average is printed before and after.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from armdyn.derive import cache, cemit, codegen  # noqa: E402
from armdyn.derive.loader import compile_flags  # noqa: E402
from armdyn.derive.pipeline import DeriveOptions, build_symbolic  # noqa: E402
from armdyn.derive.reader import load_tree  # noqa: E402
from helpers import example_robot_urdf  # noqa: E402

FILES = {
    "panda": "panda.urdf",
    "talos_left_arm": "talos_left_arm.urdf",
    "baxter": "baxter.urdf",
    "talos_reduced": "talos_reduced.urdf",
    "talos_full": "talos_full_v2.urdf",
    "romeo": "romeo.urdf",
    "tiago": "tiago.urdf",
    "tiago_dual": "tiago_dual.urdf",
}


def _pairs(tree) -> int:
    depth: list[int] = []
    for b in tree.bodies:
        depth.append(1 + (depth[b.parent] if b.parent >= 0 else 0))
    return sum(depth)


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="talos_left_arm,talos_reduced,talos_full,tiago_dual")
    args = parser.parse_args()
    print(f"load average (1 min) at the start: {os.getloadavg()[0]:.1f}")
    print(
        "| robot | joints | pairs | build s | emit s | CSE instructions | C KiB | parts | "
        "compile wall s | compile CPU s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in args.robots.split(","):
        options = DeriveOptions(inertia="warn")
        tree = load_tree(example_robot_urdf(FILES[name]), inertia="warn")
        t0 = time.perf_counter()
        model = build_symbolic(tree, options)
        t1 = time.perf_counter()
        code = codegen.generate(model, "robot", f"{name}.urdf", options)
        t2 = time.perf_counter()
        text = code.sources["robot.c"]
        n_instr = sum(
            cemit.with_cse(getattr(model, k)).n_instructions()
            for k in ("regressor", "mass_matrix", "coriolis", "gravity", "torque")
        )
        parts = code.manifest.c_files.parts
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp) / "robot"
            folder.mkdir()
            for fname, content in code.sources.items():
                (folder / fname).write_text(content)
            os.environ["ARMDYN_CACHE"] = str(Path(tmp) / "cache")
            flags, part_flags = compile_flags(code.manifest)
            c0, w0 = _cpu(), time.perf_counter()
            cache.compile_cached(
                [folder / "robot.c"],
                [folder / "robot.h"],
                folder,
                "librobot.so",
                flags,
                folder,
                "",
                parts=parts,
                part_flags=part_flags,
            )
            wall, cpu = time.perf_counter() - w0, _cpu() - c0
        print(
            f"| {name} | {tree.nv} | {_pairs(tree)} | {t1 - t0:.2f} | {t2 - t1:.2f} | "
            f"{n_instr:,} | {len(text) // 1024:,} | {parts} | {wall:.1f} | {cpu:.1f} |",
            flush=True,
        )
        assert re.search(r"ARMDYN_PART == 1\b", text)
    print(f"load average (1 min) at the end: {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
