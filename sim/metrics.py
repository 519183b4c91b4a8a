"""Per-run metrics for ``metrics.json``.

All error metrics are per joint, in rad: ``rms`` over the whole run, ``rms_tail`` over the
last half of the samples, ``max_abs`` over the whole run; ``peak_torque`` is max |tau_i|
(N m); ``chatter`` is the RMS of the torque's sample-to-sample increments over the last
half (N m), a measure of the switching the sampled robust term produces.

Every entry says ``status`` (``finished`` or ``diverged``); a diverged run has its time
(``diverged_at``, s, the last logged sample) and its ``cause`` (:mod:`sim.diagnose`: the
kind, the onset, the message naming the setting to change), and null error metrics.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .config import Result
from .diagnose import Diagnosis
from .scenario import RunSpec


def _list(x: np.ndarray) -> list[float]:
    return [float(v) for v in np.asarray(x).ravel()]


def run_metrics(spec: RunSpec, res: Result, diagnosis: Diagnosis | None = None,
                ) -> dict[str, Any]:
    """The metrics entry of one run.

    Args:
        spec: the run.
        res: its logs.
        diagnosis: why the run diverged (:func:`sim.diagnose.diagnose`), or None if it
            finished. A diverged run gets null error metrics (they would measure an unstable
            transient, not tracking); its logs up to the divergence are in its .npz.

    Returns:
        A JSON-ready dict with the keys of metrics.json's ``runs`` entries.
    """
    entry: dict[str, Any] = {
        "scenario": spec.scenario, "controller": spec.controller, "L": spec.L,
        "sweep": None if spec.sweep_key is None else {"key": spec.sweep_key,
                                                      "value": spec.sweep_value},
        "file": f"{spec.stem}.npz",
        "derived": spec.config.derived,
        "status": "finished" if diagnosis is None else "diverged",
        "diverged_at": None if diagnosis is None else diagnosis.t,
        "cause": None if diagnosis is None else diagnosis.as_dict(),
    }
    if diagnosis is not None:
        entry.update({k: None for k in ("rms", "rms_tail", "max_abs", "peak_torque",
                                        "chatter", "rho_hat_final", "L_mean")})
        return entry
    e = res.error
    tail = slice(len(res.t) // 2, None)
    entry.update({
        "rms": _list(np.sqrt(np.mean(e**2, axis=0))),
        "rms_tail": _list(np.sqrt(np.mean(e[tail] ** 2, axis=0))),
        "max_abs": _list(np.max(np.abs(e), axis=0)),
        "peak_torque": _list(np.max(np.abs(res.tau), axis=0)),
        "chatter": _list(np.sqrt(np.mean(np.diff(res.tau[tail], axis=0) ** 2, axis=0))),
        "rho_hat_final": float(res.rho_hat[-1]),
        "L_mean": float(np.mean(res.L)),
    })
    return entry
