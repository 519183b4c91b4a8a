"""Derive + compile + load, end to end, with an empty compile cache, against ``cc -O1 -c``
of one fixed generated file in the same run; and where the time goes.

Usage:

    python benchmarks/bench_derive.py [--repeat 7] [--robots panda,ur5,arm3]

For each robot and repetition, alternating, each in a new process with an empty cache:

- ``python``: ``derive.load(derive.derive(urdf))`` in one process, as a Python user runs it;
- ``cli``: an ``armdyn derive`` process, then ``derive.load`` in a second process;
- ``cc -O1 -c``: the compiler alone on the fixed file, Panda's generated ``panda.c``
  (320 KB), the reference of issue 22's bar (≤ 1.2×).

Then a per-stage breakdown of the ``python`` route (imports, URDF, symbolic model, C
emission, the write with its compile, load). Ratios are of medians in the same run; absolute
times on a shared 2-core machine wander by ±50 % from day to day.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from helpers import example_robot_urdf  # noqa: E402

FILES: dict[str, str | Path] = {
    "arm3": ROOT / "urdf" / "arm3.urdf",
    "ur5": "ur5_robot.urdf",
    "panda": "panda.urdf",
    "talos_reduced": "talos_reduced.urdf",
    "talos_full": "talos_full_v2.urdf",
    "tiago_dual": "tiago_dual.urdf",
}

_PYTHON = """
import sys
from armdyn.derive import derive, load
load(derive(sys.argv[1], out=sys.argv[2]))
"""

_STAGES = """
import json, sys, time
t = [time.perf_counter()]
from armdyn.atomic_write import write_folder
from armdyn.derive.library import compile_library
from armdyn.derive.loader import load
from armdyn.derive.pipeline import DeriveOptions, build_symbolic, generate_code, read_tree
t.append(time.perf_counter())
options = DeriveOptions()
tree = read_tree(sys.argv[1], options); t.append(time.perf_counter())
model = build_symbolic(tree, options); t.append(time.perf_counter())
code = generate_code(sys.argv[1], options=options, model=model); t.append(time.perf_counter())
folder = write_folder(sys.argv[2] + "/" + code.name, code.files, check=compile_library,
                      marker="manifest.json"); t.append(time.perf_counter())
load(folder); t.append(time.perf_counter())
names = ("imports", "URDF", "symbolic", "emit C", "write + compile", "load")
print(json.dumps(dict(zip(names, (b - a for a, b in zip(t, t[1:]))))))
"""


def _run(cmd: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _fixed_file(tmp: Path) -> Path:
    """Panda's generated C file of this version: the reference compile's input."""
    from armdyn.derive.pipeline import generate_code

    code = generate_code(example_robot_urdf("panda.urdf"), "panda")
    path = tmp / "panda.c"
    path.write_text(str(code.sources["panda.c"]))
    (tmp / "panda.h").write_text(str(code.sources["panda.h"]))
    return path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--robots", default="panda", help=f"comma-separated, of {', '.join(FILES)}")
    args = parser.parse_args()
    py = sys.executable
    cc = os.environ.get("CC", "cc")
    print(f"load average (1 min) at the start: {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory(prefix="armdyn-bench-derive-") as tmp_s:
        tmp = Path(tmp_s)
        fixed = _fixed_file(tmp)
        size = fixed.stat().st_size // 1024
        print(f"reference: {cc} -std=c99 -O1 -fPIC -c {fixed.name} ({size} KB)")
        for name in args.robots.split(","):
            entry = FILES[name]
            urdf = entry if isinstance(entry, Path) else example_robot_urdf(entry)
            times: dict[str, list[float]] = {"python": [], "cli": [], "cc": []}
            stages: list[dict[str, float]] = []
            for k in range(args.repeat):
                run = tmp / f"{name}-{k}"
                env = {**os.environ, "ARMDYN_CACHE": str(run / "cache-python")}
                times["python"].append(_run([py, "-c", _PYTHON, str(urdf), str(run / "a")], env))
                env["ARMDYN_CACHE"] = str(run / "cache-cli")  # each route an empty cache
                out = run / "b"
                times["cli"].append(
                    _run([py, "-m", "armdyn.cli", "derive", str(urdf), "--out", str(out)], env)
                    + _run(
                        [
                            py,
                            "-c",
                            "import sys; from armdyn.derive import load; load(sys.argv[1])",
                            str(next(out.iterdir())),
                        ],
                        env,
                    )
                )
                times["cc"].append(
                    _run(
                        [
                            cc,
                            "-std=c99",
                            "-O1",
                            "-fPIC",
                            "-c",
                            str(fixed),
                            "-o",
                            str(tmp / "ref.o"),
                        ],
                        env,
                    )
                )
                env["ARMDYN_CACHE"] = str(run / "cache-stages")
                stages.append(
                    json.loads(
                        subprocess.run(
                            [py, "-c", _STAGES, str(urdf), str(run / "c")],
                            check=True,
                            env=env,
                            capture_output=True,
                            text=True,
                        ).stdout
                    )
                )
            med = {k: statistics.median(v) for k, v in times.items()}
            print(f"\n{name}: medians of {args.repeat} (min):")
            for k, label in (
                ("python", "derive + load, one Python process"),
                ("cli", "armdyn derive, then load in a second process"),
                ("cc", "cc -O1 -c of the fixed file"),
            ):
                ratio = "" if k == "cc" else f"  {med[k] / med['cc']:.2f}x the reference"
                print(f"  {label:<46} {med[k]:6.2f} s ({min(times[k]):.2f}){ratio}")
            print("  where the time goes (python route, medians):")
            for stage in stages[0]:
                print(f"    {stage:<16} {statistics.median(s[stage] for s in stages):6.2f} s")
    print(f"load average (1 min) at the end: {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
