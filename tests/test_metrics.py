"""sim.metrics and the .npz plan of sim.config: metrics from every sample, the "not tracking"
flag, what an .npz keeps (samples, dtype) and how metrics.json records it."""

from __future__ import annotations

import numpy as np
import pytest

from armdyn.sim.config import SAVE_DTYPE, SAVE_SAMPLES, Result, kept_rows, save_stride
from armdyn.sim.metrics import (
    TRACKING_FRACTION,
    TrackingFlag,
    reference_amplitudes,
    run_record,
)
from armdyn.sim.scenario import load_scenario, runs


def test_the_bar_is_ten_percent():
    assert TRACKING_FRACTION == 0.1


@pytest.mark.parametrize(
    ("A", "kinds", "want"),
    [
        # a held revolute joint takes the largest revolute amplitude; no prismatic one moves
        ([0.5, -0.2, 0.0, 0.0], ["rad", "rad", "rad", "m"], [0.5, 0.2, 0.5, None]),
        # each kind its own scale: 0.3 rad for the held revolute, 0.02 m for the prismatic
        ([0.3, 0.0, -0.02, 0.0], ["rad", "rad", "m", "m"], [0.3, 0.3, 0.02, 0.02]),
        ([0.0, 0.0], ["rad", "rad"], [None, None]),  # nothing moves: nothing is judged
    ],
)
def test_reference_amplitudes(A, kinds, want):
    assert reference_amplitudes(A, kinds) == want


def test_judge_flags_joints_over_the_bar_by_name():
    flag = TrackingFlag.judge(
        ["a", "b", "c", "d", "e"],
        [0.1, 0.1, 0.5, None, 0.2],
        [0.0099, 0.0101, float("nan"), 5.0, 0.0],
    )
    # b is 1 % over 10 % of 0.1; c's rms_tail is not finite; d is not judged (None)
    assert flag.not_tracking == ["b", "c"]
    assert flag.to_dict() == {
        "fraction": 0.1,
        "amplitude": [0.1, 0.1, 0.5, None, 0.2],
        "not_tracking": ["b", "c"],
    }
    loose = TrackingFlag.judge(["a", "b"], [0.1, 0.1], [0.0199, 0.0201], fraction=0.2)
    assert loose.fraction == 0.2 and loose.not_tracking == ["b"]


@pytest.fixture(scope="module")
def spec(arm3):
    """paper-cos's fixed-L run (arm3: joint1..joint3, q_d = 0.1 cos t, 10 s at 1 ms)."""
    return runs(load_scenario("paper-cos"), arm3)[0]


def _result(spec, error, spike_at: int | None = None) -> Result:
    """A hand-made finished run of ``spec``: q = q_d + ``error`` (constant per joint), a
    seeded torque, and a 1 rad error spike on joint1 at sample ``spike_at``."""
    cfg = spec.config
    m = cfg.n_steps + 1
    t = np.arange(m) * cfg.dt
    qd, dqd, _ = cfg.traj.sample(t)
    q = qd + np.asarray(error, float)
    if spike_at is not None:
        q[spike_at, 0] += 1.0
    tau = np.random.default_rng(7).standard_normal((m, cfg.n))
    ones = np.ones(m)
    return Result(t, q, dqd.copy(), qd, dqd, tau, ones, 2 * ones, 3 * ones)


def test_a_run_that_does_not_track_is_flagged(spec):
    assert [j.name for j in spec.config.model.manifest.joints] == ["joint1", "joint2", "joint3"]
    # rms_tail = |error|: 0.001 and 0.009 under 10 % of 0.1 rad, 0.02 over it
    record = run_record(spec, _result(spec, [0.001, 0.02, -0.009]))
    np.testing.assert_allclose(record.tracking.rms_tail, [0.001, 0.02, 0.009], rtol=1e-9)
    assert record.flag == TrackingFlag(0.1, [0.1, 0.1, 0.1], ["joint2"])
    entry = record.to_dict()
    assert entry["tracking"] == {
        "fraction": 0.1,
        "amplitude": [0.1, 0.1, 0.1],
        "not_tracking": ["joint2"],
    }
    good = run_record(spec, _result(spec, [0.001, -0.002, 0.009])).to_dict()
    assert good["tracking"]["not_tracking"] == []


def test_metrics_use_every_sample_whatever_the_npz_keeps(spec):
    """A spike at sample 1 is in max_abs and rms although the default .npz drops sample 1;
    full resolution or not, the metrics are the same."""
    res = _result(spec, [0.001, 0.002, 0.003], spike_at=1)
    thin, full = run_record(spec, res), run_record(spec, res, full_resolution=True)
    assert 1 not in kept_rows(len(res.t), thin.save_every)
    assert thin.tracking == full.tracking
    assert thin.tracking.max_abs[0] == pytest.approx(1.001, abs=1e-12)
    assert thin.tracking.rms[0] > 0.01 > thin.tracking.rms_tail[0]  # the spike is in the head
    a, b = thin.to_dict(), full.to_dict()
    for k in ("save_every", "save_samples", "save_dtype"):
        del a[k], b[k]
    assert a == b


def test_the_npz_plan_in_the_record(spec):
    res = _result(spec, [0.0, 0.0, 0.0])
    m = len(res.t)
    assert m == 10001
    thin = run_record(spec, res)  # 10000 intervals in <= 1999 strides: every 6th sample
    assert (thin.save_every, thin.save_samples, thin.save_dtype) == (6, 1668, "float32")
    coarse = run_record(spec, res, save_every=8)  # a scenario's save_every above the cap's
    assert (coarse.save_every, coarse.save_samples) == (8, 1251)
    full = run_record(spec, res, save_every=8, full_resolution=True)  # every sample
    assert (full.save_every, full.save_samples, full.save_dtype) == (1, m, "float64")
    assert SAVE_DTYPE == "float32"


def test_save_stride_keeps_at_most_the_cap_and_no_fewer_than_needed():
    rng = np.random.default_rng(20261222)
    for _ in range(300):
        m = int(rng.integers(1, 200_000))
        every = int(rng.integers(1, 40))
        samples = int(rng.choice([2, 3, 10, 1999, SAVE_SAMPLES]))
        stride = save_stride(m, every, samples)
        rows = kept_rows(m, stride)
        assert stride >= every and rows[0] == 0 and rows[-1] == m - 1
        assert np.all(np.diff(rows) > 0) and np.all(np.diff(rows)[:-1] == stride)
        if m <= samples:
            assert stride == every
        else:
            assert len(rows) <= samples
        if stride > every:  # the cap decided: one stride finer would keep too many
            assert len(kept_rows(m, stride - 1)) > samples
    assert save_stride(10001, 1, None) == 1 and save_stride(10001, 3, None) == 3
    assert save_stride(2000, 1) == 1 and save_stride(2001, 1) == 2


def test_arrays_in_float32_keep_t_in_float64(spec):
    res = _result(spec, [0.001, 0.002, 0.003])
    thin = res.arrays(6, "float32")
    full = res.arrays()
    rows = kept_rows(len(res.t), 6)
    assert thin["t"].dtype == np.float64 and np.array_equal(thin["t"], res.t[rows])
    for k, v in thin.items():
        assert full[k].dtype == np.float64 and len(full[k]) == len(res.t)
        if k != "t":
            assert v.dtype == np.float32
            np.testing.assert_array_equal(v, getattr(res, k)[rows].astype(np.float32))
    assert thin["q"][0].tolist() == res.q[0].astype(np.float32).tolist()
    assert thin["q"][-1].tolist() == res.q[-1].astype(np.float32).tolist()
