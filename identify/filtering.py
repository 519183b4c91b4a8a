"""Velocities and accelerations from sampled positions: zero-phase filtering and differences.

q is low-pass filtered with a Butterworth filter run forwards and backwards
(``scipy.signal.sosfiltfilt``: no phase lag, squared magnitude response), then
differentiated twice by central differences (``numpy.gradient``, second order). τ goes
through the same filter, so that both sides of τ = W θ see the same frequency response.
Defaults: order 4, cutoff ``DEFAULT_CUTOFF_HZ`` = 10 Hz, above the excitation trajectories'
highest harmonic (≤ 5 × 0.1 Hz … a few Hz) and below typical encoder/torque noise; it must
be below the Nyquist frequency of the log.
"""

from __future__ import annotations

import numpy as np
import scipy.signal

from ..derive.arrays import FloatArray
from ..derive.errors import OptionError

DEFAULT_CUTOFF_HZ = 10.0
DEFAULT_ORDER = 4


def lowpass(
    t: FloatArray, x: FloatArray, cutoff_hz: float = DEFAULT_CUTOFF_HZ, order: int = DEFAULT_ORDER
) -> FloatArray:
    """Zero-phase Butterworth low-pass of (N, k) samples ``x`` at uniform times ``t`` (s)."""
    dt = _step(t)
    nyquist = 0.5 / dt
    if not 0 < cutoff_hz < nyquist:
        raise OptionError(
            "--cutoff",
            cutoff_hz,
            f"give a cutoff in (0, {nyquist:g}) Hz, below the log's Nyquist frequency",
        )
    sos = scipy.signal.butter(order, cutoff_hz, fs=1.0 / dt, output="sos")
    return scipy.signal.sosfiltfilt(sos, x, axis=0)


def derivatives(
    t: FloatArray, q: FloatArray, cutoff_hz: float = DEFAULT_CUTOFF_HZ, order: int = DEFAULT_ORDER
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(filtered q, q̇, q̈), each (N, n), from (N, n) positions at uniform times (s)."""
    qf = lowpass(t, q, cutoff_hz, order)
    dt = _step(t)
    dq = np.gradient(qf, dt, axis=0, edge_order=2)
    ddq = np.gradient(dq, dt, axis=0, edge_order=2)
    return qf, dq, ddq


def _step(t: FloatArray) -> float:
    dt = np.diff(t)
    if dt.size == 0 or not np.all(dt > 0):
        raise OptionError("t", "not increasing", "give strictly increasing sample times")
    step = float(np.median(dt))
    if np.max(np.abs(dt - step)) > 1e-6 * step + 1e-12:
        raise OptionError("t", "non-uniform steps", "resample the log to a uniform rate")
    return step
