"""Excitation trajectories: periodic finite Fourier series optimized for conditioning.

Joint j follows (Swevers et al. 1997), with ω = 2π f_base and H harmonics,

    q_j(t) = q0_j + Σ_l a_jl / (l ω) sin(l ω t) - b_jl / (l ω) cos(l ω t),

so q, q̇ and q̈ are linear in x = (q0, a, b) and periodic. x minimizes log cond(W_b), the
base regressor stacked over one period, with ``scipy.optimize.minimize`` (SLSQP) subject to
the position, velocity and acceleration limits (margins applied) as linear constraints on
a grid of the period. A seeded random start, shrunk onto the limits, is the initial guess;
after the solve the trajectory is checked on the sampled times and shrunk about q0 if any
sample exceeds a limit, so that every sample respects every limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize

from ..derive.errors import OptionError
from .regression import IdentModel

DEFAULT_ACCELERATION = 8.0
"""rad/s² (m/s²) limit where none is given: URDF has no acceleration limits."""
DEFAULT_VELOCITY = 2.0
"""rad/s (m/s) where the URDF gives no velocity limit."""


@dataclass(frozen=True)
class Fourier:
    """A periodic Fourier trajectory of n joints.

    Attributes:
        base_hz: f_base (Hz); the period is 1 / f_base.
        q0: (n,) offsets (rad or m).
        a, b: (n, H) coefficients (rad/s or m/s).
    """

    base_hz: float
    q0: np.ndarray
    a: np.ndarray
    b: np.ndarray

    @property
    def period(self) -> float:
        """Seconds."""
        return 1.0 / self.base_hz

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇, q̈), each (N, n), at times ``t`` (N,) in seconds."""
        H = self.a.shape[1]
        w = 2 * np.pi * self.base_hz * np.arange(1, H + 1)  # (H,)
        s, c = np.sin(np.outer(t, w)), np.cos(np.outer(t, w))  # (N, H)
        q = self.q0 + (s / w) @ self.a.T - (c / w) @ self.b.T
        dq = c @ self.a.T + s @ self.b.T
        ddq = (-s * w) @ self.a.T + (c * w) @ self.b.T
        return q, dq, ddq

    def to_dict(self) -> dict:
        """JSON-ready coefficients."""
        return {"base_hz": self.base_hz, "harmonics": int(self.a.shape[1]),
                "q0": self.q0.tolist(), "a": self.a.tolist(), "b": self.b.tolist(),
                "formula": "q = q0 + sum_l a_l/(l w) sin(l w t) - b_l/(l w) cos(l w t), "
                           "w = 2 pi base_hz"}


@dataclass(frozen=True)
class Limits:
    """Per-joint limits with margins applied: positions (lo, hi), |q̇| ≤ vel, |q̈| ≤ acc."""

    lo: np.ndarray
    hi: np.ndarray
    vel: np.ndarray
    acc: np.ndarray

    def violation(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> float:
        """Largest excess over any limit (≤ 0 when all hold)."""
        return float(max(np.max(q - self.hi), np.max(self.lo - q),
                         np.max(np.abs(dq) - self.vel), np.max(np.abs(ddq) - self.acc)))


def limits_of(im: IdentModel, margin: float = 0.1,
              acceleration: float = DEFAULT_ACCELERATION) -> Limits:
    """The manifest's joint limits shrunk by ``margin`` (a fraction of the range/limit)."""
    if not 0 <= margin < 0.5:
        raise OptionError("--margin", margin, "give a fraction in [0, 0.5)")
    joints = im.model.manifest.joints
    lo = np.array([j["lower"] if j["lower"] is not None else -np.pi for j in joints])
    hi = np.array([j["upper"] if j["upper"] is not None else np.pi for j in joints])
    lo, hi = np.maximum(lo, -2 * np.pi), np.minimum(hi, 2 * np.pi)
    span = hi - lo
    vel = np.array([j["velocity"] or DEFAULT_VELOCITY for j in joints], dtype=float)
    return Limits(lo + margin * span / 2, hi - margin * span / 2, (1 - margin) * vel,
                  np.full(len(joints), (1 - margin) * acceleration))


@dataclass(frozen=True)
class Excitation:
    """An optimized trajectory and how well it conditions W_b.

    Attributes:
        trajectory: the Fourier trajectory.
        cond: cond(W_b) over one period (the grid of the optimization).
        cond_initial: the same for the random start.
        violation: largest excess over a limit on the sampled times (≤ 0).
        success, message: the optimizer's status.
    """

    trajectory: Fourier
    cond: float
    cond_initial: float
    violation: float
    success: bool
    message: str


def _basis(base_hz: float, H: int, t: np.ndarray):
    """Matrices (N, H) giving q - q0, q̇, q̈ of one joint from its (a, b)."""
    w = 2 * np.pi * base_hz * np.arange(1, H + 1)
    s, c = np.sin(np.outer(t, w)), np.cos(np.outer(t, w))
    return (np.hstack([s / w, -c / w]), np.hstack([c, s]), np.hstack([-s * w, c * w]))


def _split(x: np.ndarray, n: int, H: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return x[:n], x[n:n + n * H].reshape(n, H), x[n + n * H:].reshape(n, H)


def cond_wb(im: IdentModel, traj: Fourier, t: np.ndarray) -> float:
    """cond(W_b) of the base regressor stacked over times ``t``."""
    s = np.linalg.svd(im.stack_base(*traj.sample(t)), compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else np.inf


def random_trajectory(im: IdentModel, limits: Limits, base_hz: float = 0.1,
                      harmonics: int = 5, seed: int = 0, grid: int = 120) -> Fourier:
    """The seeded random start of :func:`optimize`: coefficients uniform in [-1, 1], then
    scaled about the middle of the position range until a limit is reached on the grid."""
    n, H = im.nv, harmonics
    t = np.arange(grid) / (grid * base_hz)
    mid = 0.5 * (limits.lo + limits.hi)
    x = np.concatenate([mid, np.random.default_rng(seed).uniform(-1, 1, 2 * n * H)])
    q0, a, b = _split(_shrunk(x, n, H, limits, _basis(base_hz, H, t), mid), n, H)
    return Fourier(base_hz, q0.copy(), a.copy(), b.copy())


def optimize(im: IdentModel, limits: Limits, base_hz: float = 0.1, harmonics: int = 5,
             seed: int = 0, grid: int = 120, sample_t: np.ndarray | None = None,
             maxiter: int = 100) -> Excitation:
    """Minimize log cond(W_b) over one period subject to ``limits`` on a grid.

    Args:
        im: the identification model.
        limits: from :func:`limits_of`.
        base_hz, harmonics: f_base (Hz) and H.
        seed: seed of the random start (the result is deterministic for it).
        grid: points per period for W_b and the constraints.
        sample_t: times the result must respect every limit at (default: the grid).
        maxiter: SLSQP iterations.
    """
    if base_hz <= 0 or harmonics < 1 or grid < 2 * harmonics + 2:
        raise OptionError("--harmonics", harmonics, "give base_hz > 0, harmonics >= 1 and a "
                          "grid of more than 2 harmonics + 1 points")
    n, H = im.nv, harmonics
    t = np.arange(grid) / (grid * base_hz)
    Bq, Bv, Ba = _basis(base_hz, H, t)
    start = random_trajectory(im, limits, base_hz, harmonics, seed, grid)
    x = np.concatenate([start.q0, start.a.ravel(), start.b.ravel()])

    def traj(x: np.ndarray) -> Fourier:
        q0, a, b = _split(x, n, H)
        return Fourier(base_hz, q0.copy(), a.copy(), b.copy())

    def cost(x: np.ndarray) -> float:
        c = cond_wb(im, traj(x), t)
        return float(np.log(c)) if np.isfinite(c) else 1e3

    A, ub = _constraints(n, H, (Bq, Bv, Ba), limits)
    cons = {"type": "ineq", "fun": lambda x: ub - A @ x, "jac": lambda x: -A}
    c0 = cond_wb(im, traj(x), t)
    sol = scipy.optimize.minimize(cost, x, method="SLSQP", constraints=[cons],
                                  options={"maxiter": maxiter, "ftol": 1e-6})
    best = sol.x if sol.fun <= cost(x) else x
    times = t if sample_t is None else np.asarray(sample_t, dtype=float)
    best = _shrunk(best, n, H, limits, _basis(base_hz, H, times), best[:n])
    result = traj(best)
    return Excitation(result, cond_wb(im, result, t), c0,
                      limits.violation(*result.sample(times)), bool(sol.success),
                      str(sol.message))


def _constraints(n: int, H: int, bases, limits: Limits) -> tuple[np.ndarray, np.ndarray]:
    """A x ≤ ub for lo ≤ q ≤ hi, |q̇| ≤ vel, |q̈| ≤ acc on the grid."""
    Bq, Bv, Ba = bases
    N = Bq.shape[0]
    rows, ub = [], []
    for j in range(n):
        for B, offset, top, bottom in ((Bq, True, limits.hi[j], -limits.lo[j]),
                                       (Bv, False, limits.vel[j], limits.vel[j]),
                                       (Ba, False, limits.acc[j], limits.acc[j])):
            M = np.zeros((N, n + 2 * n * H))
            if offset:
                M[:, j] = 1.0
            M[:, n + j * H:n + (j + 1) * H] = B[:, :H]
            M[:, n + n * H + j * H:n + n * H + (j + 1) * H] = B[:, H:]
            rows += [M, -M]
            ub += [np.full(N, top), np.full(N, bottom)]
    return np.vstack(rows), np.concatenate(ub)


def _shrunk(x: np.ndarray, n: int, H: int, limits: Limits, bases, q0: np.ndarray) -> np.ndarray:
    """x with its oscillation scaled about ``q0`` so that every limit holds on the bases."""
    Bq, Bv, Ba = bases
    _, a, b = _split(x, n, H)
    ab = np.hstack([a, b])  # (n, 2H)
    oq, ov, oa = ab @ Bq.T, ab @ Bv.T, ab @ Ba.T  # (n, N)
    tiny = 1e-300
    room = np.minimum((limits.hi - q0)[:, None] / np.maximum(oq, tiny),
                      (q0 - limits.lo)[:, None] / np.maximum(-oq, tiny))
    ratio = min(1.0, float(np.min(room)),
                float(np.min(limits.vel[:, None] / np.maximum(np.abs(ov), tiny))),
                float(np.min(limits.acc[:, None] / np.maximum(np.abs(oa), tiny))))
    return np.concatenate([q0, (1 - 1e-9) * ratio * x[n:]])
