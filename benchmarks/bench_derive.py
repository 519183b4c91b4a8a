"""Derive + C generation + compilation + load, end to end, in a fresh cache.

Usage:

    python benchmarks/bench_derive.py [--repeat 3]

For arm3, UR5 and Panda: wall time of ``armdyn derive`` (a new process, as a user runs it:
symbolic build, C emission, compile check, atomic write) followed by ``derive.load`` in
that folder, with an empty compile cache each time, and for reference the time of the
process start alone (``armdyn --help``). Issue 2's bar: Panda ≤ 3 s.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from conftest import example_robot_urdf  # noqa: E402

_LOAD = "import sys; from armdyn import derive; derive.load(sys.argv[1])"


def _time(cmd: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    robots = {"arm3": ROOT / "urdf" / "arm3.urdf", "ur5": example_robot_urdf("ur5_robot.urdf"),
              "panda": example_robot_urdf("panda.urdf")}
    exe = [sys.executable, "-m", "armdyn.cli"]
    print(f"{'robot':<8} {'derive (process) s':>19} {'load s':>8} {'total s':>8} "
          f"{'process start s':>16}")
    for name, urdf in robots.items():
        derive_s, load_s, start_s = [], [], []
        for _ in range(args.repeat):
            with tempfile.TemporaryDirectory() as tmp:
                env = {**os.environ, "ARMDYN_CACHE": str(Path(tmp) / "cache")}
                start_s.append(_time([*exe, "--help"], env))
                derive_s.append(_time([*exe, "derive", str(urdf), "--out", tmp], env))
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-c", _LOAD, str(Path(tmp) / name)],
                               check=True, env=env)
                load_s.append(time.perf_counter() - t0)
        d, ld = statistics.median(derive_s), statistics.median(load_s)
        print(f"{name:<8} {d:19.2f} {ld:8.2f} {d + ld:8.2f} {statistics.median(start_s):16.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
