"""NAME_coriolis against NAME_mass_matrix (and Pinocchio's computeCoriolisMatrix against crba).

Usage (prerequisites in benchmarks/README.md):

    python benchmarks/bench_coriolis.py [--no-callgrind] [--no-pinocchio] [--repeat 3]

For arm3, UR5 and Panda (standard parameters), in one process per robot
(``benchmarks/harness.py``): the four functions in alternating blocks, ns per call (the fastest
block of ``--repeat`` runs) and callgrind instructions per call ((count(N2) - count(N1)) /
(N2 - N1)), as ratios C / M. The armdyn library is the loader's (``compile_library``) with
``-O3`` appended, so both sides are ``-O3``; the generated file is compiled apart from the
driver, which calls it through its pointers.
"""

from __future__ import annotations

import argparse
import datetime
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from armdyn.derive.pipeline import derive  # noqa: E402
from benchmarks.bench_regressor import _cpu  # noqa: E402
from benchmarks.callgrind import CALLGRIND_CALLS  # noqa: E402
from benchmarks.errors import HarnessError  # noqa: E402
from benchmarks.harness import method, run  # noqa: E402
from benchmarks.timing import HEADLINE  # noqa: E402
from helpers import example_robot_urdf  # noqa: E402

ROBOTS = [("arm3", ROOT / "urdf" / "arm3.urdf"), ("ur5", "ur5_robot.urdf"), ("panda", "panda.urdf")]
FUNCTIONS = ("coriolis", "mass_matrix")


def _ratio(functions: dict, c: str, m: str, key: str) -> str:
    a, b = functions[c].get(key), functions[m].get(key)
    return f"{a:.0f} | {b:.0f} | {a / b:.2f}x" if a and b else "- | - | -"


def main() -> int:
    try:
        return _main()
    except HarnessError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1


def _main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-callgrind", action="store_true")
    parser.add_argument("--no-pinocchio", action="store_true")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="armdyn-bench-coriolis-") as tmp_s:
        for robot, urdf in ROBOTS:
            path = urdf if isinstance(urdf, Path) else example_robot_urdf(urdf)
            folder = derive(path, out=Path(tmp_s) / "gen").folder
            res = run(
                path,
                folder,
                callgrind=not args.no_callgrind,
                functions=FUNCTIONS,
                library_flags="-O3",
                pinocchio=not args.no_pinocchio,
                repeat=args.repeat,
            )
            rows.append((robot, res))
            print(f"{robot}: {res['ratios']}", file=sys.stderr)
    n1, n2 = CALLGRIND_CALLS
    lines = [
        f"Measured {datetime.date.today()} on {_cpu()}, {method(rows[0][1])}; library "
        f"{' '.join(rows[0][1]['library_flags'])}; instructions by callgrind "
        f"({n2} - {n1} calls).",
        "",
        "| robot | armdyn C ns | M ns | C/M time | C instr | M instr | C/M instr "
        "| Pinocchio C ns | crba ns | C/crba time | C instr | crba instr | C/crba instr |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for robot, res in rows:
        f = res["functions"]
        cells = [robot] + [
            _ratio(f, "armdyn_coriolis", "armdyn_mass_matrix", key)
            for key in (HEADLINE, "instructions_per_call")
        ]
        cells += (
            [
                _ratio(f, "pinocchio_coriolis", "pinocchio_crba", key)
                for key in (HEADLINE, "instructions_per_call")
            ]
            if "pinocchio_crba" in f
            else ["- | - | -"] * 2
        )
        lines.append("| " + " | ".join(cells) + " |")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
