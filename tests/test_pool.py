"""sim.pool: the auto rule (a pool only when the runs would take long in process) and equal
outcomes whatever the number of workers."""

from __future__ import annotations

import numpy as np

from armdyn.sim import pool
from armdyn.sim.scenario import load_scenario, runs


class _NoPool:
    def __init__(self, *args, **kwargs):
        raise AssertionError("a small batch must not start a pool")


def test_auto_runs_a_small_batch_in_process(arm3, monkeypatch):
    monkeypatch.setattr(pool, "ProcessPoolExecutor", _NoPool)
    specs = runs(load_scenario("paper-cos"), arm3)
    seen = []
    outcomes = pool.run_many(specs, None, lambda i, o: seen.append(i))
    assert seen == [0, 1] and [o[0].status for o in outcomes] == [0, 0]


def test_auto_starts_a_pool_for_long_batches_with_equal_outcomes(arm3, monkeypatch):
    """With the threshold at 0 s the rest of the runs go to the pool; the logs and the
    diagnoses equal those of the serial runs, array for array."""
    specs = runs(load_scenario("sweep-L"), arm3)[7:]  # L = 5, 10, 30 and the fuzzy reference
    serial = pool.run_many(specs, 1)
    started = []
    real = pool.ProcessPoolExecutor

    def counting(*args, **kwargs):
        started.append(kwargs.get("max_workers"))
        return real(*args, **kwargs)

    monkeypatch.setattr(pool, "POOL_WORTH", 0.0)
    monkeypatch.setattr(pool, "local_cores", lambda: 2)
    monkeypatch.setattr(pool, "ProcessPoolExecutor", counting)
    parallel = pool.run_many(specs, None)
    assert started == [2]
    for (a, da, _), (b, db, _) in zip(serial, parallel, strict=True):
        for key, arr in a.arrays().items():
            np.testing.assert_array_equal(arr, b.arrays()[key], err_msg=key)
        assert da == db
    assert [d is None for _, d, _ in serial] == [True, False, False, True]
