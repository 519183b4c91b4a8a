"""Per-run metrics for ``metrics.json``, as typed records (:class:`RunMetrics`).

All error metrics are per joint, in rad: ``rms`` over the whole run, ``rms_tail`` over the
last half of the samples, ``max_abs`` over the whole run; ``peak_torque`` is max |tau_i|
(N m); ``chatter`` is the RMS of the torque's sample-to-sample increments over the last
half (N m), a measure of the switching the sampled robust term produces. They are computed
from every sample of the run (the :class:`Result` in memory), whatever its .npz keeps.

``tracking`` states the verdict (:class:`TrackingFlag`): a joint whose ``rms_tail`` exceeds
:data:`TRACKING_FRACTION` (10 %) of its reference amplitude is "not tracking". The amplitude
of joint i is |A_i| of the reference sinusoid; a held joint (A_i = 0) is judged against the
largest |A_j| of the moving joints of its kind (revolute and continuous in rad, prismatic in
m), and not at all (amplitude null) when no joint of its kind moves.

The .npz of a run keeps every ``save_every``-th sample and the last (``save_samples`` in all),
as ``save_dtype`` (``t`` always float64); see :data:`sim.config.SAVE_SAMPLES`.

Every entry says ``status`` (``finished`` or ``diverged``); a diverged run has its time
(``diverged_at``, s, the last logged sample) and its ``cause`` (:mod:`sim.diagnose`: the
kind, the onset, the message naming the setting to change), and null error metrics.
``to_dict()`` gives an entry as metrics.json holds it (the keys in the file's order);
readers of the file read those dicts.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any, Literal

import numpy as np

from .config import SAVE_DTYPE, Result, RunConfig, kept_rows, save_stride
from .diagnose import Diagnosis
from .law_names import ControllerName
from .scenario import RunSpec
from .scenario_settings import SweepKey

RunStatus = Literal["finished", "diverged"]

TRACKING_FRACTION = 0.1
"""A joint whose rms_tail exceeds this fraction of its reference amplitude is flagged as
"not tracking" (:class:`TrackingFlag`)."""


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


def reference_amplitudes(A: Sequence[float], kinds: Sequence[str]) -> list[float | None]:
    """The amplitude each joint's tracking is judged against (module docstring).

    Args:
        A: the reference sinusoids' amplitudes, one per joint.
        kinds: each joint's unit (``rad`` or ``m``): a held joint (A_i = 0) takes the
            largest |A_j| of the joints of its kind, None when none of them moves.
    """
    amp = [abs(float(a)) for a in A]
    largest: dict[str, float] = {}
    for a, k in zip(amp, kinds, strict=True):
        largest[k] = max(largest.get(k, 0.0), a)
    return [a if a > 0 else (largest[k] or None) for a, k in zip(amp, kinds, strict=True)]


@dataclass(frozen=True)
class TrackingFlag:
    """Which joints of a finished run do not track (``tracking`` in metrics.json).

    Attributes:
        fraction: the bar, :data:`TRACKING_FRACTION`.
        amplitude: per joint, the reference amplitude its rms_tail is judged against (rad
            or m; None: a held joint with no moving joint of its kind, not judged).
        not_tracking: the names of the joints with rms_tail > fraction * amplitude (a
            non-finite rms_tail counts as over), in joint order; empty when all track.
    """

    fraction: float
    amplitude: list[float | None]
    not_tracking: list[str]

    @classmethod
    def judge(
        cls,
        names: Sequence[str],
        amplitude: Sequence[float | None],
        rms_tail: Sequence[float],
        fraction: float = TRACKING_FRACTION,
    ) -> TrackingFlag:
        """The verdict on each joint ``names[i]`` from its rms_tail and amplitude."""
        bad = [
            name
            for name, a, e in zip(names, amplitude, rms_tail, strict=True)
            if a is not None and not e <= fraction * a
        ]
        return cls(float(fraction), list(amplitude), bad)

    @classmethod
    def of(cls, cfg: RunConfig, tracking: Tracking) -> TrackingFlag:
        """The verdict on a finished run of ``cfg`` (joint names and kinds from its model's
        manifest, amplitudes from ``cfg.traj``)."""
        joints = cfg.model.manifest.joints
        names = [j.name for j in joints]
        kinds = ["m" if j.type == "prismatic" else "rad" for j in joints]
        return cls.judge(names, reference_amplitudes(_list(cfg.traj.A), kinds), tracking.rms_tail)

    def to_dict(self) -> dict[str, Any]:
        """``{"fraction": ..., "amplitude": [...], "not_tracking": [...]}``."""
        return {
            "fraction": self.fraction,
            "amplitude": self.amplitude,
            "not_tracking": self.not_tracking,
        }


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
        flag: which joints do not track, or None if it diverged.
        save_every: the .npz keeps every k-th sample and the last (:func:`kept_rows`).
        save_samples: the samples the .npz holds.
        save_dtype: the dtype of its arrays (``t`` is float64 in any case).
    """

    scenario: str
    controller: ControllerName
    L: float | None
    sweep: SweepPoint | None
    file: str
    derived: dict[str, Any] | None
    cause: Diagnosis | None
    tracking: Tracking | None
    flag: TrackingFlag | None = None
    save_every: int = 1
    save_samples: int = 0
    save_dtype: str = "float64"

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
        out["tracking"] = None if self.flag is None else self.flag.to_dict()
        out["save_every"] = self.save_every
        out["save_samples"] = self.save_samples
        out["save_dtype"] = self.save_dtype
        return out


@dataclass(frozen=True)
class MetricsDocument:
    """metrics.json's metrics: one entry per run, in run order."""

    runs: tuple[RunMetrics, ...]

    def to_dict(self) -> dict[str, Any]:
        """``{"runs": [entry, ...]}``."""
        return {"runs": [r.to_dict() for r in self.runs]}


def run_record(
    spec: RunSpec,
    res: Result,
    diagnosis: Diagnosis | None = None,
    save_every: int = 1,
    full_resolution: bool = False,
) -> RunMetrics:
    """The metrics of one run, from every sample of ``res``.

    Args:
        spec: the run.
        res: its logs.
        diagnosis: why the run diverged (:func:`sim.diagnose.diagnose`), or None if it
            finished; a diverged run gets no error metrics.
        save_every: the scenario's thinning of its .npz, a lower bound: the .npz keeps at
            most :data:`sim.config.SAVE_SAMPLES` samples (:func:`sim.config.save_stride`).
        full_resolution: the .npz keeps every sample in float64 instead (``save_every``
            ignored).
    """
    sweep = None if spec.sweep_key is None else SweepPoint(spec.sweep_key, spec.sweep_value)
    m = len(res.t)
    every = 1 if full_resolution else save_stride(m, save_every)
    tracking = None if diagnosis is not None else Tracking.of(res)
    return RunMetrics(
        spec.scenario,
        spec.controller,
        spec.L,
        sweep,
        f"{spec.stem}.npz",
        spec.config.derived,
        diagnosis,
        tracking,
        None if tracking is None else TrackingFlag.of(spec.config, tracking),
        every,
        len(kept_rows(m, every)),
        "float64" if full_resolution else SAVE_DTYPE,
    )


def run_metrics(
    spec: RunSpec,
    res: Result,
    diagnosis: Diagnosis | None = None,
    save_every: int = 1,
    full_resolution: bool = False,
) -> dict[str, Any]:
    """The metrics entry of one run as metrics.json holds it (:func:`run_record`'s dict)."""
    return run_record(spec, res, diagnosis, save_every, full_resolution).to_dict()
