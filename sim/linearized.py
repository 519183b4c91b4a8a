"""The sampled error loop of a run, linearized at its logged states (:func:`linearize`):
the spectral radius of the held-torque error map (:func:`sampled_radius`), with K_D alone
and with the robust term's gain, for :mod:`sim.diagnose`. The math is in that module's
docstring and docs/divergence.md."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .config import Result, RunConfig
from .tuning import spectral_radius

MAX_SAMPLES = 2000
"""At most this many logged samples are linearized (evenly spaced, the last one always)."""
UNSTABLE = 1.0 + 1e-9
"""A radius above this is unstable (rounding aside)."""


def loop_matrices(
    law: str,
    M: np.ndarray,
    Mhat: np.ndarray,
    K: np.ndarray,
    lam: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(D, B) of ë = −D ė − B e for a law (docs/controller.md); arrays (..., n, n)."""
    if law == "computed-torque":  # M0 (q̈d − 2Λė − Λ²e) + C0 q̇ + G0
        return np.linalg.solve(M, Mhat * (2.0 * lam)), np.linalg.solve(M, Mhat * lam * lam)
    if law == "pd-gravity":  # G0 − K_D r
        return np.linalg.solve(M, K), np.linalg.solve(M, K * lam)
    # robust, slotine-li: Y(θ)(a) − K_D r, i.e. M̂(q̈d − Λė) + ... − K_D(ė + Λe); Λ scales columns
    return np.linalg.solve(M, Mhat * lam + K), np.linalg.solve(M, K * lam)


def sampled_radius(
    M: np.ndarray, Mhat: np.ndarray, K: np.ndarray, lam: np.ndarray, dt: float, law: str = "robust"
) -> np.ndarray:
    """Spectral radius of the sampled error dynamics (above 1: the sampled loop is unstable).

    Args:
        M: (..., n, n) true mass matrices, kg m².
        Mhat: (..., n, n) the controller's mass matrices (θ0, or θ̂ for Slotine–Li).
        K: (..., n, n) velocity-error gain on r (K_D, plus g Y Yᵀ for the robust term), N m s.
        lam: (n,) diagonal of Λ, 1/s.
        dt: control period, s.
        law: the controller (``sim.law_names.Controller``): which D and B (module docstring).

    Returns:
        (...) radii.
    """
    D, B = loop_matrices(
        law,
        np.asarray(M, float),
        np.asarray(Mhat, float),
        np.asarray(K, float),
        np.asarray(lam, float),
    )
    return np.asarray(spectral_radius(D, B, float(dt)))


def largest_stable(f: Callable[[float], float], hi: float) -> float | None:
    """The largest x in (0, hi] with f(x) <= 1 (f increasing in x), by bisection; None if
    even tiny x are unstable."""
    lo = hi * 1e-6
    if f(lo) > UNSTABLE:
        return None
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) <= UNSTABLE else (lo, mid)
    return lo


@dataclass
class Linearized:
    """The sampled loop at a subsample of a run's logged states (:func:`linearize`)."""

    idx: np.ndarray  # sample indices
    M: np.ndarray  # (k, n, n)
    Mhat: np.ndarray
    YYt: np.ndarray  # (k, n, n)
    g: np.ndarray  # (k,) robust gain applied
    r_kd: np.ndarray  # (k,) radius with K_D alone
    r_rob: np.ndarray  # (k,) radius with K_D + g Y Yᵀ
    M0: np.ndarray  # (k, n, n) nominal mass matrices at the measured q
    K: np.ndarray  # (k, n, n) K_D at each sample


def linearize(cfg: RunConfig, res: Result) -> Linearized | None:
    """The sampled loop linearized at (a subsample of) the run's finite logged states."""
    n = cfg.n
    ok = np.all(np.isfinite(res.q), axis=1) & np.all(np.isfinite(res.dq), axis=1)
    ok &= np.abs(res.q).max(axis=1) <= cfg.q_limit
    cand = np.flatnonzero(ok)
    if cand.size == 0:
        return None
    idx = cand[np.unique(np.linspace(0, cand.size - 1, min(cand.size, MAX_SAMPLES)).astype(int))]
    noise = cfg.noise()
    qm, dqm = res.q[idx], res.dq[idx]
    if noise is not None:
        qm, dqm = qm + noise[idx, :n], dqm + noise[idx, n:]
    qd, dqd, ddqd = cfg.traj.sample(res.t[idx])
    lam, gains = cfg.vec("Lam"), cfg.gains
    e, de = qm - qd, dqm - dqd
    v, a = dqd - lam * e, ddqd - lam * de
    r = dqm - v
    model = cfg.model
    k = idx.size
    M, Mhat, YYt, g = (np.empty((k, n, n)), np.empty((k, n, n)), np.empty((k, n, n)), np.zeros(k))
    M0, K = np.empty((k, n, n)), np.empty((k, n, n))
    robust = cfg.controller == "robust"
    theta_hat = getattr(res, "theta_hat", None)  # Slotine–Li's estimate, when logged
    for i, j in enumerate(idx):
        M[i] = model.mass_matrix(res.q[j], cfg.theta_true)
        M0[i] = model.mass_matrix(qm[i], cfg.theta0)
        Mhat[i] = M0[i] if theta_hat is None else model.mass_matrix(qm[i], theta_hat[j])
        K[i] = gains.K(M0[i])  # K_D at the sample (inertia-weighted: + kd_mass M0)
        Y = model.regressor(qm[i], dqm[i], v[i], a[i])
        YYt[i] = Y @ Y.T
        if robust:
            rho, eps = res.rho_hat[j], res.eps[j]
            nw = float(np.linalg.norm(Y.T @ r[i]))
            g[i] = rho / nw if rho * nw > eps else (rho * rho / eps if eps > 0 else 0.0)
    law = cfg.controller
    r_kd = sampled_radius(M, Mhat, K, lam, cfg.dt, law)
    r_rob = (
        sampled_radius(M, Mhat, K + g[:, None, None] * YYt, lam, cfg.dt, law) if robust else r_kd
    )
    return Linearized(idx, M, Mhat, YYt, g, r_kd, r_rob, M0, K)
