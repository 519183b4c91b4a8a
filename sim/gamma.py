"""Slotine-Li's adaptation gain Gamma: scaled per parameter from one stiffness, or derived
from the loop it closes and the parameters' prior uncertainty (the law itself is generated:
armdyn.controller.laws)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..derive.loader import CompiledModel
from .trajectory import Sinusoids

if TYPE_CHECKING:
    from .tuning import LoopGains

SCALE_SAMPLES = 500
"""Samples of the desired trajectory that :func:`scaled_gamma` averages over."""
SCALE_FLOOR = 1e-3
"""Columns of Y weaker than this fraction of the strongest are scaled as if this strong."""


def scaled_gamma(
    model: CompiledModel, traj: Sinusoids, t_end: float, stiffness: float
) -> np.ndarray:
    """Gamma's diagonal from one number: each parameter adapts at the same rate in torque.

    A parameter's characteristic magnitude c_j is the change of it that moves the torque by
    1 N m RMS along the desired trajectory: c_j = 1 / s_j, s_j^2 = mean over the samples of
    |Y_j(q_d, dq_d, dq_d, ddq_d)|^2 (column j of Y, N m per unit of theta_j). Then

        gamma_j = stiffness * n / (p_active * s_j^2),

    so that the adaptation's torque-space gain Y Gamma Y^T (d tau/dt = -Y Gamma Y^T r) has a
    mean trace of n * stiffness along the trajectory: ``stiffness`` (N m/rad) is the
    per-joint torque that one rad of integrated sliding error r builds up, comparable to
    K_D Lam. Columns that are zero along the trajectory (parameters with no effect there)
    get gamma_j = 0; columns weaker than SCALE_FLOOR of the strongest are scaled as if that
    strong, so no gain is unbounded.

    Args:
        model: the generated model (any parameterization).
        traj: the desired trajectory.
        t_end: horizon, s (the samples span [0, t_end]).
        stiffness: N m/rad, >= 0.

    Returns:
        (p,) gamma_j, each in (unit of theta_j)^2 / J.
    """
    n, p = model.nv, model.n_params
    sq = np.zeros(p)
    ts = np.linspace(0.0, t_end, SCALE_SAMPLES)
    for t in ts:
        qd, dqd, ddqd = traj(float(t))
        Y = model.regressor(qd, dqd, dqd, ddqd)
        sq += np.sum(Y * Y, axis=0)
    sq /= ts.size
    top = float(np.max(sq))
    active = sq > 1e-24 * top if top > 0.0 else np.zeros(p, bool)
    gamma = np.zeros(p)
    if np.any(active):
        s2 = np.maximum(sq[active], SCALE_FLOOR**2 * top)
        gamma[active] = float(stiffness) * n / (int(np.sum(active)) * s2)
    return gamma


ADAPT_RATIO = 0.0005
"""A derived Γ puts the fastest adaptation mode at this fraction of critical damping."""


def derived_gamma(
    model: CompiledModel,
    traj: Sinusoids,
    t_end: float,
    gains: LoopGains,
    sigma: np.ndarray,
) -> tuple[np.ndarray, dict[str, Any]]:
    """Slotine–Li's Γ from the loop it closes and the parameters' prior uncertainty.

    Shape: Γ_j ∝ σ_j², the prior variance of parameter j (:func:`sim.payload.prior_uncertainty`,
    as the initial covariance of a recursive least-squares estimate): each body's
    parameters move in proportion to its own size, so a light body (a finger) cannot be
    given a mass that destabilizes its loop, and the payload's body moves by the payload's
    size. Scale: near the reference, with M ṙ + K_D r = Y θ̃ and θ̃̇ = −Γ Yᵀ r, the torque
    error obeys M r̈ + K_D ṙ + G r ≈ 0, G = Y Γ Yᵀ; each mode of (G, M) with rate κ_G is
    overdamped while κ_G ≤ (κ_K / 2)², κ_K the slowest rate of (K_D, M). Γ is scaled so
    that over the reference the fastest adaptation mode is at :data:`ADAPT_RATIO` of that
    bound.

    Args:
        model: the generated model.
        traj: the desired trajectory.
        t_end: horizon, s.
        gains: the sliding loop's K_D(q) (:class:`sim.tuning.LoopGains`).
        sigma: (p,) prior standard deviations, the model's units.

    Returns:
        ((p,) gamma_j, each in (unit of theta_j)^2 / J; a record: the scale on σ², the
        fastest κ_G / (κ_K / 2)² at scale 1, κ_K's smallest value, 1/s).
    """
    from scipy.linalg import eigh

    from .tuning import N_SAMPLES, trajectory_samples

    shape = np.asarray(sigma, float) ** 2
    worst, k_slow = 0.0, np.inf
    for t in trajectory_samples(traj, t_end, N_SAMPLES // 2):
        qd, dqd, ddqd = traj(float(t))
        M = model.mass_matrix(qd)
        Y = model.regressor(qd, dqd, dqd, ddqd)
        kappa_k = float(eigh(gains.K(M), M, eigvals_only=True)[0])
        kappa_g = float(eigh((Y * shape) @ Y.T, M, eigvals_only=True)[-1])
        k_slow = min(k_slow, kappa_k)
        worst = max(worst, kappa_g / (0.5 * kappa_k) ** 2)
    scale = ADAPT_RATIO / worst if worst > 0.0 else 0.0
    return scale * shape, {"scale": scale, "ratio_at_unit_scale": worst, "kappa_k_min": k_slow}
