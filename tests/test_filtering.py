"""identify.filtering: zero-phase filtering and differentiation against analytic derivatives."""

from __future__ import annotations

import numpy as np
import pytest

from armdyn.derive.errors import OptionError
from armdyn.identify.filtering import derivatives, lowpass

FS = 1000.0  # Hz
AMP = np.array([0.5, 0.2])  # rad
FREQ = np.array([0.5, 1.5])  # Hz


def _sinusoid(t):
    w = 2 * np.pi * FREQ
    q = np.sin(np.outer(t, w)) @ np.diag(AMP)
    dq = np.cos(np.outer(t, w)) @ np.diag(AMP * w)
    ddq = -np.sin(np.outer(t, w)) @ np.diag(AMP * w**2)
    return q, dq, ddq


def test_derivatives_match_analytic_away_from_the_ends():
    t = np.arange(0.0, 6.0, 1.0 / FS)
    q, dq, ddq = _sinusoid(t)
    noisy = q + 1e-4 * np.random.default_rng(0).standard_normal(q.shape)  # encoder-like noise
    qf, dqf, ddqf = derivatives(t, noisy, cutoff_hz=10.0)
    inner = slice(400, -400)  # 0.4 s = 4 / cutoff at each end (identify.log.TRIM_CYCLES)
    np.testing.assert_allclose(qf[inner], q[inner], rtol=0, atol=1e-4)
    np.testing.assert_allclose(dqf[inner], dq[inner], rtol=0, atol=5e-3)  # of 1.9 rad/s
    np.testing.assert_allclose(ddqf[inner], ddq[inner], rtol=0, atol=0.3)  # of 18 rad/s^2


def test_lowpass_has_no_phase_lag():
    t = np.arange(0.0, 6.0, 1.0 / FS)
    q, _, _ = _sinusoid(t)
    np.testing.assert_allclose(lowpass(t, q, 10.0)[500:-500], q[500:-500], rtol=0, atol=1e-6)


def test_cutoff_above_nyquist_is_refused():
    t = np.arange(0.0, 1.0, 1.0 / FS)
    with pytest.raises(OptionError, match="Nyquist"):
        lowpass(t, np.zeros((len(t), 1)), 600.0)
