"""NAME_coriolis against NAME_mass_matrix (and Pinocchio's computeCoriolisMatrix against crba).

Usage (prerequisites in benchmarks/README.md):

    python benchmarks/bench_coriolis.py [--no-callgrind] [--no-pinocchio] [--repeat 3]

For arm3, UR5 and Panda (standard parameters): ns per call (median of 21 blocks, the two
functions in alternating blocks of one binary, best of ``--repeat`` runs) and callgrind
instructions per call ((count(N2) - count(N1)) / (N2 - N1)), as ratios C / M. Both sides are
compiled with ``-O3 -DNDEBUG``; the generated file separately from its driver.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from armdyn.derive.pipeline import derive  # noqa: E402
from benchmarks.bench_regressor import _cpu  # noqa: E402
from benchmarks.harness import (  # noqa: E402
    CALLGRIND_CALLS,
    HarnessError,
    instructions_per_call,
    pinocchio_cxx_config,
)
from conftest import example_robot_urdf  # noqa: E402

BENCH = Path(__file__).resolve().parent
ROBOTS = [("arm3", ROOT / "urdf" / "arm3.urdf"), ("ur5", "ur5_robot.urdf"),
          ("panda", "panda.urdf")]
FLAGS = ["-O3", "-DNDEBUG"]
LABELS = ("coriolis", "mass_matrix")


def _cc(cmd: list[str]) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise HarnessError(f"{cmd[0]} failed: {(proc.stderr.strip().splitlines() or ['?'])[-1]}")


def _build_armdyn(folder: Path, out: Path) -> Path:
    """The driver coriolis_bench.c linked to the folder's NAME.c."""
    manifest = json.loads((folder / "manifest.json").read_text())
    name = manifest["name"]
    cc = os.environ.get("CC", "gcc")
    obj = out / f"{name}.o"
    _cc([cc, *FLAGS, f"-I{folder}", "-c", str(folder / f"{name}.c"), "-o", str(obj)])
    exe = out / f"coriolis_bench_{name}"
    _cc([cc, *FLAGS, f"-DCORIOLIS={name}_coriolis", f"-DMASS_MATRIX={name}_mass_matrix",
         f"-DNQ={manifest['nv']}", f"-DNP={manifest['n_params']}", "-include",
         str(folder / f"{name}.h"), str(BENCH / "coriolis_bench.c"), str(obj), "-lm",
         "-o", str(exe)])
    return exe


def _build_pinocchio(out: Path) -> Path:
    cfg = pinocchio_cxx_config()
    exe = out / "pinocchio_coriolis"
    _cc([os.environ.get("CXX", "g++"), *FLAGS, *cfg.flags(), str(BENCH / "pinocchio_coriolis.cpp"),
         "-o", str(exe), *cfg.link_flags()])
    return exe


def _measure(argv: list[str], repeat: int, callgrind: bool) -> dict[str, dict[str, float]]:
    """Best-of-``repeat`` medians and, optionally, instructions per call, per label."""
    runs = []
    for _ in range(repeat):
        proc = subprocess.run(argv, capture_output=True, text=True, check=True)
        runs.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    res = {label: {"ns": min(r[label]["ns_per_call"] for r in runs)} for label in LABELS}
    if callgrind:
        counts = instructions_per_call({label: [*argv, "--fixed", label, "{N}"]
                                        for label in LABELS})
        for label in LABELS:
            res[label]["instr"] = counts[label]["instructions_per_call"]
    return res


def _ratio(res: dict, key: str) -> str:
    c, m = res["coriolis"].get(key), res["mass_matrix"].get(key)
    return f"{c:.0f} | {m:.0f} | {c / m:.2f}x" if c and m else "- | - | -"


def main() -> int:
    try:
        return _main()
    except (HarnessError, subprocess.CalledProcessError) as err:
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
        tmp = Path(tmp_s)
        os.environ.setdefault("ARMDYN_CACHE", str(tmp / "cache"))
        pin_exe = None if args.no_pinocchio else _build_pinocchio(tmp)
        for robot, urdf in ROBOTS:
            path = urdf if isinstance(urdf, Path) else example_robot_urdf(urdf)
            derive(path, out=tmp / "gen")
            exe = _build_armdyn(tmp / "gen" / robot, tmp)
            arm = _measure([str(exe)], args.repeat, not args.no_callgrind)
            pin = (_measure([str(pin_exe), str(path)], args.repeat, not args.no_callgrind)
                   if pin_exe else None)
            rows.append((robot, arm, pin))
            print(f"{robot}: {arm} {pin}", file=sys.stderr)
    n1, n2 = CALLGRIND_CALLS
    lines = [f"Measured {datetime.date.today()} on {_cpu()}, gcc/g++ {' '.join(FLAGS)}, median "
             f"of 21 blocks, best of {args.repeat} runs; instructions by callgrind "
             f"({n2} - {n1} calls).", "",
             "| robot | armdyn C ns | M ns | C/M time | C instr | M instr | C/M instr "
             "| Pinocchio C ns | crba ns | C/crba time | C instr | crba instr | C/crba instr |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for robot, arm, pin in rows:
        cells = [robot, _ratio(arm, "ns"), _ratio(arm, "instr")]
        cells += [_ratio(pin, "ns"), _ratio(pin, "instr")] if pin else ["- | - | -"] * 2
        lines.append("| " + " | ".join(cells) + " |")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
