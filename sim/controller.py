"""Spong's robust adaptive law (Ozguney & Burkan Eq. 5-10), sampled at the control rate.

With q~ = q - q_d (Eq. 6, dots restored, see docs/controller.md):

    v = dq_d - Lam q~,   a = dv/dt = ddq_d - Lam (dq - dq_d),   r = dq - v
    tau = Y(q, dq, v, a) (theta0 + u) - K_D r                               (Eq. 7)
    u = -rho_hat w / |w|          if rho_hat |w| > eps,  w = Y^T r          (Eq. 9)
      = -(rho_hat^2 / eps) w      otherwise
    (layer guard, optional: the sample uses eps >= rho_hat^2 |L0^-1 Y|_F^2 / room,
     M0(q) = L0 L0^T, so that the layer's gain keeps the sampled loop stable)
    d rho_hat / dt = L |w|,   d eps / dt = -k eps  (floored at eps_min)    (Eq. 10)

rho_hat and eps are controller states, updated once per control period (rho_hat by the
exact integral of the held |w|, eps by the exact decay factor exp(-k dt)). L is a constant
or the fuzzy gain of :mod:`sim.fuzzy`.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from .config import RunConfig
from .fuzzy import FuzzyGain
from .trajectory import Sinusoids


def sliding_errors(
    traj: Sinusoids, Lam: np.ndarray, t: float, q: np.ndarray, dq: np.ndarray
) -> dict[str, np.ndarray]:
    """The errors every law of the workbench starts from, at time t (s); each (n,).

    e = q - q_d, de = dq - dq_d, v = dq_d - Lam e, a = ddq_d - Lam de, r = dq - v
    (= de + Lam e, the sliding variable s of Slotine-Li), and ddqd = ddq_d.
    """
    qd, dqd, ddqd = traj(t)
    e = q - qd
    de = dq - dqd
    v = dqd - Lam * e
    a = ddqd - Lam * de
    return {"e": e, "de": de, "v": v, "a": a, "r": dq - v, "ddqd": ddqd}


def clip(tau: np.ndarray, tau_max: np.ndarray | None) -> np.ndarray:
    """tau clipped to +-tau_max (N m), or tau itself when there are no limits."""
    return tau if tau_max is None else np.clip(tau, -tau_max, tau_max)


class ControlLaw:
    """What every sampled law of a run reads from its RunConfig.

    Attributes:
        model, theta0, traj, Kd, Lam, tau_max, dt: as in :class:`sim.config.RunConfig`,
            vectors as (n,) arrays, Kd as the (n, n) matrix, kd_mass (K_D(q) = Kd +
            kd_mass M0(q), :meth:`kd`).
    """

    def kd(self, q: np.ndarray) -> np.ndarray:
        """(n, n) K_D at the measured q (rad): Kd + kd_mass M0(q)."""
        if self.kd_mass == 0.0:
            return self.Kd
        return self.Kd + self.kd_mass * self.model.mass_matrix(q, self.theta0)

    def __init__(self, cfg: RunConfig) -> None:
        self.model = cfg.model
        self.theta0 = np.ascontiguousarray(cfg.theta0, dtype=float)
        self.traj = cfg.traj
        self.Kd = cfg.kd_matrix()
        self.kd_mass = float(cfg.kd_mass)
        self.Lam = cfg.vec("Lam")
        self.tau_max = None if cfg.tau_max is None else cfg.vec("tau_max")
        self.dt = cfg.dt


class RobustAdaptive(ControlLaw):
    """The sampled controller of one run (the numpy twin of ``control`` in simloop.c).

    Args:
        cfg: the run; uses model, theta0, traj, Kd, Lam, rho0, eps0, eps_k, eps_min, gain,
            L, fuzzy, tau_max and dt.

    Attributes:
        rho_hat: current bound estimate.
        eps: current boundary layer (the state of Eq. 10).
        eps_used: the boundary layer the last sample used: eps, or the layer guard's floor
            when that was larger.
    """

    def __init__(self, cfg: RunConfig) -> None:
        super().__init__(cfg)
        self.gain_kind = cfg.gain
        self.L_fixed = float(cfg.L)
        self.fuzzy = FuzzyGain(cfg.fuzzy)
        self.eps_min = float(cfg.eps_min)
        self.decay = math.exp(-cfg.eps_k * cfg.dt)
        self.rho_hat = float(cfg.rho0)
        self.eps = float(cfg.eps0)
        self.eps_used = self.eps
        self.layer_room = float(cfg.layer_room)

    def errors(self, t: float, q: np.ndarray, dq: np.ndarray) -> dict[str, np.ndarray]:
        """e = q - q_d, de = dq - dq_d, v, a, r of Eq. 6 at time t (s); each (n,)."""
        return sliding_errors(self.traj, self.Lam, t, q, dq)

    def gain(self, e: np.ndarray, de: np.ndarray) -> float:
        """The adaptation gain L at this sample."""
        return self.fuzzy(e, de) if self.gain_kind == "fuzzy" else self.L_fixed

    def guarded_eps(self, q: np.ndarray, Y: np.ndarray) -> float:
        """The boundary layer this sample uses: eps, or with the layer guard on at least
        rho_hat^2 |L0^-1 Y|_F^2 / layer_room (M0(q) = L0 L0^T, the nominal mass matrix)."""
        if self.layer_room <= 0.0 or self.rho_hat == 0.0:  # the floor would be 0
            return self.eps
        L0 = np.linalg.cholesky(self.model.mass_matrix(q, self.theta0))
        Z = scipy.linalg.solve_triangular(L0, Y, lower=True)
        return max(self.eps, self.rho_hat**2 * float(np.sum(Z * Z)) / self.layer_room)

    def robust_term(self, w: np.ndarray, eps: float | None = None) -> np.ndarray:
        """u of Eq. 9 for w = Y^T r, with the current rho_hat and ``eps`` (default: the
        current eps); (p,)."""
        rho = self.rho_hat
        eps = self.eps if eps is None else eps
        nw = math.sqrt(float(np.sum(w * w)))
        if rho * nw > eps:
            return -rho * (w / nw)
        if eps > 0.0:
            return -(rho * rho / eps) * w
        return np.zeros_like(w)

    def control(self, t: float, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, float, float]:
        """Torque at a sample from the measured state.

        Args:
            t: time, s.
            q: measured joint positions (n,), rad.
            dq: measured joint velocities (n,), rad/s.

        Returns:
            (tau (n,) N m, L, |Y^T r|).
        """
        s = self.errors(t, q, dq)
        Y = self.model.regressor(q, dq, s["v"], s["a"])
        w = Y.T @ s["r"]
        nw = math.sqrt(float(np.sum(w * w)))
        L = self.gain(s["e"], s["de"])
        self.eps_used = self.guarded_eps(q, Y)
        u = self.robust_term(w, self.eps_used)
        tau = Y @ (self.theta0 + u) - self.kd(q) @ s["r"]
        return clip(tau, self.tau_max), L, nw

    def advance(self, L: float, nw: float) -> None:
        """Eq. 10 over one control period: rho_hat += dt L |w|, eps decays to its floor."""
        self.rho_hat += self.dt * L * nw
        self.eps = max(self.eps * self.decay, self.eps_min)


def lyapunov(
    cfg: RunConfig,
    q: np.ndarray,
    dq: np.ndarray,
    rho_hat: np.ndarray,
    eps: np.ndarray,
    L: float,
    rho: float | None = None,
) -> np.ndarray:
    """V = 1/2 r^T M r + q~^T Lam K_D q~ + (rho - rho_hat)^2 / (2 L) + eps / (4 k).

    The Lyapunov function of docs/controller.md, evaluated on logged samples with the TRUE
    M (the plant's) and a constant L.

    Args:
        cfg: the run (true theta, traj, Kd, Lam, eps_k, dt).
        q, dq: (m, n) logged state.
        rho_hat, eps: (m,) logged controller states.
        L: the constant adaptation gain.
        rho: the bound; default ||theta_true - theta0||.

    Returns:
        (m,) V at each sample.
    """
    rho = cfg.rho_true() if rho is None else rho
    Lam = cfg.vec("Lam")  # Lambda K_D is symmetric: Lambda = lambda I, or K_D diagonal
    t = np.arange(q.shape[0]) * cfg.dt
    qd, dqd, _ = cfg.traj.sample(t)
    e = q - qd
    r = (dq - dqd) + Lam * e
    out = np.empty(q.shape[0])
    for k in range(q.shape[0]):
        M = cfg.model.mass_matrix(q[k], cfg.theta_true)
        K = cfg.kd_matrix()
        if cfg.kd_mass:  # K_D(q) at the logged q (the law's, measured without noise)
            K = K + cfg.kd_mass * cfg.model.mass_matrix(q[k], cfg.theta0)
        out[k] = 0.5 * r[k] @ M @ r[k] + e[k] @ (Lam[:, None] * K) @ e[k]
    out += (rho - rho_hat) ** 2 / (2.0 * L) + eps / (4.0 * cfg.eps_k)
    return out
