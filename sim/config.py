"""One closed-loop run as data (:class:`RunConfig`) and its logged result (:class:`Result`).

Both loops, the C one (:mod:`sim.simloop`) and the numpy one (tests/reference_loop.py), take a
RunConfig and return a Result with the same fields, so they can be compared array by array.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, get_args

import numpy as np

from ..derive.loader import CompiledModel
from .fuzzy import FuzzyConfig
from .law_names import Controller, GainSource
from .trajectory import Sinusoids

if TYPE_CHECKING:
    from .tuning import LoopGains

EPS_MIN = 0.01
"""Default floor of the boundary layer eps (RunConfig and scenario files alike)."""
Integrator = Literal["rk4", "semi-implicit-euler"]
"""A plant integrator, in the order of simloop.h's ARMDYN_INT_*: classical RK4 (four
evaluations of the dynamics per substep; the default) or semi-implicit Euler (one; first
order, for long sweeps; accuracy measured in docs/controller.md, "Plant integrator")."""
INTEGRATORS: tuple[Integrator, ...] = get_args(Integrator)


@dataclass(frozen=True)
class RunConfig:
    """Everything one run needs. Arrays have shape (n,) unless said otherwise.

    Attributes:
        model: the generated dynamics (``derive.loader.load``).
        theta_true: (p,) parameters of the simulated arm.
        theta0: (p,) the controller's nominal parameters.
        traj: desired trajectory.
        t_end: horizon, s.
        dt: control period, s (zero-order hold in between).
        substeps: integrator steps per control period.
        integrator: the plant's integrator.
        q0, dq0: initial state, rad and rad/s.
        controller: the law (:data:`sim.law_names.Controller`).
        gamma: Slotine-Li's adaptation gains, the diagonal of Gamma: a scalar or (p,), each
            in (its parameter's unit)^2 / J (see ``sim.gamma.scaled_gamma``).
        Kd: K_D, N m s/rad: (n,) its diagonal, or (n, n) the whole symmetric positive
            definite matrix (the bandwidth gains K_D = ω_b M0(q0), sim.tuning).
        Lam: diagonal of Lambda, 1/s.
        rho0: initial estimate of the bound rho (units of theta).
        eps0: initial boundary layer (units of theta times N m ... see docs/controller.md).
        eps_k: decay rate k of eps, 1/s.
        eps_min: floor of eps (>= 0; 0 reproduces the unfloored law; default EPS_MIN).
        layer_room: the layer guard of Spong's law, 1/s (0: off; > 0: each sample uses
            eps >= rho_hat^2 |L0^-1 Y|_F^2 / layer_room, M0(q) = L0 L0^T the nominal M;
            ``sim.tuning.layer_room`` derives it, docs/controller.md).
        kd_mass: 1/s; > 0 adds kd_mass M0(q) to K_D at each sample, M0 the nominal mass
            matrix at the measured q (inertia-weighted gains, sim.tuning.bandwidth_gains;
            not used by computed torque); 0: K_D = Kd.
        gain: Spong's adaptation gain, a constant or fuzzy (:data:`sim.law_names.GainSource`).
        L: the fixed adaptation gain (used when gain == "fixed").
        fuzzy: the fuzzy gain's configuration (used when gain == "fuzzy").
        tau_max: torque limits, N m, or None.
        noise_q, noise_dq: standard deviations of the measurement noise, rad and rad/s.
        seed: seed of the noise generator.
        q_limit, dq_limit: a run with |q_i| or |dq_i| above these has diverged.
        label: a name for messages, e.g. ``paper-cos/fuzzy``.
        derived: the settings derived from the robot and the checks made before the run
            (``sim.derived``; JSON-ready, for metrics.json), or None.
    """

    model: CompiledModel
    theta_true: np.ndarray
    theta0: np.ndarray
    traj: Sinusoids
    t_end: float = 10.0
    dt: float = 1e-3
    substeps: int = 1
    integrator: Integrator = "rk4"
    q0: np.ndarray | None = None
    dq0: np.ndarray | None = None
    controller: Controller = "robust"
    gamma: float | np.ndarray = 0.0
    Kd: np.ndarray | None = None
    Lam: np.ndarray | None = None
    rho0: float = 0.0
    eps0: float = 1.0
    eps_k: float = 1.0
    eps_min: float = EPS_MIN
    layer_room: float = 0.0
    kd_mass: float = 0.0
    gain: GainSource = "fixed"
    L: float = 1.0
    fuzzy: FuzzyConfig = field(default_factory=FuzzyConfig)
    tau_max: np.ndarray | None = None
    noise_q: float = 0.0
    noise_dq: float = 0.0
    seed: int = 0
    q_limit: float = 10.0
    dq_limit: float = 100.0
    label: str = "run"
    derived: dict[str, Any] | None = field(default=None, compare=False)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.model.nv

    @property
    def n_steps(self) -> int:
        """Control periods in the horizon; n_steps + 1 samples are logged."""
        return int(round(self.t_end / self.dt))

    def vec(self, name: str, default: float = 0.0) -> np.ndarray:
        """Field ``name`` as a contiguous float (n,) array (``default`` everywhere if None)."""
        value = getattr(self, name)
        if name == "Kd" and np.ndim(value) == 2:
            return np.ascontiguousarray(np.diag(np.asarray(value, float)))
        if value is None:
            return np.full(self.n, float(default))
        return np.ascontiguousarray(np.broadcast_to(np.asarray(value, float), (self.n,)))

    @property
    def gains(self) -> LoopGains:
        """K_D(q) and Λ of the run (:class:`sim.tuning.LoopGains`)."""
        from .tuning import LoopGains

        return LoopGains(self.kd_matrix(), self.vec("Lam"), float(self.kd_mass))

    def kd_matrix(self) -> np.ndarray:
        """K_D as a contiguous (n, n) float array (a diagonal one from an (n,) Kd)."""
        full = self.Kd is not None and np.ndim(self.Kd) == 2
        kd = np.asarray(self.Kd if full else self.vec("Kd"), dtype=float)
        return np.ascontiguousarray(np.diag(kd) if kd.ndim == 1 else kd)

    def noise(self) -> np.ndarray | None:
        """(n_steps + 1, 2n) measurement noise added to (q, dq), or None without noise."""
        if self.noise_q == 0.0 and self.noise_dq == 0.0:
            return None
        rng = np.random.default_rng(self.seed)
        z = rng.standard_normal((self.n_steps + 1, 2 * self.n))
        z[:, : self.n] *= self.noise_q
        z[:, self.n :] *= self.noise_dq
        return z

    def rho_true(self) -> float:
        """The true bound rho = ||theta_true - theta0|| (Euclidean, in Y's parameterization)."""
        return float(np.linalg.norm(np.asarray(self.theta_true) - np.asarray(self.theta0)))


@dataclass
class Result:
    """The logs of one run, sampled at the control instants t_k = k dt.

    Attributes:
        t: (m,) s; m = n_steps + 1, fewer if the run stopped.
        q, dq: (m, n) true state, rad and rad/s.
        qd, dqd: (m, n) desired trajectory.
        tau: (m, n) torque held on [t_k, t_k+1), N m.
        L: (m,) adaptation gain used at t_k.
        rho_hat: (m,) bound estimate at t_k.
        eps: (m,) boundary layer at t_k.
        status: 0 finished, else the loop's status (see :data:`STATUS`).
        theta_hat: (m, p) Slotine-Li's parameter estimate at t_k, or None for other laws.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    qd: np.ndarray
    dqd: np.ndarray
    tau: np.ndarray
    L: np.ndarray
    rho_hat: np.ndarray
    eps: np.ndarray
    status: int = 0
    theta_hat: np.ndarray | None = None

    @property
    def error(self) -> np.ndarray:
        """(m, n) tracking error q - q_d, rad."""
        return self.q - self.qd

    def arrays(self, every: int = 1, dtype: str | None = None) -> dict[str, np.ndarray]:
        """The logs by name (for npz files); ``theta_hat`` only when logged.

        Args:
            every: keep samples 0, every, 2 every, ... and always the last one (the end of
                the run, or the first bad sample of a diverged run): :func:`kept_rows`.
            dtype: the logs in this dtype (e.g. :data:`SAVE_DTYPE`); None keeps float64.
                ``t`` stays float64 either way (exact sample times, 8 bytes a sample).
        """
        names = ("t", "q", "dq", "qd", "dqd", "tau", "L", "rho_hat", "eps", "theta_hat")
        rows = kept_rows(len(self.t), every)
        out = {k: getattr(self, k)[rows] for k in names if getattr(self, k) is not None}
        if dtype is not None:
            out.update({k: v.astype(dtype) for k, v in out.items() if k != "t"})
        return out


SAVE_SAMPLES = 2000
"""At most this many samples of a run go to its .npz by default (:func:`save_stride`): the
``arms`` set (10 s at 4 kHz) is 8.3 MB of .npz instead of 339 MB; ``--full-resolution``
keeps every one.
The metrics and the figures use every sample whatever is saved."""
SAVE_DTYPE = "float32"
"""The dtype of the saved logs by default (``t`` excepted: float64); ``--full-resolution``
saves float64, the loops' own dtype."""


def kept_rows(m: int, every: int = 1) -> np.ndarray:
    """The samples an .npz keeps of m: 0, every, 2 every, ... and the last one (m - 1)."""
    rows = np.arange(0, m, max(1, int(every)))
    if m and rows[-1] != m - 1:
        rows = np.append(rows, m - 1)
    return rows


def save_stride(m: int, every: int = 1, samples: int | None = SAVE_SAMPLES) -> int:
    """The thinning of the .npz of a run of m samples: at least ``every`` (a scenario's
    ``save_every``), and coarser if needed so that :func:`kept_rows` keeps at most
    ``samples`` (None: no cap)."""
    stride = max(1, int(every))
    if samples is not None and m > samples:
        stride = max(stride, -(-(m - 1) // (max(2, samples) - 1)))
    return stride


STATUS = {
    0: "finished",
    1: "diverged",
    2: "a generated function failed",
    3: "the mass matrix is not positive definite (state blew up)",
    4: "bad arguments",
    5: "out of memory",
}
"""Status codes of ``armdyn_sim_run`` (sim/csrc/simloop.h)."""


def finalize(
    cfg: RunConfig,
    q: np.ndarray,
    dq: np.ndarray,
    tau: np.ndarray,
    L: np.ndarray,
    rho: np.ndarray,
    eps: np.ndarray,
    status: int,
    theta_hat: np.ndarray | None = None,
    qd: np.ndarray | None = None,
    dqd: np.ndarray | None = None,
) -> Result:
    """Builds a Result from logs of m samples, adding t and (unless logged as qd, dqd) the
    desired trajectory."""
    m = q.shape[0]
    t = np.arange(m) * cfg.dt
    if qd is None or dqd is None:
        qd, dqd, _ = cfg.traj.sample(t)
    return Result(t, q, dq, qd, dqd, tau, L, rho, eps, status, theta_hat)
