"""Per-run metrics for ``metrics.json``, as typed records (:class:`RunMetrics`).

All error metrics are per joint, in rad: ``rms`` over the whole run, ``rms_tail`` over the
last half of the samples, ``max_abs`` over the whole run; ``peak_torque`` is max |tau_i|
(N m); ``chatter`` is the RMS of the torque's sample-to-sample increments over the last
half (N m), a measure of the switching the sampled robust term produces.

Every entry says ``status`` (``finished`` or ``diverged``); a diverged run has its time
(``diverged_at``, s, the last logged sample) and its ``cause`` (:mod:`sim.diagnose`: the
kind, the onset, the message naming the setting to change), and null error metrics.
``to_dict()`` gives an entry as metrics.json holds it (the keys in the file's order);
readers of the file read those dicts.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Literal

import numpy as np

from .config import Result
from .diagnose import Diagnosis
from .law_names import ControllerName
from .scenario import RunSpec
from .scenario_settings import SweepKey

RunStatus = Literal["finished", "diverged"]


def _list(x: np.ndarray) -> list[float]:
    return [float(v) for v in np.asarray(x).ravel()]


@dataclass(frozen=True)
class SweepPoint:
    """A run's place in a sweep: the swept key and its value (None: the run of a law the
    sweep does not vary, e.g. the fuzzy law in an L sweep)."""

    key: SweepKey
    value: float | None

    def to_dict(self) -> dict[str, Any]:
        """``{"key": ..., "value": ...}``."""
        return {"key": self.key, "value": self.value}


@dataclass(frozen=True)
class Tracking:
    """The error metrics of a finished run (module docstring); vectors have one entry per
    joint."""

    rms: list[float]
    rms_tail: list[float]
    max_abs: list[float]
    peak_torque: list[float]
    chatter: list[float]
    rho_hat_final: float
    L_mean: float

    @classmethod
    def of(cls, res: Result) -> Tracking:
        """The metrics of a run's logs."""
        e = res.error
        tail = slice(len(res.t) // 2, None)
        return cls(
            rms=_list(np.sqrt(np.mean(e**2, axis=0))),
            rms_tail=_list(np.sqrt(np.mean(e[tail] ** 2, axis=0))),
            max_abs=_list(np.max(np.abs(e), axis=0)),
            peak_torque=_list(np.max(np.abs(res.tau), axis=0)),
            chatter=_list(np.sqrt(np.mean(np.diff(res.tau[tail], axis=0) ** 2, axis=0))),
            rho_hat_final=float(res.rho_hat[-1]),
            L_mean=float(np.mean(res.L)),
        )

    def to_dict(self) -> dict[str, Any]:
        """The metrics by key."""
        return {k: getattr(self, k) for k in _TRACKING}


_TRACKING = tuple(f.name for f in fields(Tracking))
"""The error metrics' keys, in the file's order."""


@dataclass(frozen=True)
class RunMetrics:
    """The metrics entry of one run (an entry of metrics.json's ``runs``).

    Attributes:
        scenario: the scenario's name.
        controller: the scenario's law.
        L: the fixed gain, or None (every other law).
        sweep: the run's sweep point, or None outside a sweep.
        file: the .npz of its logs.
        derived: the settings derived from the robot (``RunConfig.derived``), or None.
        cause: why it diverged, or None if it finished.
        tracking: its error metrics, or None if it diverged (they would measure an
            unstable transient, not tracking; its logs up to the divergence are in its .npz).
        save_every: the .npz keeps every k-th sample (and the last).
    """

    scenario: str
    controller: ControllerName
    L: float | None
    sweep: SweepPoint | None
    file: str
    derived: dict[str, Any] | None
    cause: Diagnosis | None
    tracking: Tracking | None
    save_every: int = 1

    @property
    def status(self) -> RunStatus:
        """``finished`` or ``diverged``."""
        return "finished" if self.cause is None else "diverged"

    def to_dict(self) -> dict[str, Any]:
        """The entry as metrics.json holds it."""
        c = self.cause
        out: dict[str, Any] = {
            "scenario": self.scenario,
            "controller": self.controller,
            "L": self.L,
            "sweep": None if self.sweep is None else self.sweep.to_dict(),
            "file": self.file,
            "derived": self.derived,
            "status": self.status,
            "diverged_at": None if c is None else c.t,
            "cause": None if c is None else c.as_dict(),
        }
        out.update(dict.fromkeys(_TRACKING) if self.tracking is None else self.tracking.to_dict())
        out["save_every"] = self.save_every
        return out


@dataclass(frozen=True)
class MetricsDocument:
    """metrics.json's metrics: one entry per run, in run order."""

    runs: tuple[RunMetrics, ...]

    def to_dict(self) -> dict[str, Any]:
        """``{"runs": [entry, ...]}``."""
        return {"runs": [r.to_dict() for r in self.runs]}


def run_record(
    spec: RunSpec, res: Result, diagnosis: Diagnosis | None = None, save_every: int = 1
) -> RunMetrics:
    """The metrics of one run.

    Args:
        spec: the run.
        res: its logs.
        diagnosis: why the run diverged (:func:`sim.diagnose.diagnose`), or None if it
            finished; a diverged run gets no error metrics.
        save_every: the thinning of its .npz.
    """
    sweep = None if spec.sweep_key is None else SweepPoint(spec.sweep_key, spec.sweep_value)
    return RunMetrics(
        spec.scenario,
        spec.controller,
        spec.L,
        sweep,
        f"{spec.stem}.npz",
        spec.config.derived,
        diagnosis,
        None if diagnosis is not None else Tracking.of(res),
        save_every,
    )


def run_metrics(
    spec: RunSpec, res: Result, diagnosis: Diagnosis | None = None, save_every: int = 1
) -> dict[str, Any]:
    """The metrics entry of one run as metrics.json holds it (:func:`run_record`'s dict)."""
    return run_record(spec, res, diagnosis, save_every).to_dict()
