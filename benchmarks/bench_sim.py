"""Benchmark the closed loop: one 10 s paper run at 1 kHz in C against the numpy reference
loop, and the wall time of ``armdyn simulate --scenario paper`` (figures included).

Run: ``python benchmarks/bench_sim.py [--repeat N]``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from armdyn.derive.loader import load
from armdyn.sim.reference import run_reference
from armdyn.sim.scenario import load_scenario, runs
from armdyn.sim.simloop import run_c

ROOT = Path(__file__).resolve().parent.parent


def _time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> int:
    """Prints the timings; returns 0."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=5, help="C-loop repetitions (median)")
    args = parser.parse_args()
    model = load(ROOT / "generated" / "arm3")
    specs = runs(load_scenario("paper-sin"), model)
    for spec in specs:
        cfg = spec.config
        run_c(cfg)  # compile and warm up
        t_c = _time(lambda cfg=cfg: run_c(cfg), args.repeat)
        t_py = _time(lambda cfg=cfg: run_reference(cfg), 1)
        print(f"paper-sin/{spec.controller}: 10 s at 1 kHz: C loop {t_c * 1e3:.1f} ms "
              f"({cfg.t_end / t_c:.0f}x real time), numpy loop {t_py:.2f} s, "
              f"ratio {t_py / t_c:.0f}x")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "armdyn.cli", "simulate", "--scenario", "paper",
                        "--out", str(Path(tmp) / "out")], check=True, capture_output=True)
        print(f"armdyn simulate --scenario paper: {time.perf_counter() - t0:.2f} s wall "
              "(process start, 4 runs, 6 figures)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
