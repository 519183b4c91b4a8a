"""The control laws in numpy, written from the paper's equations: independent oracles of the
generated laws (armdyn.controller.laws, run by the simulator through the generated C step).

Spong's robust adaptive law (Ozguney & Burkan Eq. 5-10), sampled at the control rate, with
q~ = q - q_d (Eq. 6, dots restored, see docs/controller.md):

    v = dq_d - Lam q~,   a = dv/dt = ddq_d - Lam (dq - dq_d),   r = dq - v
    tau = Y(q, dq, v, a) (theta0 + u) - K_D r                               (Eq. 7)
    u = -rho_hat w / |w|          if rho_hat |w| > eps,  w = Y^T r          (Eq. 9)
      = -(rho_hat^2 / eps) w      otherwise
    (layer guard, optional: the sample uses eps >= rho_hat^2 |L0^-1 Y|_F^2 / room,
     M0(q) = L0 L0^T, so that the layer's gain keeps the sampled loop stable)
    d rho_hat / dt = L |w|,   d eps / dt = -k eps  (floored at eps_min)    (Eq. 10)

rho_hat and eps are updated once per control period (rho_hat by the exact integral of the
held |w|, eps by the exact decay factor exp(-k dt)). L is a constant or the fuzzy gain
(:class:`FuzzyGain`: Mamdani min-max inference with the exact centroid on Table 1, the
numpy twin of sim/csrc/fuzzy.c).

The baselines, with the same e, de, v, a, r (r = de + Lam e, the sliding variable of
Slotine-Li) and theta0 the nominal (wrong-payload) parameters:

    slotine-li       tau = Y(q, dq, v, a) theta_hat - K_D r,   d theta_hat/dt = -Gamma Y^T r
    computed-torque  tau = M0(q) (ddq_d - 2 Lam de - Lam^2 e) + C0(q, dq) dq + G0(q)
    pd-gravity       tau = G0(q) - K_D r = G0(q) - K_D de - (K_D Lam) e

Every oracle forms Y(q, dq, v, a) with the model's NAME_regressor and multiplies in numpy,
where the generated step uses the O(n) recursions: the two agree to rounding.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import scipy.linalg

from armdyn.derive.errors import OptionError
from armdyn.sim.config import RunConfig
from armdyn.sim.fuzzy import NSETS, RULES, FuzzyConfig, Rules, c_struct
from armdyn.sim.trajectory import Sinusoids


def membership(x: float) -> np.ndarray:
    """Memberships of x in the seven sets.

    Args:
        x: a point of the normalized universe [0, 1].

    Returns:
        Shape (7,): mu_k(x) = max(0, 1 - 6 |x - k/6|); the end sets are half triangles.
    """
    peaks = np.arange(NSETS) / (NSETS - 1)
    return np.maximum(0.0, 1.0 - (NSETS - 1) * np.abs(x - peaks))


def _fuzzify(x: float) -> tuple[int, float]:
    """Set index k in 0..5 and membership of set k+1 (set k has 1 - w), x in [0, 1]."""
    u = 6.0 * x
    k = min(int(u), NSETS - 2)
    return k, u - k


def _seg_f(a: float, b: float, t: float) -> float:
    """Aggregated membership on an output segment: max(min(a, 1 - t), min(b, t))."""
    return max(min(a, 1.0 - t), min(b, t))


def _seg_moments(a: float, b: float) -> tuple[float, float]:
    """Exact integrals of f and t f over t in [0, 1] for the segment's clip levels a, b."""
    ts = sorted((0.0, 1.0, 0.5, a, 1.0 - a, b, 1.0 - b))
    s0 = s1 = 0.0
    t0 = ts[0]
    f0 = _seg_f(a, b, t0)
    for t1 in ts[1:]:
        f1 = _seg_f(a, b, t1)
        if t1 > t0:
            dt = t1 - t0
            s0 += dt * (f0 + f1) * 0.5
            s1 += dt * (t0 * (2.0 * f0 + f1) + t1 * (f0 + 2.0 * f1)) / 6.0
        t0, f0 = t1, f1
    return s0, s1


def _centroid(alpha: Sequence[float]) -> float:
    """Exact centroid of max_k min(alpha[k], mu_k(y)) over y in [0, 1]; alpha shape (7,)."""
    num = den = 0.0
    for k in range(NSETS - 1):
        a, b = alpha[k], alpha[k + 1]
        if a == 0.0 and b == 0.0:
            continue
        F0, F1 = _seg_moments(a, b)
        num += k * F0 + F1
        den += F0
    return num / (6.0 * den)


def infer(x1: float, x2: float, rules: Rules = RULES) -> float:
    """Mamdani min-max inference with exact centroid on normalized inputs.

    Args:
        x1: axis 1 (table rows), normalized to [0, 1]; values outside are clipped.
        x2: axis 2 (table columns), normalized to [0, 1]; values outside are clipped.
        rules: output set index per rule, default Table 1.

    Returns:
        The crisp output in [1/18, 17/18] (the centroids of the half sets NONE and PONE).

    Raises:
        OptionError: x1 or x2 is not finite.
    """
    for name, x in (("x1", x1), ("x2", x2)):
        if not math.isfinite(x):
            raise OptionError(name, x, "must be a finite number in [0, 1]")
    x1 = min(max(float(x1), 0.0), 1.0)
    x2 = min(max(float(x2), 0.0), 1.0)
    k1, w1 = _fuzzify(x1)
    k2, w2 = _fuzzify(x2)
    m1 = (1.0 - w1, w1)
    m2 = (1.0 - w2, w2)
    alpha = [0.0] * NSETS
    for a in range(2):
        for b in range(2):
            m = rules[k1 + a][k2 + b]
            w = min(m1[a], m2[b])
            if w > alpha[m]:
                alpha[m] = w
    return _centroid(alpha)


def _vector(name: str, value: object, n: int | None) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.ndim != 1 or v.size == 0 or (n is not None and v.size != n):
        want = f"shape ({n},)" if n is not None else "shape (n,), n >= 1"
        raise OptionError(name, value, f"must be a 1-D array of {want}")
    if not np.all(np.isfinite(v)):
        raise OptionError(name, value, "must be finite")
    return v


class FuzzyGain:
    """The fuzzy adaptation gain L(e, de) of the fuzzy-adaptive law.

    Args:
        config: axes mode, normalization scales and range of L; default FuzzyConfig().
        rules: output set index per rule, default Table 1 (RULES).
    """

    def __init__(self, config: FuzzyConfig | None = None, rules: Rules = RULES) -> None:
        self.config = config if config is not None else FuzzyConfig()
        self.rules = rules

    def axes(self, e: object, de: object) -> tuple[float, float]:
        """Normalized, clipped table inputs.

        Args:
            e: joint position error q - q_d, rad, shape (n,).
            de: joint velocity error qdot - qdot_d, rad/s, shape (n,).

        Returns:
            (x1, x2), each in [0, 1].

        Raises:
            OptionError: e or de is not a finite 1-D array, shapes differ, or "e1-e2" with n < 2.
        """
        c = self.config
        ev = _vector("e", e, None)
        dv = _vector("de", de, ev.size)
        if c.axes == "error-rate":
            x1, x2 = np.linalg.norm(ev) / c.e_max, np.linalg.norm(dv) / c.de_max
        elif c.axes == "error-r":
            x1, x2 = np.linalg.norm(ev) / c.e_max, np.linalg.norm(dv + c.lam * ev) / c.de_max
        elif c.axes == "e1-e2":
            if ev.size < 2:
                raise OptionError("e", e, 'axes="e1-e2" needs at least 2 joints')
            x1, x2 = abs(ev[0]) / c.e_max, abs(ev[1]) / c.e_max
        else:  # "max-mean"
            a = np.abs(ev)
            x1, x2 = a.max() / c.e_max, a.mean() / c.e_max
        return min(float(x1), 1.0), min(float(x2), 1.0)

    def infer(self, x1: float, x2: float) -> float:
        """Fuzzy output in [1/18, 17/18] for normalized inputs, see :func:`infer`."""
        return infer(x1, x2, self.rules)

    def __call__(self, e: object, de: object) -> float:
        """L = L_min + (L_max - L_min) * infer(*axes(e, de)); e in rad, de in rad/s."""
        c = self.config
        return c.L_min + (c.L_max - c.L_min) * infer(*self.axes(e, de), self.rules)

    def c_struct(self):
        """This gain's rule table as the C struct ``armdyn_fuzzy``."""
        return c_struct(self.rules)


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


class _Law(ControlLaw):
    """What the loop reads from a law besides its torque: no L, rho_hat or eps (logged 0)."""

    rho_hat = 0.0
    eps = 0.0

    def advance(self, L: float, nw: float) -> None:  # noqa: ARG002 (the loop's interface)
        """Nothing to adapt."""


class SlotineLi(_Law):
    """Slotine-Li adaptive control (Slotine & Li 1987).

    Args:
        cfg: the run; uses model, theta0, traj, Kd, Lam, gamma (scalar or (p,)), tau_max, dt.

    Attributes:
        theta_hat: (p,) the current estimate, starting at theta0.
        gamma: (p,) the diagonal of Gamma.
    """

    def __init__(self, cfg: RunConfig) -> None:
        super().__init__(cfg)
        self.theta_hat = self.theta0.copy()
        self.gamma = np.broadcast_to(np.asarray(cfg.gamma, float), self.theta0.shape).copy()
        self._w = np.zeros_like(self.theta0)

    def control(self, t: float, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, float, float]:
        """(tau (n,) N m, 0, 0) at a sample from the measured q (rad), dq (rad/s); keeps
        w = Y^T r for :meth:`advance`."""
        s = sliding_errors(self.traj, self.Lam, t, q, dq)
        Y = self.model.regressor(q, dq, s["v"], s["a"])
        self._w = Y.T @ s["r"]
        return clip(Y @ self.theta_hat - self.kd(q) @ s["r"], self.tau_max), 0.0, 0.0

    def advance(self, L: float, nw: float) -> None:  # noqa: ARG002
        """theta_hat -= dt Gamma w over one control period (w from the last sample)."""
        self.theta_hat = self.theta_hat - self.dt * (self.gamma * self._w)


class ComputedTorque(_Law):
    """Computed torque (inverse dynamics) with the nominal theta0 and the error poles of the
    sliding surface: e'' + 2 Lam e' + Lam^2 e = 0 with the exact model.

    Args:
        cfg: the run; uses model, theta0, traj, Lam, tau_max (Kd is not used).
    """

    def control(self, t: float, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, float, float]:
        """(tau (n,) N m, 0, 0) at a sample from the measured q (rad), dq (rad/s)."""
        s = sliding_errors(self.traj, self.Lam, t, q, dq)
        a_cmd = s["ddqd"] - 2.0 * self.Lam * s["de"] - self.Lam * self.Lam * s["e"]
        return clip(self.model.torque(q, dq, dq, a_cmd, self.theta0), self.tau_max), 0.0, 0.0


class PDGravity(_Law):
    """PD plus gravity compensation with the nominal theta0; K_P = K_D Lam, so the PD part
    is the -K_D r of the other laws.

    Args:
        cfg: the run; uses model, theta0, traj, Kd, Lam, tau_max.
    """

    def control(self, t: float, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, float, float]:
        """(tau (n,) N m, 0, 0) at a sample from the measured q (rad), dq (rad/s)."""
        s = sliding_errors(self.traj, self.Lam, t, q, dq)
        z = np.zeros_like(q)
        G0 = self.model.torque(q, z, z, z, self.theta0)
        return clip(G0 - self.kd(q) @ s["r"], self.tau_max), 0.0, 0.0


LAWS = {"slotine-li": SlotineLi, "computed-torque": ComputedTorque, "pd-gravity": PDGravity}
"""The baseline laws by RunConfig.controller name."""


LAWS = {"slotine-li": SlotineLi, "computed-torque": ComputedTorque, "pd-gravity": PDGravity}
"""The baseline laws by RunConfig.controller name."""
