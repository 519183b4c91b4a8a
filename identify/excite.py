"""Excitation trajectories: periodic finite Fourier series optimized for conditioning.

Joint j follows (Swevers et al. 1997), with ω = 2π f_base and H harmonics,

    q_j(t) = q0_j + Σ_l a_jl / (l ω) sin(l ω t) - b_jl / (l ω) cos(l ω t),

so q, q̇ and q̈ are linear in x = (q0, a, b) and periodic. x minimizes log cond(W_b), the
base regressor stacked over one period, with ``scipy.optimize.minimize`` (SLSQP, exact
gradients: :mod:`identify.sensitivity`) subject to the position, velocity and acceleration
limits (margins applied) as linear constraints on a grid of the period and the effort
limits of the nominal (URDF) torques as nonlinear ones. Seeded random starts, shrunk onto
the limits, are the initial guesses; after the solve the trajectory is checked on the
sampled times and shrunk about q0 if any sample exceeds a limit, so that every sample
respects every limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.optimize

from ..derive.arrays import FloatArray
from ..derive.errors import OptionError
from .regression import IdentModel

DEFAULT_ACCELERATION = 8.0
"""rad/s² (m/s²) limit where none is given: URDF has no acceleration limits."""
DEFAULT_VELOCITY = 2.0
"""rad/s (m/s) where the URDF gives no velocity limit."""
Bases = tuple[FloatArray, FloatArray, FloatArray]
"""(N, 2H) matrices giving q - q0, q̇, q̈ of one joint from its (a, b) (:func:`_basis`)."""


@dataclass(frozen=True)
class Fourier:
    """A periodic Fourier trajectory of n joints.

    Attributes:
        base_hz: f_base (Hz); the period is 1 / f_base.
        q0: (n,) offsets (rad or m).
        a, b: (n, H) coefficients (rad/s or m/s).
    """

    base_hz: float
    q0: FloatArray
    a: FloatArray
    b: FloatArray

    @property
    def period(self) -> float:
        """Seconds."""
        return 1.0 / self.base_hz

    def sample(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(q, q̇, q̈), each (N, n), at times ``t`` (N,) in seconds."""
        H = self.a.shape[1]
        w = 2 * np.pi * self.base_hz * np.arange(1, H + 1)  # (H,)
        s, c = np.sin(np.outer(t, w)), np.cos(np.outer(t, w))  # (N, H)
        q = self.q0 + (s / w) @ self.a.T - (c / w) @ self.b.T
        dq = c @ self.a.T + s @ self.b.T
        ddq = (-s * w) @ self.a.T + (c * w) @ self.b.T
        return q, dq, ddq

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready coefficients."""
        return {
            "base_hz": self.base_hz,
            "harmonics": int(self.a.shape[1]),
            "q0": self.q0.tolist(),
            "a": self.a.tolist(),
            "b": self.b.tolist(),
            "formula": "q = q0 + sum_l a_l/(l w) sin(l w t) - b_l/(l w) cos(l w t), "
            "w = 2 pi base_hz",
        }


@dataclass(frozen=True)
class Limits:
    """Per-joint limits with margins applied: positions (lo, hi), |q̇| ≤ vel, |q̈| ≤ acc and
    |τ| ≤ effort (N m or N; inf where the URDF gives none) for the nominal torques."""

    lo: FloatArray
    hi: FloatArray
    vel: FloatArray
    acc: FloatArray
    effort: FloatArray | None = None

    def violation(
        self, q: FloatArray, dq: FloatArray, ddq: FloatArray, tau: FloatArray | None = None
    ) -> float:
        """Largest excess over any limit (≤ 0 when all hold); τ (N, n) if given."""
        worst = max(
            np.max(q - self.hi),
            np.max(self.lo - q),
            np.max(np.abs(dq) - self.vel),
            np.max(np.abs(ddq) - self.acc),
        )
        if tau is not None and self.effort is not None:
            worst = max(worst, np.max(np.abs(tau) - self.effort))
        return float(worst)


def limits_of(
    im: IdentModel, margin: float = 0.1, acceleration: float = DEFAULT_ACCELERATION
) -> Limits:
    """The manifest's joint limits shrunk by ``margin`` (a fraction of the range/limit)."""
    if not 0 <= margin < 0.5:
        raise OptionError("--margin", margin, "give a fraction in [0, 0.5)")
    joints = im.model.manifest.limits
    lo, hi = np.array([lim.range for lim in joints]).T
    lo, hi = np.maximum(lo, -2 * np.pi), np.minimum(hi, 2 * np.pi)
    span = hi - lo
    vel = np.array([lim.velocity or DEFAULT_VELOCITY for lim in joints], dtype=float)
    effort = np.array([lim.effort or np.inf for lim in joints], dtype=float)
    return Limits(
        lo + margin * span / 2,
        hi - margin * span / 2,
        (1 - margin) * vel,
        np.full(len(joints), (1 - margin) * acceleration),
        (1 - margin) * effort,
    )


@dataclass(frozen=True)
class Excitation:
    """An optimized trajectory and how well it conditions W_b.

    Attributes:
        trajectory: the Fourier trajectory.
        cond: cond(W_b) over one period (the grid of the optimization).
        cond_initial: the same for the random start the result came from.
        violation: largest excess over a limit on the sampled times (≤ 0), effort
            included (nominal torques).
        success, message: the optimizer's status (of the kept start).
        cond_starts: cond(W_b) of every random start, and ``cond_results`` of every
            optimized one (a multi-start keeps the best).
    """

    trajectory: Fourier
    cond: float
    cond_initial: float
    violation: float
    success: bool
    message: str
    cond_starts: tuple[float, ...] = ()
    cond_results: tuple[float, ...] = ()


def _basis(base_hz: float, H: int, t: FloatArray) -> Bases:
    """Matrices (N, 2H) giving q - q0, q̇, q̈ of one joint from its (a, b)."""
    w = 2 * np.pi * base_hz * np.arange(1, H + 1)
    s, c = np.sin(np.outer(t, w)), np.cos(np.outer(t, w))
    return (np.hstack([s / w, -c / w]), np.hstack([c, s]), np.hstack([-s * w, c * w]))


def _split(x: FloatArray, n: int, H: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    return x[:n], x[n : n + n * H].reshape(n, H), x[n + n * H :].reshape(n, H)


def cond_wb(im: IdentModel, traj: Fourier, t: FloatArray) -> float:
    """cond(W_b) of the base regressor stacked over times ``t``
    (:data:`identify.regression.COND_DEFINITION`)."""
    s = np.linalg.svd(im.stack_base(*traj.sample(t)), compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else np.inf


def nominal_torque(im: IdentModel, traj: Fourier, t: FloatArray) -> FloatArray:
    """(N, n) torques of the model's own (URDF) parameters along ``traj`` at ``t``."""
    return (im.stack(*traj.sample(t)) @ im.theta_urdf).reshape(len(t), im.nv)


def random_trajectory(
    im: IdentModel,
    limits: Limits,
    base_hz: float = 0.1,
    harmonics: int = 5,
    seed: int = 0,
    grid: int = 120,
) -> Fourier:
    """A seeded random start: q0 mid-range, coefficients uniform in [-1, 1], then scaled
    about q0 until a position, velocity or acceleration limit is reached on the grid."""
    n, H = im.nv, harmonics
    t = np.arange(grid) / (grid * base_hz)
    mid = 0.5 * (limits.lo + limits.hi)
    x = np.concatenate([mid, np.random.default_rng(seed).uniform(-1, 1, 2 * n * H)])
    q0, a, b = _split(_shrunk(x, n, H, limits, _basis(base_hz, H, t), mid), n, H)
    return Fourier(base_hz, q0.copy(), a.copy(), b.copy())


class _Problem:
    """log cond(W_b) and the nominal torques on a grid, with exact gradients (AD + SVD)."""

    def __init__(
        self, im: IdentModel, limits: Limits, base_hz: float, H: int, t: FloatArray
    ) -> None:
        from .sensitivity import Sensitivity

        self.im, self.limits, self.base_hz, self.H, self.t = im, limits, base_hz, H, t
        self.n, self.N = im.nv, len(t)
        self.bases = _basis(base_hz, H, t)
        self.sens = Sensitivity(im.model)
        self.P = self.sens.n_params  # Y's columns; the offsets follow in W_full
        self.cols = np.asarray(im.columns)

    def traj(self, x: FloatArray) -> Fourier:
        q0, a, b = _split(x, self.n, self.H)
        return Fourier(self.base_hz, q0.copy(), a.copy(), b.copy())

    def _chain(
        self, gq: FloatArray, gv: FloatArray, ga: FloatArray, per_sample: bool = False
    ) -> FloatArray:
        """∂/∂x from derivatives along the samples' (q, q̇, q̈): (N, n) ones of a scalar
        summed over the samples, or (N, m, n) ones of m outputs per sample (per_sample)."""
        Bq, Bv, Ba = self.bases
        spec = "kmi,kl->kmil" if per_sample else "ki,kl->il"
        ab = (
            np.einsum(spec, gq, Bq) + np.einsum(spec, gv, Bv) + np.einsum(spec, ga, Ba)
        )  # (..., n, 2H)
        H, lead = self.H, ab.shape[:-2]
        return np.concatenate(
            [
                gq if per_sample else gq.sum(axis=0),
                ab[..., :H].reshape(*lead, -1),
                ab[..., H:].reshape(*lead, -1),
            ],
            axis=-1,
        )

    def log_cond(self, x: FloatArray) -> tuple[float, FloatArray]:
        """(log cond(W_b), its gradient): dσ = uᵀ dW v for the extreme singular pairs."""
        q, dq, ddq = self.traj(x).sample(self.t)
        U, S, Vt = np.linalg.svd(self.im.stack_base(q, dq, ddq), full_matrices=False)
        if not S[-1] > 0:
            return 1e3, np.zeros_like(x)
        grad = np.zeros_like(x)
        for k, sign in ((0, 1.0), (-1, -1.0)):
            w = np.zeros(self.P + self.n)
            w[self.cols] = Vt[k]
            g = self.sens.bilinear(q, dq, ddq, U[:, k].reshape(self.N, self.n), w[: self.P])
            grad += sign * self._chain(*g) / S[k]
        return float(np.log(S[0] / S[-1])), grad

    def effort(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(slack ≥ 0 where |τ| ≤ effort, its Jacobian) on the joints with an effort limit:
        2 N m rows, m those joints."""
        q, dq, ddq = self.traj(x).sample(self.t)
        tau = nominal_torque(self.im, self.traj(x), self.t)  # (N, n)
        J = self.sens.torque_jacobian(q, dq, ddq)  # (N, n, 3 n)
        effort = self.limits.effort
        if effort is None:  # optimize adds the effort constraints only with effort limits
            raise ValueError("the limits have no effort limits")
        n, has = self.n, np.isfinite(effort)
        gq, gv, ga = (J[:, has, k * n : (k + 1) * n] for k in range(3))
        D = self._chain(gq, gv, ga, per_sample=True)
        eff = effort[None, has]
        slack = np.concatenate([(eff - tau[:, has]).ravel(), (eff + tau[:, has]).ravel()])
        D = D.reshape(-1, D.shape[-1])
        return slack, np.vstack([-D, D])


def optimize(
    im: IdentModel,
    limits: Limits,
    base_hz: float = 0.1,
    harmonics: int = 5,
    seed: int = 0,
    grid: int = 120,
    sample_t: FloatArray | None = None,
    maxiter: int = 100,
    starts: int = 1,
) -> Excitation:
    """Minimize log cond(W_b) over one period subject to ``limits`` on a grid.

    SLSQP with the exact gradient of log cond (σ's derivative uᵀ dW v, dW by AD of the
    symbolic regressor) and, where the URDF gives efforts, the nominal torques' effort
    limits as nonlinear constraints with their exact Jacobian; position, velocity and
    acceleration limits are linear. ``starts`` random starts (seeds ``seed``, ``seed + 1``,
    ...); the best result is kept.

    Args:
        im: the identification model.
        limits: from :func:`limits_of`.
        base_hz, harmonics: f_base (Hz) and H.
        seed: seed of the first random start (the result is deterministic for it).
        grid: points per period for W_b and the constraints.
        sample_t: times the result must respect every limit at (default: the grid).
        maxiter: SLSQP iterations per start.
        starts: random starts.
    """
    if base_hz <= 0 or harmonics < 1 or grid < 2 * harmonics + 2:
        raise OptionError(
            "--harmonics",
            harmonics,
            "give base_hz > 0, harmonics >= 1 and a grid of more than 2 harmonics + 1 points",
        )
    if starts < 1:
        raise OptionError("--starts", starts, "give at least 1 start")
    n, H = im.nv, harmonics
    t = np.arange(grid) / (grid * base_hz)
    prob = _Problem(im, limits, base_hz, H, t)
    A, ub = _constraints(n, H, prob.bases, limits)
    # Any: scipy-stubs type a constraint's "fun" as scalar-valued; SLSQP takes vectors
    cons: list[Any] = [{"type": "ineq", "fun": lambda x: ub - A @ x, "jac": lambda x: -A}]
    if limits.effort is not None and np.any(np.isfinite(limits.effort)):
        cons.append(
            {"type": "ineq", "fun": lambda x: prob.effort(x)[0], "jac": lambda x: prob.effort(x)[1]}
        )
    times = t if sample_t is None else np.asarray(sample_t, dtype=float)
    runs = []
    for k in range(starts):
        start = random_trajectory(im, limits, base_hz, harmonics, seed + k, grid)
        x0 = np.concatenate([start.q0, start.a.ravel(), start.b.ravel()])
        sol = scipy.optimize.minimize(
            prob.log_cond,
            x0,
            jac=True,
            method="SLSQP",
            constraints=cons,
            options={"maxiter": maxiter, "ftol": 1e-9},
        )
        best = sol.x if sol.fun <= prob.log_cond(x0)[0] else x0
        best = _within(im, best, n, H, limits, base_hz, times)
        result = prob.traj(best)
        q, dq, ddq = result.sample(times)
        excess = limits.violation(q, dq, ddq, nominal_torque(im, result, times))
        runs.append((cond_wb(im, result, t), cond_wb(im, start, t), result, sol, excess))
    # the best conditioned run among those within every limit (else the least violating)
    cond, cond0, result, sol, excess = min(runs, key=lambda r: (max(r[4], 0.0), r[0]))
    return Excitation(
        result,
        cond,
        cond0,
        excess,
        bool(sol.success),
        str(sol.message),
        tuple(r[1] for r in runs),
        tuple(r[0] for r in runs),
    )


def _within(
    im: IdentModel, x: FloatArray, n: int, H: int, limits: Limits, base_hz: float, times: FloatArray
) -> FloatArray:
    """x shrunk about q0 until every sampled time respects the kinematic limits (exactly,
    they are linear) and the nominal torques' effort limits (by steps of 2 %)."""
    x = _shrunk(x, n, H, limits, _basis(base_hz, H, times), x[:n])
    if limits.effort is None:
        return x
    for _ in range(200):
        q0, a, b = _split(x, n, H)
        tau = nominal_torque(im, Fourier(base_hz, q0, a, b), times)
        if np.all(np.abs(tau) <= limits.effort):
            break
        x = np.concatenate([x[:n], 0.98 * x[n:]])
    return x


def _constraints(n: int, H: int, bases: Bases, limits: Limits) -> tuple[FloatArray, FloatArray]:
    """A x ≤ ub for lo ≤ q ≤ hi, |q̇| ≤ vel, |q̈| ≤ acc on the grid."""
    Bq, Bv, Ba = bases
    N = Bq.shape[0]
    rows, ub = [], []
    for j in range(n):
        for B, offset, top, bottom in (
            (Bq, True, limits.hi[j], -limits.lo[j]),
            (Bv, False, limits.vel[j], limits.vel[j]),
            (Ba, False, limits.acc[j], limits.acc[j]),
        ):
            M = np.zeros((N, n + 2 * n * H))
            if offset:
                M[:, j] = 1.0
            M[:, n + j * H : n + (j + 1) * H] = B[:, :H]
            M[:, n + n * H + j * H : n + n * H + (j + 1) * H] = B[:, H:]
            rows += [M, -M]
            ub += [np.full(N, top), np.full(N, bottom)]
    return np.vstack(rows), np.concatenate(ub)


def _shrunk(
    x: FloatArray, n: int, H: int, limits: Limits, bases: Bases, q0: FloatArray
) -> FloatArray:
    """x with its oscillation scaled about ``q0`` so that every limit holds on the bases."""
    Bq, Bv, Ba = bases
    _, a, b = _split(x, n, H)
    ab = np.hstack([a, b])  # (n, 2H)
    oq, ov, oa = ab @ Bq.T, ab @ Bv.T, ab @ Ba.T  # (n, N)
    tiny = 1e-300
    room = np.minimum(
        (limits.hi - q0)[:, None] / np.maximum(oq, tiny),
        (q0 - limits.lo)[:, None] / np.maximum(-oq, tiny),
    )
    ratio = min(
        1.0,
        float(np.min(room)),
        float(np.min(limits.vel[:, None] / np.maximum(np.abs(ov), tiny))),
        float(np.min(limits.acc[:, None] / np.maximum(np.abs(oa), tiny))),
    )
    return np.concatenate([q0, (1 - 1e-9) * ratio * x[n:]])
