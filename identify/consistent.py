"""The physically consistent estimate: log-Cholesky parameters and nonlinear least squares.

Each body's standard parameters θ = [m, h, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] form the
pseudo-inertia J = [[Σ, h], [hᵀ, m]] with Σ = ½ tr(I) 1 - I; a rigid body has J ⪰ 0
(Wensing, Kim & Slotine 2017). Rucker & Wensing (2022) write J = U Uᵀ with

    U = e^α [[e^d1, s12, s13, t1], [0, e^d2, s23, t2], [0, 0, e^d3, t3], [0, 0, 0, 1]],

so every φ = (α, d, s, t) ∈ R¹⁰ is a physical body (J ≻ 0) and every J ≻ 0 has one φ.
The fit is unconstrained in φ: ``scipy.optimize.least_squares`` (trust region reflective;
friction bounded ≥ 0) minimizes ‖R (K θ_full(φ) - θ̂_b)‖² — with W_b = Q R on the weighted
rows this is the torque residual of all samples up to a constant — plus a small pull
``PRIOR_WEIGHT`` towards the URDF's bodies that only decides the directions the data
cannot see (the standard parameters beyond the base ones).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize

from ..derive.arrays import FloatArray
from .regression import IdentModel

PRIOR_WEIGHT = 1e-3
"""Weight of the prior residual relative to the smallest singular value of R."""
MIN_EIG = 1e-9
"""Smallest eigenvalue (kg m², kg) a starting pseudo-inertia is lifted to."""


def pseudo_inertia(theta: FloatArray) -> FloatArray:
    """(4, 4) J of one body's (10,) standard parameters."""
    m, h = theta[0], theta[1:4]
    i_o = np.array(
        [
            [theta[4], theta[5], theta[7]],
            [theta[5], theta[6], theta[8]],
            [theta[7], theta[8], theta[9]],
        ]
    )
    J = np.zeros((4, 4))
    J[:3, :3] = 0.5 * np.trace(i_o) * np.eye(3) - i_o
    J[:3, 3] = J[3, :3] = h
    J[3, 3] = m
    return J


def theta_of_pseudo(J: FloatArray) -> FloatArray:
    """(10,) standard parameters of a (4, 4) pseudo-inertia."""
    S = J[:3, :3]
    i_o = np.trace(S) * np.eye(3) - S
    return np.array(
        [J[3, 3], *J[:3, 3], i_o[0, 0], i_o[0, 1], i_o[1, 1], i_o[0, 2], i_o[1, 2], i_o[2, 2]]
    )


def theta_of_phi(phi: FloatArray) -> FloatArray:
    """(10,) θ of one body's log-Cholesky parameters φ = (α, d1, d2, d3, s12, s23, s13, t)."""
    a, d1, d2, d3, s12, s23, s13, t1, t2, t3 = phi
    U = np.exp(a) * np.array(
        [
            [np.exp(d1), s12, s13, t1],
            [0.0, np.exp(d2), s23, t2],
            [0.0, 0.0, np.exp(d3), t3],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    return theta_of_pseudo(U @ U.T)


def phi_of_theta(theta: FloatArray) -> FloatArray:
    """φ of the nearest body with J ⪰ MIN_EIG (eigenvalues lifted) to a body's θ."""
    J = pseudo_inertia(theta)
    w, V = np.linalg.eigh(J)
    scale = max(float(np.abs(w).max()), 1e-6)
    J = (V * np.maximum(w, MIN_EIG * scale)) @ V.T
    P = np.eye(4)[::-1]
    U = P @ np.linalg.cholesky(P @ J @ P) @ P  # upper triangular, J = U Uᵀ
    a = np.log(U[3, 3])
    U = U / U[3, 3]
    return np.array(
        [
            a,
            np.log(U[0, 0]),
            np.log(U[1, 1]),
            np.log(U[2, 2]),
            U[0, 1],
            U[1, 2],
            U[0, 2],
            U[0, 3],
            U[1, 3],
            U[2, 3],
        ]
    )


def is_physical(theta: FloatArray, rtol: float = 1e-12) -> bool:
    """Whether one body's (10,) θ has m > 0 and J ⪰ 0 up to rounding: its smallest
    eigenvalue ≥ −rtol × its largest. (A fit that drives a body to the boundary, e.g. a
    thin rod, leaves eigenvalues of order −1e-16 × the largest from rounding alone.)"""
    eig = np.linalg.eigvalsh(pseudo_inertia(theta))
    return bool(theta[0] > 0 and eig[0] >= -rtol * abs(eig[-1]))


@dataclass(frozen=True)
class ConsistentEstimate:
    """The physically consistent θ_full and its fit.

    Attributes:
        theta: (P,) θ_full: every body physical, friction ≥ 0.
        theta_base: (r,) K θ.
        cost: final ½‖residual‖² of the data term (weighted torque units).
        success, message: the solver's status.
        nfev: residual evaluations.
    """

    theta: FloatArray
    theta_base: FloatArray
    cost: float
    success: bool
    message: str
    nfev: int


def consistent_estimate(
    im: IdentModel,
    W_b: FloatArray | None = None,
    tau: FloatArray | None = None,
    weights: FloatArray | None = None,
    prior: FloatArray | None = None,
    *,
    factor: tuple[FloatArray, FloatArray] | None = None,
) -> ConsistentEstimate:
    """Fit a physically consistent θ_full to τ ≈ W_b K θ_full.

    Args:
        im: the identification model (K, names, the URDF's θ).
        W_b: (N n, r) base regressor rows.
        tau: (N n,) torques.
        weights: (N n,) row weights (e.g. 1 / σ_joint of WLS); None for 1.
        prior: (P,) θ_full the unseen directions are pulled to; default the URDF's.
        factor: instead of W_b, tau and weights: (R (r, r), y (r,)) with RᵀR = W_bᵀW_b and
            Rᵀy = W_bᵀτ on the weighted rows (:func:`identify.normal.weighted_factor`).
    """
    n, ns = im.nv, im.n_standard
    if factor is None:
        if W_b is None or tau is None:
            raise TypeError("consistent_estimate takes W_b and tau, or factor")
        w = np.ones(len(tau)) if weights is None else np.asarray(weights, dtype=float)
        Q, R = np.linalg.qr(W_b * w[:, None])
        y = Q.T @ (tau * w)
    else:
        R, y = factor
    prior = im.theta_urdf if prior is None else np.asarray(prior, dtype=float)
    s_min = float(np.linalg.svd(R, compute_uv=False)[-1])
    body_scale = np.array([max(prior[10 * b], 1e-2) for b in range(n)])
    reg = PRIOR_WEIGHT * s_min / np.repeat(body_scale, 10)
    P = len(im.names)
    friction = np.arange(ns, P - n)  # viscous and Coulomb: physical ones are >= 0

    def unpack(x: FloatArray) -> FloatArray:
        theta = np.empty(P)
        for b in range(n):
            theta[10 * b : 10 * b + 10] = theta_of_phi(x[10 * b : 10 * b + 10])
        theta[ns:] = x[ns:]
        return theta

    def residual(x: FloatArray) -> FloatArray:
        theta = unpack(x)
        return np.concatenate([R @ (im.K @ theta) - y, reg * (theta[:ns] - prior[:ns])])

    RK = R @ im.K

    def jacobian(x: FloatArray) -> FloatArray:
        dtheta = np.zeros((P, P))  # block diagonal: body b's θ depends on its φ only
        for b in range(n):
            sl = slice(10 * b, 10 * b + 10)
            dtheta[sl, sl] = _dtheta_dphi(x[sl])
        dtheta[ns:, ns:] = np.eye(P - ns)
        return np.vstack([RK @ dtheta, reg[:, None] * dtheta[:ns]])

    x0 = np.concatenate(
        [
            *(phi_of_theta(prior[10 * b : 10 * b + 10]) for b in range(n)),
            np.maximum(prior[ns:], 0.0),
        ]
    )
    x0[friction] = np.maximum(x0[friction], 1e-9)
    lower = np.full(P, -np.inf)
    lower[friction] = 0.0
    sol = scipy.optimize.least_squares(
        residual,
        x0,
        bounds=(lower, np.inf),
        method="trf",
        jac=jacobian,
        x_scale="jac",
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=500,
    )
    theta = unpack(sol.x)
    data = R @ (im.K @ theta) - y
    return ConsistentEstimate(
        theta,
        im.K @ theta,
        0.5 * float(data @ data),
        bool(sol.success),
        str(sol.message),
        int(sol.nfev),
    )


def _dtheta_dphi(phi: FloatArray, step: float = 1e-6) -> FloatArray:
    """(10, 10) ∂θ/∂φ of one body by central differences (θ(φ) is a smooth polynomial-exp)."""
    out = np.empty((10, 10))
    for k in range(10):
        e = np.zeros(10)
        e[k] = step
        out[:, k] = (theta_of_phi(phi + e) - theta_of_phi(phi - e)) / (2 * step)
    return out
