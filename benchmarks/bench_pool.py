"""When does a process pool pay for sweeps? Numbers for docs/sweeps.md.

Measures, on arm3's paper-sin run (10 s at 1 kHz, fixed L):

- one run in process (``sim.pool.run_one``: the C loop, the logs, no diagnosis needed);
- pickling its outcome (what a worker sends back) and its task (what it is sent);
- the start-up of a pool of spawned workers (time to the first two results);
- the wall time of N runs with ``jobs=1`` and ``jobs=2`` (the outcomes are equal; only the
  time differs), N doubling up to ``--max-runs``.

Best of ``--repeat`` for each row (the machine is shared; other processes only add time).
Run: ``python benchmarks/bench_pool.py [--repeat 3] [--max-runs 256]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
import os
import pickle
import time
from concurrent.futures import ProcessPoolExecutor

from armdyn.derive.loader import load
from armdyn.sim import pool
from armdyn.sim.scenario import load_scenario, runs


def _best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--max-runs", type=int, default=256)
    args = parser.parse_args()
    sc = load_scenario("paper-sin")
    base = runs(sc, load(sc.settings["model"]))[0]
    one = _best(lambda: pool.run_one(base), 5 * args.repeat)
    outcome = pool.run_one(base)
    blob = pickle.dumps(outcome)
    pick = _best(lambda: pickle.loads(pickle.dumps(outcome)), 5 * args.repeat)
    task = len(pickle.dumps(pool._strip(base)))
    ctx = multiprocessing.get_context("spawn")

    def startup() -> None:
        with ProcessPoolExecutor(2, mp_context=ctx) as ex:
            list(ex.map(pool._work, [pool._strip(base)] * 2))

    start = _best(startup, args.repeat)
    print(f"load average {os.getloadavg()[0]:.2f} on {pool.local_cores()} cores")
    print(
        f"one run in process: {1e3 * one:.1f} ms; outcome pickled {len(blob) / 1e6:.2f} MB, "
        f"{1e3 * pick:.2f} ms there and back; task {task} bytes"
    )
    print(f"pool of 2 spawned workers, first two results: {start:.2f} s")
    print("| runs | jobs 1 (s) | jobs 2 (s) | speed-up |")
    print("|---|---|---|---|")
    n = 2
    while n <= args.max_runs:
        specs = [
            dataclasses.replace(base, config=dataclasses.replace(base.config, L=1.0 + 1e-3 * i))
            for i in range(n)
        ]
        t1 = _best(lambda s=specs: pool.run_many(s, 1), args.repeat)
        t2 = _best(lambda s=specs: pool.run_many(s, 2), args.repeat)
        print(f"| {n} | {t1:.2f} | {t2:.2f} | {t1 / t2:.2f}x |", flush=True)
        n *= 2


if __name__ == "__main__":
    main()
