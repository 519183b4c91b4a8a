"""The loader's optimisation level: -O2 against -O3, on run time and on compile time.

Usage (prerequisites in benchmarks/README.md):

    python benchmarks/bench_flags.py [--robots ur5,panda,baxter] [--variants -O2,-O3]
        [--repeat 3] [--compiles 3] [--no-callgrind]

For each robot (standard parameters) and each variant, the library is built by the loader's
own code (``compile_library(folder, extra_flags)``: ``CFLAGS`` plus the variant, the last
``-O`` wins, two halves compiled at once and linked), into a fresh cache each time:
``--compiles`` builds per variant, alternating, the best wall and CPU (compiler processes'
user + system) seconds kept. Then its ``regressor``, ``mass_matrix``, ``coriolis`` and
``torque`` are timed with ``benchmarks/harness.py``'s ``measure``: every variant's library
opened by one driver process, all the functions of all variants in alternating blocks, the
fastest block of ``--repeat`` runs, and counted with callgrind; ``objdump`` says whether each
function's machine code is the same under both variants.
"""

from __future__ import annotations

import argparse
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from armdyn.derive.entry_points import entry_points  # noqa: E402
from armdyn.derive.loader import CFLAGS, compile_library  # noqa: E402
from armdyn.derive.pipeline import DeriveOptions, derive  # noqa: E402
from benchmarks.build import scratch_cache  # noqa: E402
from benchmarks.errors import HarnessError  # noqa: E402
from benchmarks.generated import load_generated, shipped_library  # noqa: E402
from benchmarks.harness import measure  # noqa: E402
from benchmarks.kernels import entry_point_kernel  # noqa: E402
from benchmarks.machine import machine_line  # noqa: E402
from benchmarks.timing import DEFAULT_BLOCKS, HEADLINE  # noqa: E402
from helpers import example_robot_urdf  # noqa: E402

ROBOTS = {
    "arm3": lambda: ROOT / "urdf" / "arm3.urdf",
    "ur5": lambda: example_robot_urdf("ur5_robot.urdf"),
    "panda": lambda: example_robot_urdf("panda.urdf"),
    "baxter": lambda: example_robot_urdf("baxter.urdf"),
    "talos": lambda: example_robot_urdf("talos_reduced.urdf"),
}


def functions(derivatives: bool) -> tuple[str, ...]:
    """Every entry point of a folder derived with or without ``--derivatives``."""
    return tuple(ep.key for ep in entry_points(derivatives))


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def compile_cost(folder: Path, extra: tuple[str, ...], cache: Path) -> tuple[float, float, int]:
    """(wall s, compiler CPU s, library bytes) of one loader build into the empty ``cache``."""
    with scratch_cache(cache):
        cpu0, t0 = _children_cpu(), time.perf_counter()
        lib = compile_library(folder, extra)
        wall, cpu = time.perf_counter() - t0, _children_cpu() - cpu0
        size = lib.stat().st_size
    shutil.rmtree(cache)
    return wall, cpu, size


def study(
    robot: str,
    variants: list[str],
    tmp: Path,
    repeat: int,
    compiles: int,
    callgrind: bool,
    derivatives: bool = False,
) -> dict[str, dict]:
    """Per variant: compile costs and the harness's per-function results."""
    urdf = ROBOTS[robot]()
    folder = derive(urdf, out=tmp / "gen", options=DeriveOptions(derivatives=derivatives)).folder
    extras = {v: tuple(v.split()) for v in variants}
    out: dict[str, dict] = {
        v: {"wall": [], "cpu": [], "size": 0, "functions": {}} for v in variants
    }
    for k in range(compiles):
        for v in variants:
            wall, cpu, size = compile_cost(folder, extras[v], tmp / f"cache-{k}")
            out[v]["wall"].append(wall)
            out[v]["cpu"].append(cpu)
            out[v]["size"] = size
    gen = load_generated(folder)
    timed = []
    for i, v in enumerate(variants):  # labels v0_regressor, v1_regressor, ...
        out[v]["library"] = shipped_library(gen, extras[v])
        timed += [
            replace(entry_point_kernel(gen, fn, out[v]["library"]), label=f"v{i}_{fn}")
            for fn in functions(derivatives)
        ]
    res = measure(
        timed,
        nv=gen.nv,
        nq=gen.nq,
        n_params=gen.n_params,
        theta=gen.theta,
        callgrind=callgrind,
        repeat=repeat,
    )
    for i, v in enumerate(variants):
        for fn in functions(derivatives):
            entry = res["functions"][f"v{i}_{fn}"]
            out[v]["functions"][fn] = {"ns": entry[HEADLINE]}
            if "instructions_per_call" in entry:
                out[v]["functions"][fn]["instr"] = entry["instructions_per_call"]
    name = gen.name
    for v in variants:
        out[v]["same_code"] = {
            fn: _code(out[v]["library"], f"{name}_{fn}")
            == _code(out[variants[0]]["library"], f"{name}_{fn}")
            for fn in functions(derivatives)
        }
    return out


def _code(library: Path, symbol: str) -> list[str] | None:
    """The instructions of ``symbol`` in ``library`` (``objdump -d``), addresses removed."""
    objdump = shutil.which("objdump")
    if objdump is None:
        return None
    text = subprocess.run(
        [objdump, "-d", "--no-show-raw-insn", str(library)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    body = text.split(f"<{symbol}>:\n", 1)[1].split("\n\n", 1)[0]
    return [
        re.sub(r"0x[0-9a-f]+|[0-9a-f]{4,} <[^>]*>", "", line.split(":", 1)[1]).strip()
        for line in body.splitlines()
    ]


def table(results: dict[str, dict[str, dict]], variants: list[str]) -> list[str]:
    """Markdown rows: per robot, compile costs and each function's ns and instructions."""
    base, alt = variants[0], variants[-1]
    lines = [f"| robot | what | {base} | {alt} | {alt} / {base} |", "|---|---|---|---|---|"]
    for robot, res in results.items():
        b, a = res[base], res[alt]
        rows = [
            ("compile wall s (best)", min(b["wall"]), min(a["wall"]), "{:.2f}"),
            ("compile CPU s (best)", min(b["cpu"]), min(a["cpu"]), "{:.2f}"),
            ("library KiB", b["size"] / 1024, a["size"] / 1024, "{:.0f}"),
        ]
        for fn in b["functions"]:
            fb, fa = b["functions"][fn], a["functions"][fn]
            rows.append((f"{fn} ns", fb["ns"], fa["ns"], "{:.1f}"))
            if "instr" in fb and "instr" in fa:
                rows.append((f"{fn} instructions", fb["instr"], fa["instr"], "{:,.0f}"))
        for what, x, y, fmt in rows:
            lines.append(f"| {robot} | {what} | {fmt.format(x)} | {fmt.format(y)} | {y / x:.2f}x |")
        same = [fn for fn, ok in a["same_code"].items() if ok]
        lines.append(
            f"| {robot} | identical machine code ({alt} vs {base}) | | | "
            f"{', '.join(same) or 'none'} |"
        )
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="ur5,panda,baxter")
    parser.add_argument(
        "--variants",
        default="-O2,-O3",
        help="flags appended to the loader's CFLAGS, comma-separated; the "
        "first is the baseline (default -O2,-O3)",
    )
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--compiles", type=int, default=3)
    parser.add_argument("--no-callgrind", action="store_true")
    parser.add_argument(
        "--derivatives", action="store_true", help="derive with --derivatives and time those too"
    )
    argv = sys.argv[1:]
    for i, arg in enumerate(argv[:-1]):  # argparse would read "-O2,-O3" as an option
        if arg == "--variants":
            argv[i : i + 2] = [f"--variants={argv[i + 1]}"]
            break
    args = parser.parse_args(argv)
    variants = args.variants.split(",")
    results = {}
    try:
        with tempfile.TemporaryDirectory(prefix="armdyn-bench-flags-") as tmp_s:
            for robot in args.robots.split(","):
                tmp = Path(tmp_s) / robot
                results[robot] = study(
                    robot,
                    variants,
                    tmp,
                    args.repeat,
                    args.compiles,
                    not args.no_callgrind,
                    args.derivatives,
                )
                print(f"{robot}: done", file=sys.stderr)
    except (HarnessError, KeyError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(
        f"{machine_line()}; loader CFLAGS {' '.join(CFLAGS)} plus the variant; driver "
        f"-O3 -DNDEBUG; one process per robot, every variant's functions in "
        f"{DEFAULT_BLOCKS} alternating blocks, the fastest block of {args.repeat} runs; "
        f"compile: best of {args.compiles} builds into an empty cache.\n"
    )
    print("\n".join(table(results, variants)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
