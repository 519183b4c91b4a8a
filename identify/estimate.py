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

from ..derive.arrays import FloatArray


@dataclass(frozen=True)
class Estimate:
    """One least-squares estimate of θ_b.

    Attributes:
        method: ``ols`` or ``wls``.
        theta: (r,) estimate.
        std: (r,) standard deviations.
        cov: (r, r) covariance.
        residual_rms: (n,) RMS of τ - W θ per joint, unweighted (N m or N).
        sigma: (n,) noise standard deviation per joint used for the weights (WLS: from the
            OLS residuals) or the single one of OLS repeated.
        noise: (n,) noise standard deviation per joint estimated from this estimate's own
            residuals, sqrt(Σ_k r_jk² / (N - r / n)) (N m or N): what the report shows.
    """

    method: str
    theta: FloatArray
    std: FloatArray
    cov: FloatArray
    residual_rms: FloatArray
    sigma: FloatArray
    noise: FloatArray


def _solve(W: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(θ, (WᵀW)⁻¹) by QR of W with columns scaled to unit norm."""
    scale = np.linalg.norm(W, axis=0)
    scale[scale == 0] = 1.0
    Q, R = scipy.linalg.qr(W / scale, mode="economic")
    theta = scipy.linalg.solve_triangular(R, Q.T @ y) / scale
    Rinv = scipy.linalg.solve_triangular(R, np.eye(R.shape[0]))
    inv = (Rinv @ Rinv.T) / np.outer(scale, scale)
    return theta, inv


def joint_noise(rss: FloatArray, N: int, r: int) -> FloatArray:
    """(n,) per-joint noise σ from residual sums of squares ``rss`` (n,) over N samples with
    r parameters fitted (r / n degrees of freedom charged to each joint)."""
    n = len(rss)
    return np.sqrt(np.maximum(rss, 0.0) / max(N - r / n, 1.0))


def ols(W: FloatArray, tau: FloatArray, n: int) -> Estimate:
    """Ordinary least squares on stacked rows W (N n, r), τ (N n,), n joints."""
    theta, inv = _solve(W, tau)
    res = (tau - W @ theta).reshape(-1, n)
    dof = max(W.shape[0] - W.shape[1], 1)
    sigma2 = float(np.sum(res**2) / dof)
    cov = sigma2 * inv
    return Estimate(
        "ols",
        theta,
        np.sqrt(np.diag(cov)),
        cov,
        np.sqrt(np.mean(res**2, 0)),
        np.full(n, np.sqrt(sigma2)),
        joint_noise(np.sum(res**2, 0), len(res), W.shape[1]),
    )


def wls(W: FloatArray, tau: FloatArray, n: int) -> Estimate:
    """Weighted least squares: OLS, then rows of joint j weighted by 1 / σ_j."""
    first = ols(W, tau, n)
    N = W.shape[0] // n
    sigma = first.noise
    sigma = np.where(sigma > 0, sigma, max(float(sigma.max()), 1e-300))
    w = np.tile(1.0 / sigma, N)
    theta, inv = _solve(W * w[:, None], tau * w)
    res = (tau - W @ theta).reshape(N, n)
    wres2 = np.sum((res / sigma) ** 2) / max(W.shape[0] - W.shape[1], 1)
    cov = wres2 * inv
    return Estimate(
        "wls",
        theta,
        np.sqrt(np.diag(cov)),
        cov,
        np.sqrt(np.mean(res**2, 0)),
        sigma,
        joint_noise(np.sum(res**2, 0), N, W.shape[1]),
    )
