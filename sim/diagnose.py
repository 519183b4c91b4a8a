"""Why a closed-loop run diverged, diagnosed from its logs (:class:`sim.config.Result`).

The C loop stops at the first sample whose state leaves ``q_limit`` / ``dq_limit`` (or whose
torque is not finite); that crossing is the symptom, not the cause. Four causes are told
apart, each with the time it first showed (its onset); the earliest onset is the cause:

- ``stiffness``: the sampled loop is unstable with K_D alone (from the onset on, at the
  share :data:`SUSTAINED` of the logged states). Between samples the torque is
  held, so the error dynamics, linearized at a logged state (M the true mass matrix, M̂ the
  controller's), are ``ë = −D ė − B e`` with ``D = M⁻¹(M̂Λ + K)``, ``B = M⁻¹KΛ`` (K = K_D;
  Spong's and Slotine–Li's laws, M̂ from θ0 or θ̂; computed torque: ``D = 2M⁻¹M̂Λ``,
  ``B = M⁻¹M̂Λ²``; PD + gravity: ``D = M⁻¹K``, ``B = M⁻¹KΛ``) and, over one period dt,
  ``x⁺ = [[I − dt²/2 B, dt I − dt²/2 D], [−dt B, I − dt D]] x``. Its spectral radius above 1
  means K_D·dt is too large against the smallest generalized eigenvalues of M: roughly
  dt·λmax(M⁻¹(K_D + M̂Λ)) ≳ 2.
- ``robust-gain``: the same radius above 1 only with the robust term's gain added to K,
  ``K = K_D + g Y Yᵀ``, where g = ρ̂²/ε inside the boundary layer and ρ̂/‖Yᵀr‖ outside
  (the gain the sampled law applied), and the chatter's amplitude ρ̂‖Y‖_F growing: at the
  divergence more than :data:`RUNAWAY` times its value at the onset, through ρ̂ (ρ̂ running
  away, above RUNAWAY times both its onset value and the true bound ‖θ − θ0‖) or through Y
  (a = q̈_d − Λė grows with the error: a run started at ρ̂ = ρ diverges so within
  milliseconds, ρ̂ unchanged). Beyond its sampled limit alone the robust term only chatters
  with a bounded amplitude (the paper's converged runs spend half their samples there,
  docs/controller.md); it diverges when the amplitude grows.
- ``saturation``: from the onset on, at least half (:data:`SUSTAINED`) of the samples hold
  some joint's torque at ``tau_max``.
- ``joint-limit``: none of the above; the loop was stable and unsaturated when ``|q|`` or
  ``|q̇|`` passed its limit (e.g. a ``q_limit`` below the reference's reach).

A run that fits none (non-finite torque within the limits, a failed model call) is
``unclassified``. Ties go in the order of :data:`CAUSES`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from .advice import FIX_MARGIN, GAMMA_KEY, GAMMA_SOURCE_KEY, bandwidth_of, describe, gain_fix
from .config import STATUS, Result, RunConfig
from .derived import DT_FLOOR
from .linearized import (
    UNSTABLE,
    Linearized,
    largest_stable,
    linearize,
    loop_matrices,
    sampled_radius,
)
from .tuning import MARGIN, nominal_torque_peak

CAUSES = ("stiffness", "adaptation", "robust-gain", "saturation", "joint-limit", "unclassified")
"""Diagnosed causes, in the order that breaks ties between equal onsets."""
SUSTAINED = 0.5
"""A condition's onset is the first sample from which it holds in at least this share of the
samples until the divergence (for the radius, of the linearized samples)."""
_D_TEXT = {
    "computed-torque": "2 M^-1 M_hat Lambda",
    "pd-gravity": "M^-1 K_D",
    "robust": "M^-1 (K_D + M_hat Lambda)",
}
RUNAWAY = 2.0
"""ρ̂ ran away when it ends above RUNAWAY times its onset value and the true bound."""


@dataclass(frozen=True)
class Diagnosis:
    """The cause of one divergence.

    Attributes:
        cause: one of :data:`CAUSES`.
        t: time of the last logged sample (the divergence), s.
        onset: time the cause first showed, s (None for ``unclassified``).
        joint: the joint concerned (0-based), or None.
        value: the measured quantity: the spectral radius (stiffness), g over its sampled
            limit (robust-gain), the saturated share (saturation), |q| or |q̇| (joint-limit);
            None for ``unclassified``.
        limit: what ``value`` is compared with (1, 1, SUSTAINED, the joint limit).
        message: one line: what happened, at which time, and the setting to change.
        settings: the scenario keys to change, each with the value the logs suggest
            (stiffness: the largest stable ``dt`` and ``Kd``; robust-gain: ``eps_min`` for
            the ρ̂ at the onset; joint-limit: the reference's reach) or None (no number).
        fix: one change of scenario settings that the check that found the cause predicts
            to keep the run stable (:mod:`sim.advice`; :func:`sim.advice.apply_fix` applies
            it); empty for ``unclassified``.
    """

    cause: str
    t: float
    onset: float | None
    joint: int | None
    value: float | None
    limit: float | None
    message: str
    settings: dict[str, Any] = field(default_factory=dict)
    fix: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """The diagnosis as a JSON-ready dict (metrics.json's ``cause``)."""
        return asdict(self)


def _first(mask: np.ndarray) -> int | None:
    hits = np.flatnonzero(mask)
    return int(hits[0]) if hits.size else None


def _suffix_share(mask: np.ndarray) -> np.ndarray:
    """share[k] = mean(mask[k:]) along axis 0."""
    count = np.arange(len(mask), 0, -1).reshape((-1,) + (1,) * (mask.ndim - 1))
    return np.cumsum(mask[::-1], axis=0)[::-1] / count


def _onset(mask: np.ndarray) -> int | None:
    """The first k with mask[k] whose share of True from k to the end is >= SUSTAINED: the
    start of the condition that lasted until the divergence (a brief earlier episode that
    passed does not count)."""
    return _first(mask & (_suffix_share(mask) >= SUSTAINED))


def _runaway(cfg: RunConfig, res: Result, j: int) -> bool:
    end = res.rho_hat[-1]
    return bool(end > RUNAWAY * max(res.rho_hat[j], cfg.rho_true()))


def _y_norms(lin: Linearized) -> np.ndarray:
    """‖Y‖_F at each linearized sample (the square root of trace(Y Yᵀ))."""
    return np.sqrt(np.trace(lin.YYt, axis1=1, axis2=2))


def _amplitude_grew(res: Result, lin: Linearized, i: int) -> bool:
    """ρ̂‖Y‖_F at the last linearized sample above RUNAWAY times its value at sample i."""
    amp = res.rho_hat[lin.idx] * _y_norms(lin)
    return bool(amp[-1] > RUNAWAY * amp[i] > 0.0)


def _vec(x: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.3g}" for v in np.ravel(x)) + "]"


def _stiffness(
    cfg: RunConfig,
    res: Result,
    lin: Linearized,
    i: int,
    t: float,
) -> Diagnosis:
    w = int(np.argmax(lin.r_kd))  # the worst logged state: the fix must hold there too
    M, Mh, M0, K, lam = lin.M[w], lin.Mhat[w], lin.M0[w], lin.K[w], cfg.vec("Lam")
    law = cfg.controller
    onset = float(res.t[lin.idx[i]])

    def radius(mh: np.ndarray, k: np.ndarray, la: np.ndarray, dt: float) -> float:
        return float(sampled_radius(M, mh, k, la, dt, law))

    if law == "slotine-li" and radius(M0, K, lam, cfg.dt) <= UNSTABLE:
        # stable with θ̂ = θ0: the estimate made M̂ unlike M, the adaptation is too fast
        c = largest_stable(lambda x: radius(M0 + x * (Mh - M0), K, lam, cfg.dt), 1.0) or 1e-6
        derived = (cfg.derived or {}).get("slotine_li_gamma") is not None
        # a Γ not derived from the loop: derive it; a derived one: scale it by what the
        # worst logged state allows (θ̂ moves about in proportion to Γ)
        drift: dict[str, Any] = (
            {GAMMA_KEY: FIX_MARGIN * c}
            if derived or "payload" not in (cfg.derived or {})
            else {GAMMA_SOURCE_KEY: "derived"}
        )
        return Diagnosis(
            "adaptation",
            t,
            onset,
            None,
            float(lin.r_kd[w]),
            1.0,
            f"parameter estimate drifted from t = {onset:.4f} s: the loop is stable with "
            f"theta_hat = theta0 (spectral radius {radius(M0, K, lam, cfg.dt):.3g}) but "
            f"{lin.r_kd[w]:.3g} > 1 with the M_hat of theta_hat: Gamma is too fast for the "
            f"sampled loop; apply {describe(drift)} ("
            + (
                "predicted stable by the same check)"
                if GAMMA_KEY in drift
                else "the Gamma whose adaptation modes stay overdamped against K_D)"
            ),
            {"gamma": None},
            drift,
        )
    ratio = float(cfg.dt * np.max(np.linalg.eigvals(loop_matrices(law, M, Mh, K, lam)[0]).real))
    dt_ok = largest_stable(lambda d: radius(Mh, K, lam, d), cfg.dt)
    kd_ok = (
        None
        if law == "computed-torque"
        else largest_stable(lambda x: radius(Mh, x * K, lam, cfg.dt), 1.0)
    )
    both = largest_stable(lambda x: radius(Mh, x * K, x * lam, cfg.dt), 1.0)
    robust = law == "robust"
    if robust and dt_ok is not None:  # the robust layer needs room at the new dt too
        rates = -_guard_room(cfg, lin, 0.0)  # max Λ + κ_max: the gains' own share
        dt_ok = min(dt_ok, 1.0 / (MARGIN * rates))  # half of 2 / (dt MARGIN) left to the layer
    if bandwidth_of(cfg) is None and dt_ok is not None and FIX_MARGIN * dt_ok >= DT_FLOOR:
        fix: dict[str, Any] = {"dt": FIX_MARGIN * dt_ok}
    elif kd_ok is not None and bandwidth_of(cfg) is None:
        fix = {"Kd": FIX_MARGIN * kd_ok}
    else:
        fix = gain_fix(cfg, FIX_MARGIN * (both or 1e-6))
    if robust and cfg.layer_room == 0.0:
        fix["layer_guard"] = True
    return Diagnosis(
        "stiffness",
        t,
        onset,
        None,
        float(lin.r_kd[w]),
        1.0,
        f"sampled loop too stiff from t = {onset:.4f} s: "
        f"{'Lambda' if law == 'computed-torque' else 'K_D'}*dt against the smallest "
        f"generalized eigenvalues of M, dt*lambda_max(D) = {ratio:.3g} with D = "
        f"{_D_TEXT.get(law, _D_TEXT['robust'])} (stable below about 2; spectral radius "
        f"{lin.r_kd[w]:.3g} > 1); apply {describe(fix)} (predicted stable by the same "
        "check; substeps do not help)",
        {
            "dt": dt_ok,
            "Kd": None if kd_ok is None else _kd_list(cfg, kd_ok),
        },
        fix,
    )


def _kd_list(cfg: RunConfig, scale: float) -> list[float] | list[list[float]]:
    """Kd scaled, as a scenario writes it (its diagonal when K_D is diagonal)."""
    K = scale * cfg.kd_matrix()
    if np.count_nonzero(K - np.diag(np.diag(K))) == 0:
        return [float(x) for x in np.diag(K)]
    return [[float(x) for x in row] for row in K]


def _robust(cfg: RunConfig, res: Result, lin: Linearized, i: int, t: float) -> Diagnosis:
    M, Mh, lam = lin.M[i], lin.Mhat[i], cfg.vec("Lam")
    K = np.diag(cfg.vec("Kd"))
    g = float(lin.g[i])
    g_lim = (
        largest_stable(lambda x: float(sampled_radius(M, Mh, K + x * lin.YYt[i], lam, cfg.dt)), g)
        or 0.0
    )
    j = int(lin.idx[i])
    onset = float(res.t[j])
    gain = "fuzzy.L_max" if cfg.gain == "fuzzy" else "L"
    eps = float(res.rho_hat[j] ** 2 / g_lim) if g_lim > 0 else None
    ran_away = _runaway(cfg, res, j)
    if ran_away:
        why = (
            f"rho_hat ran away to {res.rho_hat[-1]:.3g} (true bound {cfg.rho_true():.3g}; "
            f"rho_hat grows as {gain}*|Y^T r|)"
        )
    else:
        amp = _y_norms(lin)
        why = (
            f"|Y|_F grew {amp[-1] / amp[i]:.3g}x with rho_hat near {res.rho_hat[j]:.3g} "
            f"(Y's a = ddq_d - Lambda de grows with the error)"
        )
    if cfg.layer_room == 0.0 and _guard_room(cfg, lin) > 0.0:
        fix: dict[str, Any] = {"layer_guard": True}
        how = "eps floored at every sample so the layer's gain stays in the room the gains leave"
    else:  # no room left beside K_D: halve the gains, and guard the layer in the room made
        fix = {**gain_fix(cfg, 0.5), "layer_guard": True}
        how = "half the gains leave room for the layer, which the guard keeps it in"
    return Diagnosis(
        "robust-gain",
        t,
        onset,
        None,
        g / g_lim if g_lim > 0 else None,
        1.0,
        f"robust gain over its sampled limit from t = {onset:.4f} s: rho_hat^2/eps = {g:.3g} "
        f"> {g_lim:.3g} (rho_hat = {res.rho_hat[j]:.3g}, eps = {res.eps[j]:.3g}), and "
        f"{why}; apply {describe(fix)} (predicted stable by the same check: {how})",
        {
            gain: None,
            "eps_min": eps,
            "dt": None,
            **({} if ran_away else {"rho0": None}),
            **({} if cfg.layer_room > 0 else {"layer_guard": True}),
        },
        fix,
    )


def _guard_room(cfg: RunConfig, lin: Linearized, budget: float | None = None) -> float:
    """The layer guard's room (:func:`sim.tuning.layer_room`) the run's gains leave, from
    the logged states: ``budget`` (default 2 / (dt MARGIN)) − max Λ − the stiffest rate of
    (K_D, M0); with ``budget`` = 0, minus the rates the gains take (max Λ + κ_max)."""
    kappa = max(
        float(scipy.linalg.eigh(k, m, eigvals_only=True)[-1])
        for k, m in zip(lin.K, lin.M0, strict=True)
    )
    total = 2.0 / (cfg.dt * MARGIN) if budget is None else budget
    return total - float(np.max(cfg.vec("Lam"))) - kappa


def _saturation(cfg: RunConfig, res: Result) -> tuple[int, int, float] | None:
    """(onset sample, joint, share) of sustained saturation, or None."""
    if cfg.tau_max is None or len(res.t) == 0:
        return None
    lim = cfg.vec("tau_max")
    sat = np.abs(np.nan_to_num(res.tau, nan=0.0)) >= lim * (1.0 - 1e-12)  # (m, n)
    share = _suffix_share(sat)
    hold = (share >= SUSTAINED) & sat
    k = _first(hold.any(axis=1))
    if k is None:
        return None
    joint = int(np.argmax(np.where(hold[k], share[k], -1.0)))
    return k, joint, float(share[k, joint])


def _joint_limit(cfg: RunConfig, res: Result, t: float) -> Diagnosis | None:
    last_q, last_dq = np.abs(res.q[-1]), np.abs(res.dq[-1])
    for name, x, limit, unit in (
        ("q", last_q, cfg.q_limit, "rad"),
        ("dq", last_dq, cfg.dq_limit, "rad/s"),
    ):
        over = np.flatnonzero(~(x <= limit))
        if over.size:
            j = int(over[np.argmax(np.nan_to_num(x[over], nan=np.inf))])
            reach = np.abs(cfg.traj.sample(np.linspace(0.0, cfg.t_end, 2001))[name == "dq"])
            top = float(reach[:, j].max())
            key = "q_limit" if name == "q" else "dq_limit"
            why = (
                f"the reference reaches {top:.3g} {unit} there: raise {key} above it or "
                "make trajectory.amplitude smaller"
                if top >= limit
                else f"the reference stays below {top:.3g} {unit}: raise {key} or start closer "
                "to the reference (initial)"
            )
            fix = {key: max(1.2 * top, limit if top >= limit else 2.0 * limit)}
            return Diagnosis(
                "joint-limit",
                t,
                t,
                j,
                float(x[j]),
                float(limit),
                f"joint {j + 1} passed {key} = {limit:g} {unit} (|{name}| = {x[j]:.4g}) at "
                f"t = {t:.4f} s with the sampled loop stable and unsaturated; {why}; "
                f"apply {describe(fix)}",
                {key: top if top >= limit else None, "trajectory.amplitude": None},
                fix,
            )
    return None


def diagnose(cfg: RunConfig, res: Result) -> Diagnosis:
    """The cause of a diverged run (``res.status != 0``); see the module docstring.

    Args:
        cfg: the run.
        res: its logs, up to the divergence.

    Returns:
        The diagnosis, its message naming the cause, the time and the setting to change.
    """
    t = float(res.t[-1]) if len(res.t) else 0.0
    lin = linearize(cfg, res) if cfg.controller != "none" else None
    onsets: dict[str, float] = {}
    i_kd = i_rob = None
    if lin is not None:
        i_kd, i_rob = _onset(lin.r_kd > UNSTABLE), _onset(lin.r_rob > UNSTABLE)
        if i_kd is not None:
            onsets["stiffness"] = float(res.t[lin.idx[i_kd]])
        if i_rob is not None and (
            _runaway(cfg, res, int(lin.idx[i_rob])) or _amplitude_grew(res, lin, i_rob)
        ):
            onsets["robust-gain"] = float(res.t[lin.idx[i_rob]])
    sat = _saturation(cfg, res)
    if sat is not None:
        onsets["saturation"] = float(res.t[sat[0]])
    if onsets:
        cause = min(onsets, key=lambda c: (onsets[c], CAUSES.index(c)))
        # each onset was set with what its diagnosis reads (lin and the index, or sat)
        if cause == "stiffness" and lin is not None and i_kd is not None:
            return _stiffness(cfg, res, lin, i_kd, t)
        if cause == "robust-gain" and lin is not None and i_rob is not None:
            return _robust(cfg, res, lin, i_rob, t)
        if sat is not None:  # the cause is saturation
            _, j, share = sat
            lims = cfg.vec("tau_max")
            lim = lims[j]
            need = nominal_torque_peak(cfg.model, cfg.theta_true, cfg.traj, cfg.t_end)
            raised = np.maximum(lims, 1.5 * need)
            hit = np.any(np.abs(np.nan_to_num(res.tau)) >= lims * (1.0 - 1e-12), axis=0)
            raised[hit] = np.maximum(raised[hit], 4.0 * lims[hit])
            fix = {"tau_max": [float(x) for x in raised]}
            return Diagnosis(
                "saturation",
                t,
                onsets[cause],
                j,
                share,
                SUSTAINED,
                f"torque saturated from t = {onsets[cause]:.4f} s: joint {j + 1} held at "
                f"tau_max = {lim:g} N m in {100 * share:.0f} % of the samples until the "
                f"divergence; apply {describe(fix)} (1.5x the torque the reference needs "
                "with the true payload, 4x each limit hit) or ask less of it (smaller "
                "trajectory.amplitude or omega, lighter payload)",
                {"tau_max": None, "trajectory.amplitude": None},
                fix,
            )
    limit = _joint_limit(cfg, res, t)
    if limit is not None:
        return limit
    state = STATUS.get(res.status, f"status {res.status}")
    return Diagnosis(
        "unclassified",
        t,
        None,
        None,
        None,
        None,
        f"the loop stopped at t = {t:.4f} s ({state}) with no cause found in the "
        "logs; look at the .npz, and try a shorter dt or smaller gains",
    )
