"""Least-squares estimates of the base parameters: OLS and WLS with standard deviations.

WLS weighs each joint's rows by the inverse of that joint's residual variance in the OLS
fit (Gautier's two-step weighting): joints with large torques and noise do not drown the
others. Standard deviations are those of the linear model with the estimated noise,
σ_θ = sqrt(diag(σ² (Wᵀ W)⁻¹)) on the weighted rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg


@dataclass(frozen=True)
class Estimate:
    """One least-squares estimate of θ_b.

    Attributes:
        method: ``ols`` or ``wls``.
        theta: (r,) estimate.
        std: (r,) standard deviations.
        cov: (r, r) covariance.
        residual_rms: (n,) RMS of τ - W θ per joint, unweighted (N m or N).
        cond: condition number of W (of the weighted rows for WLS).
        sigma: (n,) noise standard deviation per joint used for the weights (WLS) or the
            single one of OLS repeated.
    """

    method: str
    theta: np.ndarray
    std: np.ndarray
    cov: np.ndarray
    residual_rms: np.ndarray
    cond: float
    sigma: np.ndarray


def _solve(W: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(θ, (WᵀW)⁻¹, cond) by QR; columns are scaled to unit norm for the condition number."""
    scale = np.linalg.norm(W, axis=0)
    scale[scale == 0] = 1.0
    Q, R = scipy.linalg.qr(W / scale, mode="economic")
    theta = scipy.linalg.solve_triangular(R, Q.T @ y) / scale
    Rinv = scipy.linalg.solve_triangular(R, np.eye(R.shape[0]))
    inv = (Rinv @ Rinv.T) / np.outer(scale, scale)
    s = np.linalg.svd(R, compute_uv=False)
    return theta, inv, float(s[0] / s[-1])


def ols(W: np.ndarray, tau: np.ndarray, n: int) -> Estimate:
    """Ordinary least squares on stacked rows W (N n, r), τ (N n,), n joints."""
    theta, inv, cond = _solve(W, tau)
    res = (tau - W @ theta).reshape(-1, n)
    dof = max(W.shape[0] - W.shape[1], 1)
    sigma2 = float(np.sum(res ** 2) / dof)
    cov = sigma2 * inv
    return Estimate("ols", theta, np.sqrt(np.diag(cov)), cov, np.sqrt(np.mean(res ** 2, 0)),
                    cond, np.full(n, np.sqrt(sigma2)))


def wls(W: np.ndarray, tau: np.ndarray, n: int) -> Estimate:
    """Weighted least squares: OLS, then rows of joint j weighted by 1 / σ_j."""
    first = ols(W, tau, n)
    N = W.shape[0] // n
    res = (tau - W @ first.theta).reshape(N, n)
    dof = max(N - W.shape[1] / n, 1.0)
    sigma = np.sqrt(np.sum(res ** 2, axis=0) / dof)
    sigma = np.where(sigma > 0, sigma, max(float(sigma.max()), 1e-300))
    w = np.tile(1.0 / sigma, N)
    theta, inv, cond = _solve(W * w[:, None], tau * w)
    res = (tau - W @ theta).reshape(N, n)
    wres2 = np.sum((res / sigma) ** 2) / max(W.shape[0] - W.shape[1], 1)
    cov = wres2 * inv
    return Estimate("wls", theta, np.sqrt(np.diag(cov)), cov, np.sqrt(np.mean(res ** 2, 0)),
                    cond, sigma)
