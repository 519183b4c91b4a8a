"""Least squares from normal equations accumulated in chunks: W_b is never held whole
(``armdyn identify`` works this way).

For N samples the stacked W_b is (N n, r): 10⁶ UR5 samples are 2.6 GB. WLS needs only,
per joint j, G_j = W_jᵀ W_j (r, r), b_j = W_jᵀ τ_j (r,) and τ_jᵀ τ_j, W_j the rows of
joint j. :func:`normal_equations` accumulates them over chunks of ``chunk`` samples (the
regressor written into one reused, cache-sized buffer); :func:`wls_normal` gives the same
estimate as :func:`identify.estimate.wls` from them (forming WᵀW squares the condition
number, fine for the cond(W_b) ≲ 10⁴ of an excitation: relative rounding ~10⁻⁸).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..derive.arrays import FloatArray, IndexArray
from .estimate import Estimate, joint_noise
from .regression import IdentModel

CHUNK = 2048
"""Samples per chunk: UR5's Y for 2048 samples is 5.9 MB."""


@dataclass(frozen=True)
class NormalEquations:
    """Per-joint sums over N samples: G (n, r, r), b (n, r), tt (n,) and N."""

    G: FloatArray
    b: FloatArray
    tt: FloatArray
    N: int


def normal_equations(
    im: IdentModel,
    q: FloatArray,
    dq: FloatArray,
    ddq: FloatArray,
    tau: FloatArray,
    chunk: int = CHUNK,
) -> NormalEquations:
    """Accumulate W_jᵀ W_j, W_jᵀ τ_j and τ_jᵀ τ_j over (N, n) samples in chunks."""
    n, N, r = im.nv, len(q), len(im.columns)
    p = im.model.n_params
    cols = np.asarray(im.columns)
    buf = np.empty((min(chunk, N), n, p))
    G, b, tt = np.zeros((n, r, r)), np.zeros((n, r)), np.zeros(n)
    eye = np.eye(n)
    nz = _row_structure(im, cols)
    for s in range(0, N, chunk):
        e = min(N, s + chunk)
        Y = im.model.regressor_batch(q[s:e], dq[s:e], dq[s:e], ddq[s:e], out=buf[: e - s])
        full = np.concatenate([Y, np.broadcast_to(eye, (e - s, n, n))], axis=2)
        for j in range(n):
            Z = np.ascontiguousarray(full[:, j, cols[nz[j]]])  # joint j's structural nonzeros
            G[j][np.ix_(nz[j], nz[j])] += Z.T @ Z
            b[j][nz[j]] += Z.T @ tau[s:e, j]
        tt += np.sum(tau[s:e] ** 2, axis=0)
    return NormalEquations(G, b, tt, N)


def _row_structure(im: IdentModel, cols: IndexArray, states: int = 16) -> list[IndexArray]:
    """Per joint j, the base columns that are not structurally zero in joint j's row (a
    body's parameters reach only its ancestors' joints): from seeded random states, where
    an entry that is not identically zero is non-zero with probability 1."""
    n, rng = im.nv, np.random.default_rng(0)
    q, dq, a = (rng.uniform(-2.0, 2.0, (states, n)) for _ in range(3))
    full = np.abs(im.stack(q, dq, a)).reshape(states, n, -1)[:, :, cols].max(axis=0)
    return [np.flatnonzero(full[j] > 0) for j in range(n)]


def _solve(G: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(θ, G⁻¹) by Cholesky of the column-scaled Gram matrix."""
    scale = np.sqrt(np.diag(G))
    scale[scale == 0] = 1.0
    Gs = G / np.outer(scale, scale)
    c = scipy.linalg.cho_factor(Gs)
    theta = scipy.linalg.cho_solve(c, b / scale) / scale
    inv = scipy.linalg.cho_solve(c, np.eye(len(b))) / np.outer(scale, scale)
    return theta, inv


def cond_normal(ne: NormalEquations) -> float:
    """cond(W_b) of the accumulated samples (:data:`identify.regression.COND_DEFINITION`):
    √(λ_max / λ_min) of the unweighted, unscaled Gram matrix Σ_j W_jᵀ W_j."""
    ev = np.linalg.eigvalsh(ne.G.sum(0))
    return float(np.sqrt(ev[-1] / ev[0])) if ev[0] > 0 else float("inf")


def _rss(ne: NormalEquations, theta: FloatArray) -> FloatArray:
    """(n,) Σ over samples of (τ_j − W_j θ)²."""
    quadratic: FloatArray = np.einsum("r,jrs,s->j", theta, ne.G, theta)
    return ne.tt - 2 * ne.b @ theta + quadratic


def ols_normal(ne: NormalEquations) -> Estimate:
    """:func:`identify.estimate.ols` from normal equations."""
    n, r, N = ne.G.shape[0], ne.G.shape[1], ne.N
    theta, inv = _solve(ne.G.sum(0), ne.b.sum(0))
    rss = np.maximum(_rss(ne, theta), 0.0)
    sigma2 = float(np.sum(rss) / max(N * n - r, 1))
    cov = sigma2 * inv
    return Estimate(
        "ols",
        theta,
        np.sqrt(np.diag(cov)),
        cov,
        np.sqrt(rss / N),
        np.full(n, np.sqrt(sigma2)),
        joint_noise(rss, N, r),
    )


def wls_normal(ne: NormalEquations) -> Estimate:
    """:func:`identify.estimate.wls` from normal equations (same θ, σ, cond, residuals)."""
    n, r, N = ne.G.shape[0], ne.G.shape[1], ne.N
    theta, _ = _solve(ne.G.sum(0), ne.b.sum(0))
    sigma = joint_noise(_rss(ne, theta), N, r)
    sigma = np.where(sigma > 0, sigma, max(float(sigma.max()), 1e-300))
    w2 = 1.0 / sigma**2
    theta, inv = _solve(np.einsum("j,jrs->rs", w2, ne.G), w2 @ ne.b)
    rss = np.maximum(_rss(ne, theta), 0.0)
    cov = float(np.sum(rss * w2) / max(N * n - r, 1)) * inv
    return Estimate(
        "wls", theta, np.sqrt(np.diag(cov)), cov, np.sqrt(rss / N), sigma, joint_noise(rss, N, r)
    )


def weighted_factor(ne: NormalEquations, weights: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(R, y) with RᵀR = Σ_j w_j² G_j and Rᵀy = Σ_j w_j² b_j, ``weights`` (n,) per joint:
    the R and Qᵀτ of a QR of the weighted W_b (up to row signs), for the consistent fit."""
    w2 = np.asarray(weights, dtype=float) ** 2
    R = scipy.linalg.cholesky(np.einsum("j,jrs->rs", w2, ne.G), lower=False)
    return R, scipy.linalg.solve_triangular(R, w2 @ ne.b, trans="T")


def predict(
    im: IdentModel,
    q: FloatArray,
    dq: FloatArray,
    ddq: FloatArray,
    theta_full: FloatArray,
    chunk: int = CHUNK,
) -> FloatArray:
    """(N, n) torques W_full θ_full, assembled chunk by chunk (W is never held whole)."""
    n, N, p = im.nv, len(q), im.model.n_params
    out = np.empty((N, n))
    buf = np.empty((min(chunk, N), n, p))
    for s in range(0, N, chunk):
        e = min(N, s + chunk)
        Y = im.model.regressor_batch(q[s:e], dq[s:e], dq[s:e], ddq[s:e], out=buf[: e - s])
        out[s:e] = Y @ theta_full[:p] + theta_full[p:]
    return out


def embed(im: IdentModel, theta_base: FloatArray) -> FloatArray:
    """θ_full with θ_b at the base columns and 0 elsewhere: W_full embed(θ_b) = W_b θ_b."""
    theta = np.zeros(len(im.names))
    theta[list(im.columns)] = theta_base
    return theta
