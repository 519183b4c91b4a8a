"""The closed loop in plain Python/numpy: the reference for the C loop (sim/csrc/simloop.c)
and, through the numpy oracle laws of law_oracles.py, for the generated controllers it runs.

The C loop's steps per control period, in its order (measure, law, log, bounds check, the
plant's substeps, the adaptation's update), computed another way: the laws form
Y(q, q̇, v, a) and multiply (the C takes Yᵀr and Yθ from the O(n) ``NAME_regressor_transpose``
and ``NAME_torque``, and Y only for the layer guard or a folder without the former), the
plant solves for q̈ by numpy's Cholesky of M (the C calls ``NAME_forward_dynamics``, a
sparse LᵀDL factorization), and the reference is sin and cos at every sample (the C
re-anchors it every REANCHOR periods). Every dynamics evaluation goes through the ctypes
wrappers of :class:`derive.loader.CompiledModel` and every vector operation through numpy.
So the two loops agree to rounding, not bit for bit: the tests compare them to 1e-9 of
each log's scale; the benchmark times them.
"""

from __future__ import annotations

import numpy as np
from law_oracles import LAWS, RobustAdaptive

from armdyn.derive.errors import DynamicsError, OptionError
from armdyn.sim.config import INTEGRATORS, Result, RunConfig, finalize
from armdyn.sim.law_names import CONTROLLERS
from armdyn.sim.plant import Plant


def _bad(cfg: RunConfig, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> bool:
    return not (
        np.all(np.abs(q) <= cfg.q_limit)
        and np.all(np.abs(dq) <= cfg.dq_limit)
        and np.all(np.isfinite(tau))
    )


def _law(cfg: RunConfig):
    if cfg.controller not in CONTROLLERS:
        raise OptionError("controller", cfg.controller, f"use one of {CONTROLLERS}")
    if cfg.controller == "none":
        return None
    return RobustAdaptive(cfg) if cfg.controller == "robust" else LAWS[cfg.controller](cfg)


def run_reference(cfg: RunConfig) -> Result:
    """Simulates one run in numpy.

    Args:
        cfg: the run.

    Returns:
        The logs; ``status`` is 0, or 1 if the state left the bounds (the logs then end
        at the first bad sample), or 3 if the mass matrix stopped being positive definite.

    Raises:
        OptionError: the controller is unknown.
    """
    n, N = cfg.n, cfg.n_steps
    plant = Plant(cfg.model, cfg.theta_true)
    ctrl = _law(cfg)
    theta_hat = np.zeros((N + 1, cfg.model.n_params)) if cfg.controller == "slotine-li" else None
    noise = cfg.noise()
    q, dq = cfg.vec("q0"), cfg.vec("dq0")
    h = cfg.dt / cfg.substeps
    if cfg.integrator not in INTEGRATORS:
        raise OptionError("integrator", cfg.integrator, f"use one of {INTEGRATORS}")
    step = plant.rk4 if cfg.integrator == "rk4" else plant.semi_implicit_euler
    logs: dict[str, np.ndarray] = {k: np.zeros((N + 1, n)) for k in ("q", "dq", "tau")}
    logs.update({k: np.zeros(N + 1) for k in ("L", "rho", "eps")})
    status, m = 0, N + 1
    for k in range(N + 1):
        t = k * cfg.dt
        qm, dqm = q, dq
        if noise is not None:
            qm, dqm = q + noise[k, :n], dq + noise[k, n:]
        if ctrl is None:
            tau, L, nw, rho, eps = np.zeros(n), 0.0, 0.0, 0.0, 0.0
        else:
            tau, L, nw = ctrl.control(t, qm, dqm)
            rho, eps = ctrl.rho_hat, getattr(ctrl, "eps_used", ctrl.eps)
        logs["q"][k], logs["dq"][k], logs["tau"][k] = q, dq, tau
        logs["L"][k], logs["rho"][k], logs["eps"][k] = L, rho, eps
        if theta_hat is not None:
            theta_hat[k] = ctrl.theta_hat
        if _bad(cfg, q, dq, tau):
            status, m = 1, k + 1
            break
        if k == N:
            break
        try:
            for _ in range(cfg.substeps):
                q, dq = step(q, dq, tau, h)
        except (np.linalg.LinAlgError, DynamicsError):  # NaN or singular M: blown up
            status, m = 3, k + 1
            break
        if ctrl is not None:
            ctrl.advance(L, nw)
    return finalize(
        cfg,
        logs["q"][:m],
        logs["dq"][:m],
        logs["tau"][:m],
        logs["L"][:m],
        logs["rho"][:m],
        logs["eps"][:m],
        status,
        None if theta_hat is None else theta_hat[:m],
    )
