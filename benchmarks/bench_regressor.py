"""The README's speed table: the shipped library against Pinocchio, in C and from Python.

Usage (prerequisites in benchmarks/README.md):

    python benchmarks/bench_regressor.py [--readme] [--out benchmarks/results.md]
        [--no-callgrind]

For arm3 (standard and base parameters, plus the hand-written closed form of the corrected
Eq. 12 as the floor), UR5 (standard, base) and Panda (standard): the library exactly as
``armdyn.derive.load`` builds it (``loader.CFLAGS``; the harness's driver dlopens the file
``compile_library`` returns) against Pinocchio's C++ (the wheel's library), in one process per
robot, the two in alternating blocks (``benchmarks/harness.py``: the fastest block of 3 runs'
blocks) and callgrind instructions of ``NAME_regressor``, ``_torque``, ``_mass_matrix`` and
``_coriolis`` against their registry peers; the same calls from
Python in one process (``benchmarks/bench_python.py``: ``model.regressor`` ... against
``pin.computeJointTorqueRegressor`` ...); derive and compile time and C size. Writes the
tables to ``--out``; ``--readme`` also replaces them in README.md, between the markers
``<!-- speed-table:begin -->`` and ``<!-- speed-table:end -->``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from armdyn.derive import load  # noqa: E402
from armdyn.derive.fastcall import binding  # noqa: E402
from armdyn.derive.loader import compile_library  # noqa: E402
from armdyn.derive.manifest import Manifest  # noqa: E402
from armdyn.derive.manifest_fields import CFiles, Layouts  # noqa: E402
from armdyn.derive.pipeline import DeriveOptions, derive  # noqa: E402
from benchmarks.bench_python import NUMBER, REPEAT, compare  # noqa: E402
from benchmarks.build import cxx_compiler, scratch_cache  # noqa: E402
from benchmarks.callgrind import CALLGRIND_CALLS  # noqa: E402
from benchmarks.errors import HarnessError  # noqa: E402
from benchmarks.harness import method, run  # noqa: E402
from benchmarks.kernels import PINOCCHIO_FUNCTIONS, peer  # noqa: E402
from benchmarks.machine import cpu_model, machine_line  # noqa: E402
from benchmarks.timing import HEADLINE  # noqa: E402
from helpers import example_robot_urdf  # noqa: E402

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
    sources = {
        f: (ROOT / "benchmarks" / f).read_bytes() for f in ("arm3_lumped.c", "arm3_lumped.h")
    }
    for fname, data in sources.items():
        (folder / fname).write_bytes(data)
    arm3 = Manifest.read(ROOT / "generated" / "arm3")
    layouts = Layouts(
        entries={
            "regressor": dataclasses.replace(
                arm3.layouts.entries["regressor"], outputs=(("", (3, 6)),)
            )
        },
        inputs={k: arm3.layouts.inputs[k] for k in ("q", "dq", "v", "a")},
    )
    dataclasses.replace(
        arm3,
        name="arm3_lumped",
        command="hand-written: benchmarks/arm3_lumped.c",
        n_params=6,
        params="lumped Eq. 12",
        param_names=list(LUMPED_NAMES),
        theta=[float(x) for x in lumped_params()],
        base=None,
        friction=None,
        c_api={"regressor": "arm3_lumped_regressor"},
        c_files=CFiles("arm3_lumped.h", "arm3_lumped.c"),
        layouts=layouts,
        casadi_external={},
    ).with_files(sources).write(folder)
    return folder


def _derive_cost(urdf: Path, params: str, tmp: Path) -> tuple[float, float, int]:
    """Seconds of derive (symbolic + C), of compiling, and bytes of C, each timed by itself.

    derive compile-checks its output, so: a first derive fills a fresh cache, which is then
    emptied; ``compile_library`` rebuilds the library (the compile time, as ``load`` pays it on
    a cold cache); a second derive, whose compile check now hits the cache, is the derive time.
    """
    options = DeriveOptions(params=params)
    with scratch_cache(tmp / f"cache-{urdf.stem}-{params}") as cache:
        folder = derive(urdf, out=tmp / f"gen-{params}", options=options).folder
        shutil.rmtree(cache)
        t0 = time.perf_counter()
        compile_library(folder)
        compile_s = time.perf_counter() - t0
        t1 = time.perf_counter()
        derive(urdf, out=tmp / f"again-{params}", options=options)
        derive_s = time.perf_counter() - t1
    size = sum(p.stat().st_size for p in folder.glob("*.c"))
    return derive_s, compile_s, size


FUNCTIONS = ("regressor", "torque", "mass_matrix", "coriolis")
BEGIN, END = "<!-- speed-table:begin -->", "<!-- speed-table:end -->"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out",
        default=str(ROOT / "benchmarks" / "results.md"),
        help="write the tables to this file (default benchmarks/results.md)",
    )
    parser.add_argument(
        "--readme",
        action="store_true",
        help="also replace the tables in README.md (between its markers)",
    )
    parser.add_argument("--no-callgrind", action="store_true")
    args = parser.parse_args()
    readme = ROOT / "README.md"
    if args.readme and not _has_markers(readme.read_text()):
        print(
            f"error: {readme} lacks the lines {BEGIN} and {END}; add them around the speed table",
            file=sys.stderr,
        )
        return 2
    try:
        text = _measure(callgrind=not args.no_callgrind)
    except HarnessError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(text)
    Path(args.out).write_text(text + "\n")
    if args.readme:
        write_readme(readme, text)
    return 0


def write_readme(readme: Path, text: str) -> None:
    """Replace what lies between the speed-table markers of ``readme`` with ``text``."""
    head, rest = readme.read_text().split(BEGIN, 1)
    tail = rest.split(END, 1)[1]
    readme.write_text(f"{head}{BEGIN}\n{text}\n{END}{tail}")


def _has_markers(text: str) -> bool:
    return text.count(BEGIN) == 1 and text.count(END) == 1 and text.index(BEGIN) < text.index(END)


def _measure(callgrind: bool) -> str:
    """Run every case; return the tables and the bars, in markdown."""
    rows, python = [], {}
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="armdyn-bench-") as tmp_s:
        tmp = Path(tmp_s)
        for robot, urdf, params in CASES:
            path = urdf if isinstance(urdf, Path) else example_robot_urdf(urdf)
            gen_s, cc_s, size = _derive_cost(path, params, tmp / robot)
            folder = tmp / robot / f"gen-{params}" / robot
            fns = FUNCTIONS if params == "standard" else ("regressor",)
            res = run(path, folder, callgrind=callgrind, functions=fns, repeat=3)
            calls = tuple(fns)
            py = compare(load(folder), path, calls)
            rows.append((robot, params, res, py, gen_s, cc_s, size))
            if params == "standard":
                python[robot] = (res, py)
            print(f"{robot} {params}: {res['ratios']} python {py}", file=sys.stderr)
        floor = run(ROOT / "urdf" / "arm3.urdf", _lumped_folder(tmp), callgrind=callgrind, repeat=3)
    res0 = rows[0][2]
    n1, n2 = CALLGRIND_CALLS
    lines = [
        f"Measured {machine_line()}, Pinocchio {res0['pinocchio']['version']}. "
        f"armdyn: the library `derive.load` opens, "
        f"`{res0['compilers']['cc']} {' '.join(res0['library_flags'])}` (two halves, "
        f"linked), called through its pointer by the driver; Pinocchio: its wheel's "
        f"library; driver `{cxx_compiler()} {' '.join(res0['flags'])}`. C: {method(res0)}"
        + (
            f"; instructions by callgrind ((count({n2}) - count({n1})) / {n2 - n1})"
            if callgrind
            else ""
        )
        + f". Python: best of {REPEAT} × {NUMBER:,} calls (timeit), same process, "
        f"binding `{binding()}`. Load average (1 min) {load_before:.1f} at the start, "
        f"{os.getloadavg()[0]:.1f} at the end (2 cores; above 1, other jobs share them).",
        "",
        "| robot | params | Y shape | armdyn ns | Pinocchio ns | time ratio | armdyn instr "
        "| Pinocchio instr | instr ratio | Python µs | Pinocchio Python µs | Python ratio "
        "| derive s | compile s | C KiB |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for robot, params, res, py, gen_s, cc_s, size in rows:
        lines.append(
            _row(robot, params, res, py.get("regressor"))
            + f" {gen_s:.2f} | {cc_s:.2f} | {size / 1024:.0f} |"
        )
    lines.append(_row("arm3", "lumped Eq. 12 (hand-written floor)", floor, None) + " - | - | - |")
    lines += [
        "",
        "Standard parameters, each entry point against its Pinocchio counterpart (same runs):",
        "",
        "| robot | armdyn | Pinocchio | C ns | C++ ns | C ratio | instr ratio "
        "| Python µs | Pinocchio Python µs | Python ratio |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for robot, (res, py) in python.items():
        for fn in FUNCTIONS:
            lines.append(_entry_row(robot, fn, res, py[fn]))
    lines += ["", *_bars(rows, python)]
    return "\n".join(lines)


def _row(robot: str, params: str, res: dict, py: tuple[float, float] | None) -> str:
    fa, fp = res["functions"]["armdyn_regressor"], res["functions"]["pinocchio_regressor"]
    ia, ip = fa.get("instructions_per_call"), fp.get("instructions_per_call")
    instr = f"{ia:.0f} | {ip:.0f} | {ia / ip:.3f}x" if ia and ip else "- | - | -"
    pys = f"{py[0]:.2f} | {py[1]:.2f} | {py[0] / py[1]:.2f}x" if py else "- | - | -"
    return (
        f"| {robot} | {params} | {fa['shape']} | {fa[HEADLINE]:.1f} | "
        f"{fp[HEADLINE]:.1f} | {fa[HEADLINE] / fp[HEADLINE]:.3f}x | {instr} "
        f"| {pys} |"
    )


def _entry_row(robot: str, fn: str, res: dict, py: tuple[float, float]) -> str:
    label = peer(fn) or ""
    a, p = res["functions"][f"armdyn_{fn}"], res["functions"][label]
    ratio = res["ratios"][fn]
    instr = ratio.get("instructions_per_call")
    return (
        f"| {robot} | `{fn}` | `{PINOCCHIO_FUNCTIONS[label]}` | {a[HEADLINE]:.0f} | "
        f"{p[HEADLINE]:.0f} | {ratio[HEADLINE]:.3f}x | "
        + (f"{instr:.3f}x" if instr else "-")
        + f" | {py[0]:.2f} | {py[1]:.2f} | {py[0] / py[1]:.2f}x |"
    )


def _bars(rows: list, python: dict) -> list[str]:
    """The bars of issues 4 and 13, with this run's numbers."""

    def c_ratio(robot: str, params: str) -> float:
        res = next(r[2] for r in rows if r[0] == robot and r[1] == params)
        return res["ratios"]["regressor"][HEADLINE]

    def mark(value: float, bar: float) -> str:
        return f"{value:.3g}×, {'met' if value <= bar else 'NOT met'}"

    ur5_py = python["ur5"][1]
    panda = python["panda"][0]["functions"]
    c_over_m = panda["armdyn_coriolis"][HEADLINE] / panda["armdyn_mass_matrix"][HEADLINE]
    py_bars = [
        (fn, bar, ur5_py[fn][0] / ur5_py[fn][1], PINOCCHIO_FUNCTIONS[peer(fn) or ""])
        for fn, bar in (("regressor", 0.5), ("torque", 1.0), ("mass_matrix", 1.0))
    ]
    gen_s, cc_s = next((r[4], r[5]) for r in rows if r[0] == "panda")
    return [
        "Bars, this run: issue 4, C regressor time: UR5 standard ≤ 0.25× ("
        + mark(c_ratio("ur5", "standard"), 0.25)
        + "), UR5 base ≤ 0.15× ("
        + mark(c_ratio("ur5", "base"), 0.15)
        + "), arm3 base ≤ 0.1× ("
        + mark(c_ratio("arm3", "base"), 0.1)
        + f"); Panda derive + compile in process "
        f"{gen_s + cc_s:.2f} s. Issue 13, from Python, UR5: "
        + ", ".join(
            f"`{fn}` ≤ {bar:g}× `pin.{pin_fn}` ({mark(value, bar)})"
            for fn, bar, value, pin_fn in py_bars
        )
        + f"; in C, Panda: `panda_coriolis` ≤ 2× `panda_mass_matrix` ({mark(c_over_m, 2.0)}, "
        f"{panda['armdyn_coriolis'][HEADLINE]:.0f} vs "
        f"{panda['armdyn_mass_matrix'][HEADLINE]:.0f} ns)."
    ]


def _cpu() -> str:
    """``lscpu``'s model name and the number of cores (``bench_coriolis.py`` uses it)."""
    return f"{cpu_model()}, {os.cpu_count()} cores"


if __name__ == "__main__":
    sys.exit(main())
