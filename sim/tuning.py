"""Settings derived from the robot: gains from a bandwidth, the sampled-loop stability check,
reference trajectories within the joint limits, the bound rho and the boundary-layer floor.

See docs/controller.md, "Settings derived from the robot", for the reasoning.

Sampled loop. With the nominal model exact and C neglected, Spong's law gives the error
dynamics M ë = -(M Λ + K_D) ė - K_D Λ e, i.e. ë = -P ė - Q e with P = Λ + M⁻¹K_D and
Q = M⁻¹K_D Λ. The torque is held over each control period dt (zero-order hold), so over one
period the error moves exactly by

    [e⁺; ė⁺] = A_d [e; ė],   A_d = [[I - dt² Q / 2, dt I - dt² P / 2], [-dt Q, I - dt P]],

and the loop is stable iff the spectral radius of A_d is below 1. A_d depends on dt P and
dt² Q only, so scaling dt by s is the same as scaling every gain (K_D and Λ) by s: the
stability scale s* (largest s that keeps the loop stable) says at once how much dt or the
bandwidth may grow, or must shrink. For one joint (or Λ = λ I) the condition is exactly
dt (λ + κ) < 2 for every generalized eigenvalue κ of (K_D, M).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
import scipy.linalg

from ..derive.arrays import FloatArray
from ..derive.loader import CompiledModel
from ..derive.manifest_fields import Joint
from .trajectory import Sinusoids

MARGIN = 1.5
"""Safety factor of the sampled-stability check: the loop must stay stable with dt (or
every gain) multiplied by MARGIN."""
N_SAMPLES = 64
"""Samples of the reference trajectory at which the sampled loop is checked."""
TWO_PI = 2.0 * math.pi


def effective_inertia(M0: np.ndarray) -> np.ndarray:
    """(n,) m_i = 1 / (M⁻¹)_ii: the inertia joint i feels when the other joints are free."""
    return 1.0 / np.diag(np.linalg.inv(M0))


KdForm = Literal["mass-matrix", "mass-matrix-q0", "effective-inertia"]
"""How K_D follows from a bandwidth ω_b: ``mass-matrix`` K_D(q) = ω_b M0(q), the nominal
mass matrix at the measured configuration (every coupled mode at ω_b along any motion);
``mass-matrix-q0`` the constant K_D = ω_b M0(q0); ``effective-inertia`` the constant
diagonal K_D,i = ω_b m_i (:func:`effective_inertia`)."""
KD_FORMS: tuple[KdForm, ...] = get_args(KdForm)


@dataclass(frozen=True)
class LoopGains:
    """The sliding loop's gains: K_D(q) = Kd + kd_mass M0(q) and Λ.

    Attributes:
        Kd: the constant part of K_D, N m s/rad: (n,) a diagonal, or (n, n).
        Lam: (n,) diagonal of Λ, 1/s.
        kd_mass: 1/s, the factor on the nominal mass matrix at the measured q (0: none).
    """

    Kd: np.ndarray
    Lam: np.ndarray
    kd_mass: float = 0.0

    def K(self, M: np.ndarray) -> np.ndarray:
        """(n, n) K_D at a configuration whose nominal mass matrix is ``M``."""
        K = kd_matrix(self.Kd)
        return K + self.kd_mass * M if self.kd_mass else K

    def scaled(self, k: float, lam: float | None = None) -> LoopGains:
        """K_D scaled by ``k`` and Λ by ``lam`` (default ``k``: the bandwidth scaled)."""
        return LoopGains(k * self.Kd, (k if lam is None else lam) * self.Lam, k * self.kd_mass)


def bandwidth_gains(M0: np.ndarray, bandwidth_hz: float, form: KdForm = "mass-matrix") -> LoopGains:
    """K_D and Λ that give the arm the closed-loop bandwidth ``bandwidth_hz``.

    ``mass-matrix``: K_D(q) = ω_b M0(q) and Λ = ω_b I, ω_b = 2π f_b. With the nominal model
    exact the error obeys M0(q) (ë + 2ω_b ė + ω_b² e) = 0: every coupled mode is a
    critically damped double pole at ω_b, at every configuration, however light or heavy
    the joints and however strongly M couples them (docs/controller.md).
    ``mass-matrix-q0``: the same at q0 only (K_D = ω_b M0(q0), constant; away from q0 the
    rates of M⁻¹K_D spread, 0.2–4.8 ω_b on Panda at a tenth of its ranges).
    ``effective-inertia``: K_D,i = ω_b m_i, diagonal; joint i driven alone against the
    free rest of the arm has the double pole at ω_b, but the coupled rates spread from
    ≪ ω_b to n ω_b.

    Args:
        M0: (n, n) nominal mass matrix at the initial configuration q0.
        bandwidth_hz: f_b, Hz.
        form: see :data:`KdForm`.

    Returns:
        The gains: Kd (n, n) or (n,) (zeros for ``mass-matrix``), Lam, and kd_mass = ω_b
        for ``mass-matrix`` (else 0).
    """
    w = TWO_PI * float(bandwidth_hz)
    n = M0.shape[0]
    lam = np.full(n, w)
    if form == "mass-matrix":
        return LoopGains(np.zeros((n, n)), lam, w)
    if form == "mass-matrix-q0":
        return LoopGains(w * 0.5 * (M0 + M0.T), lam)
    return LoopGains(w * effective_inertia(M0), lam)


def kd_matrix(Kd: np.ndarray) -> np.ndarray:
    """K_D as an (n, n) matrix: a diagonal one from its (n,) diagonal."""
    K = np.asarray(Kd, dtype=float)
    return np.diag(K) if K.ndim == 1 else K


def sampled_matrix(P: np.ndarray, Q: np.ndarray, dt: float) -> np.ndarray:
    """(..., 2n, 2n) A_d of ë = -P ė - Q e under a zero-order hold of period dt (s), for
    P, Q of shape (..., n, n) (a stack of states at once)."""
    eye = np.broadcast_to(np.eye(P.shape[-1]), P.shape)
    top = np.concatenate([eye - 0.5 * dt * dt * Q, dt * eye - 0.5 * dt * dt * P], axis=-1)
    bottom = np.concatenate([-dt * Q, eye - dt * P], axis=-1)
    return np.concatenate([top, bottom], axis=-2)


def spectral_radius(P: np.ndarray, Q: np.ndarray, dt: float) -> float | np.ndarray:
    """max |z| over the eigenvalues of :func:`sampled_matrix`: a float for (n, n) P and Q,
    an array (...) for stacks."""
    radius = np.max(np.abs(np.linalg.eigvals(sampled_matrix(P, Q, dt))), axis=-1)
    return float(radius) if radius.ndim == 0 else radius


def spong_loop(M: np.ndarray, K: np.ndarray, Lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """P = Λ + M⁻¹K and Q = M⁻¹K Λ of Spong's law for an (n, n) velocity gain K (K_D, or
    K_D plus the boundary layer's (ρ̂²/ε) Y Yᵀ) and Λ (n,)."""
    MK = np.linalg.solve(M, K)
    return np.diag(Lam) + MK, MK * Lam[None, :]


def stability_scale(M: np.ndarray, K: np.ndarray, Lam: np.ndarray, dt: float) -> float:
    """s*: Spong's sampled loop with dt scaled by s (or K and Λ by s) is stable for s < s*.

    Args:
        M: (n, n) mass matrix.
        K: (n, n) symmetric velocity gain (``np.diag(Kd)`` for the law's K_D).
        Lam: (n,) diagonal of Λ, 1/s.
        dt: control period, s.

    Returns:
        s* > 0. Exact when Λ = λ I: the modes decouple along the generalized eigenvectors
        of (K, M), and s* = 2 / (dt (λ + κ_max)); otherwise the boundary of the spectral
        radius of :func:`sampled_matrix` found by bisection (relative tolerance 1e-9).
    """
    Lam = np.asarray(Lam, dtype=float)
    if np.all(Lam == Lam[0]):
        kappa = float(scipy.linalg.eigh(K, M, eigvals_only=True)[-1])
        return float(2.0 / (dt * (Lam[0] + kappa)))
    P, Q = spong_loop(M, K, Lam)
    lo, hi = 0.0, 1.0
    while spectral_radius(P, Q, hi * dt) < 1.0:
        lo, hi = hi, 2.0 * hi
        if hi > 1e15:  # no feedback in some direction: never unstable
            return math.inf
    while lo == 0.0 and spectral_radius(P, Q, 0.5 * hi * dt) >= 1.0:
        hi *= 0.5
    lo = max(lo, 0.5 * hi)
    while hi - lo > 1e-9 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if spectral_radius(P, Q, mid * dt) < 1.0 else (lo, mid)
    return float(lo)


def trajectory_samples(traj: Sinusoids, t_end: float, n: int = N_SAMPLES) -> np.ndarray:
    """(n,) times, s, spread over [0, t_end] (and at most one period of the slowest joint
    further: the reference repeats)."""
    w = traj.w[traj.A != 0.0]
    span = t_end if w.size == 0 else min(t_end, TWO_PI / float(np.min(w)))
    return np.linspace(0.0, span, n)


@dataclass(frozen=True)
class SampledLoop:
    """The sampled-stability check of one set of gains along a reference.

    Attributes:
        dt: control period, s.
        scale: s* over the samples (the loop is stable for dt · s < dt · s*).
        t_worst: reference time of the sample with the smallest s*, s.
        kappa: (min, max) generalized eigenvalues of (K_D, M) over the samples, 1/s.
        margin: the safety factor asked for (:data:`MARGIN`).
    """

    dt: float
    scale: float
    t_worst: float
    kappa: tuple[float, float]
    margin: float = MARGIN

    @property
    def ok(self) -> bool:
        """Stable with dt (or every gain) multiplied by the margin."""
        return bool(self.scale >= self.margin)

    @property
    def dt_max(self) -> float:
        """The largest control period that passes the check, s."""
        return self.dt * self.scale / self.margin

    @property
    def gain_factor(self) -> float:
        """The factor on K_D and Λ (or on the bandwidth) at which the check is just met."""
        return self.scale / self.margin

    def as_dict(self) -> dict:
        """JSON-ready."""
        return {
            "dt": self.dt,
            "stability_scale": self.scale,
            "margin": self.margin,
            "dt_max": self.dt_max,
            "t_worst": self.t_worst,
            "kappa_min": self.kappa[0],
            "kappa_max": self.kappa[1],
        }


def sampled_loop(
    model: CompiledModel,
    gains: LoopGains,
    dt: float,
    traj: Sinusoids,
    t_end: float,
    q0: np.ndarray | None = None,
) -> SampledLoop:
    """The sampled-stability check of Spong's loop along the reference q_d(t) (and at q0).

    M is the nominal one (the model's θ); K_D = ``gains.K(M)`` at each sample. A payload
    only adds mass, which lowers every generalized eigenvalue of (K_D, M): the nominal check
    is the conservative one.
    ``t_worst`` is -1 when the initial state q0 is the worst sample.
    """
    Lam = np.asarray(gains.Lam, dtype=float)
    worst, t_worst, kmin, kmax = math.inf, 0.0, math.inf, 0.0
    points = [(float(t), traj(float(t))[0]) for t in trajectory_samples(traj, t_end)]
    if q0 is not None:
        points.append((-1.0, np.asarray(q0, dtype=float)))
    for t, q in points:
        M = model.mass_matrix(q)
        Kq = gains.K(M)
        kappa = scipy.linalg.eigh(Kq, M, eigvals_only=True)
        kmin, kmax = min(kmin, float(kappa[0])), max(kmax, float(kappa[-1]))
        s = stability_scale(M, Kq, Lam, dt)
        if s < worst:
            worst, t_worst = s, t
    return SampledLoop(float(dt), float(worst), t_worst, (kmin, kmax))


def layer_gain_limit(
    model: CompiledModel, gains: LoopGains, dt: float, traj: Sinusoids, t_end: float
) -> float:
    """γ_max: the largest boundary-layer gain γ = ρ̂²/ε whose loop stays sampled-stable.

    Inside the layer the robust term adds γ Y Yᵀ to K_D (Y at the reference, v = q̇_d,
    a = q̈_d); γ_max is the smallest, over the samples, of the γ at which s* reaches 1
    (bisection, relative tolerance 1e-6). Units: 1 / (units of θ)² · N m s/rad.
    """
    Lam = np.asarray(gains.Lam, dtype=float)
    best = math.inf
    for t in trajectory_samples(traj, t_end, N_SAMPLES // 2):
        qd, dqd, ddqd = traj(float(t))
        M = model.mass_matrix(qd)
        Kq = gains.K(M)
        Y = model.regressor(qd, dqd, dqd, ddqd)
        YY = Y @ Y.T
        if stability_scale(M, Kq, Lam, dt) <= 1.0:
            return 0.0
        lo, hi = 0.0, 1.0
        while stability_scale(M, Kq + hi * YY, Lam, dt) > 1.0:
            lo, hi = hi, 2.0 * hi
            if hi > 1e15:
                break
        while hi - lo > 1e-6 * hi:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if stability_scale(M, Kq + mid * YY, Lam, dt) > 1.0 else (lo, mid)
        best = min(best, lo)
    return best


def layer_room(loop: SampledLoop, Lam: np.ndarray) -> float:
    """The layer guard's room, 1/s: 2 / (dt · margin) − max Λ − κ_max.

    Inside the boundary layer Spong's law adds γ Y Yᵀ (γ = ρ̂²/ε) to K_D. With
    M0 = L0 L0ᵀ, Weyl's inequality gives κ_max(K_D + γ Y Yᵀ, M0) ≤ κ_max(K_D, M0) +
    γ ‖L0⁻¹ Y‖₂² ≤ κ_K + γ ‖L0⁻¹ Y‖_F², and for Λ = λ I the loop keeps s* ≥ margin while
    dt (λ + κ) ≤ 2 / margin (:func:`stability_scale`). So a sample whose
    γ ‖L0⁻¹ Y‖_F² ≤ room keeps the margin, with κ_K the largest over the reference
    (``loop.kappa``). For a Λ that is not uniform this uses max Λ, an approximation.

    Returns:
        room > 0, or 0 when the gains alone use the whole margin (the guard then turns the
        robust term off).
    """
    room = 2.0 / (loop.dt * loop.margin) - float(np.max(Lam)) - loop.kappa[1]
    return max(room, 0.0)


# ---------------------------------------------------------------- reference from limits

DEFAULT_HALF_RANGE = math.pi
"""Half-range (rad) assumed for a joint without position limits (continuous joints)."""


@dataclass(frozen=True)
class JointRoom:
    """What the URDF allows one joint: range and velocity limit (None: no limit)."""

    name: str
    lower: float | None
    upper: float | None
    velocity: float | None
    effort: float | None

    @classmethod
    def from_manifest(cls, joint: Joint) -> JointRoom:
        """From a manifest joint (its :attr:`Joint.limits`: a velocity or effort of 0 means
        none given, and so does a range of zero width, ``lower = upper``: URDF's defaults,
        which exporters write for "not set", e.g. example-robot-data's double pendulum)."""
        lim = joint.limits
        lower, upper = lim.lower, lim.upper
        if lower is not None and lower == upper:
            lower = upper = None
        return cls(joint.name, lower, upper, lim.velocity, lim.effort)

    @property
    def middle(self) -> float:
        """Middle of the range (0 without limits), rad or m."""
        if self.lower is None or self.upper is None:
            return 0.0
        return 0.5 * (self.lower + self.upper)

    def room(self, c: float) -> float:
        """How far q may go from c either way while staying within the range."""
        if self.lower is None or self.upper is None:
            return DEFAULT_HALF_RANGE
        return max(0.0, min(c - self.lower, self.upper - c))


def reference_from_limits(
    joints: Sequence[JointRoom],
    kind: str,
    fraction: float,
    omega: float = 1.0,
    velocity_fraction: float = 0.5,
    offset: Sequence[float] | FloatArray | None = None,
    hold: Sequence[str] = (),
) -> Sinusoids:
    """Sinusoids that stay within every joint's position and velocity limits.

    q_d,i = c_i + A_i sin(ω t + φ) (φ = π/2 for ``cos``), with c_i the middle of the range
    (or ``offset``), A_i = fraction · (room on the nearer side of c_i) and one ω for all
    joints: ``omega``, lowered until A_i ω <= velocity_fraction · v_max,i on every joint
    with a velocity limit. Joints in ``hold`` stay at c_i (A_i = 0).

    Args:
        joints: the joints, in q order.
        kind: ``cos`` (starts at rest at c + A) or ``sin``.
        fraction: amplitude as a fraction of the room, in (0, 1].
        omega: the highest angular frequency wanted, rad/s.
        velocity_fraction: peak velocity as a fraction of the limit, in (0, 1].
        offset: (n,) centres, or None for the middles.
        hold: names of joints held still.
    """
    n = len(joints)
    c = np.array([j.middle for j in joints]) if offset is None else np.asarray(offset, float)
    A = np.array(
        [
            0.0 if j.name in hold else fraction * j.room(float(ci))
            for j, ci in zip(joints, c, strict=True)
        ]
    )
    w = float(omega)
    for j, a in zip(joints, A, strict=True):
        if j.velocity is not None and a > 0.0:
            w = min(w, velocity_fraction * j.velocity / a)
    phase = math.pi / 2 if kind == "cos" else 0.0
    return Sinusoids(c, A, np.full(n, w), np.full(n, phase))


def nominal_torque_peak(
    model: CompiledModel, theta: np.ndarray, traj: Sinusoids, t_end: float
) -> np.ndarray:
    """(n,) max over the reference of |Y(q_d, q̇_d, q̇_d, q̈_d) θ|, N m (or N): the torque
    the arm with parameters θ needs to follow the reference exactly."""
    peak = np.zeros(model.nv)
    for t in trajectory_samples(traj, t_end):
        qd, dqd, ddqd = traj(float(t))
        peak = np.maximum(peak, np.abs(model.torque(qd, dqd, dqd, ddqd, theta)))
    return peak
