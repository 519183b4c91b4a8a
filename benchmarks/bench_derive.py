"""Derive + C generation + compilation + load, end to end, in a fresh cache.

Usage:

    python benchmarks/bench_derive.py [--repeat 3] [--robots arm3,ur5,panda,talos_full]

For arm3, UR5 and Panda (default; also talos_reduced, talos_full, romeo, tiago_dual): wall
time of ``armdyn derive`` (a new process, as a user runs it:
symbolic build, C emission, compile check, atomic write) followed by ``derive.load`` in
that folder, with an empty compile cache each time, and for reference the time of the
process start alone (``armdyn --help``), and the CPU time of all of it (Python and the
compilers, user + system). Issue 2's bar: Panda ≤ 3 s; issue 12's: Talos full ≤ 15 s.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from helpers import example_robot_urdf  # noqa: E402

_LOAD = "import sys; from armdyn import derive; derive.load(sys.argv[1])"


FILES = {
    "arm3": ROOT / "urdf" / "arm3.urdf",
    "ur5": "ur5_robot.urdf",
    "panda": "panda.urdf",
    "talos_reduced": "talos_reduced.urdf",
    "talos_full": "talos_full_v2.urdf",
    "romeo": "romeo.urdf",
    "tiago_dual": "tiago_dual.urdf",
}
FLAGS = {"romeo": ["--inertia-check", "warn"]}
"""Extra derive flags: Romeo's URDF has placeholder inertias."""


def _time(cmd: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument(
        "--robots", default="arm3,ur5,panda", help=f"comma-separated, of {', '.join(FILES)}"
    )
    args = parser.parse_args()
    names = args.robots.split(",")
    unknown = [n for n in names if n not in FILES]
    if unknown:
        parser.error(f"unknown robot {unknown[0]!r}: choose from {', '.join(FILES)}")
    robots = {
        n: FILES[n] if isinstance(FILES[n], Path) else example_robot_urdf(FILES[n]) for n in names
    }
    exe = [sys.executable, "-m", "armdyn.cli"]
    print(f"load average (1 min) at the start: {os.getloadavg()[0]:.1f}")
    print(
        f"{'robot':<14} {'derive (process) s':>19} {'load s':>8} {'total s':>8} "
        f"{'process start s':>16} {'CPU s':>7}"
    )
    for name, urdf in robots.items():
        derive_s, load_s, start_s, cpu_s = [], [], [], []
        for _ in range(args.repeat):
            with tempfile.TemporaryDirectory() as tmp:
                env = {**os.environ, "ARMDYN_CACHE": str(Path(tmp) / "cache")}
                start_s.append(_time([*exe, "--help"], env))
                cpu0 = _cpu()
                derive_s.append(
                    _time(
                        [
                            *exe,
                            "derive",
                            str(urdf),
                            "--out",
                            tmp,
                            "--name",
                            name,
                            *FLAGS.get(name, []),
                        ],
                        env,
                    )
                )
                t0 = time.perf_counter()
                subprocess.run(
                    [sys.executable, "-c", _LOAD, str(Path(tmp) / name)], check=True, env=env
                )
                load_s.append(time.perf_counter() - t0)
                cpu_s.append(_cpu() - cpu0)
        d, ld = statistics.median(derive_s), statistics.median(load_s)
        print(
            f"{name:<14} {d:19.2f} {ld:8.2f} {d + ld:8.2f} {statistics.median(start_s):16.2f}"
            f" {statistics.median(cpu_s):7.1f}",
            flush=True,
        )
    print(f"load average (1 min) at the end: {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
