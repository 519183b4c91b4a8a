"""Spong's robust adaptive law: Eq. 7/9/10 pieces, the Lyapunov function, the boundary layer."""

from __future__ import annotations

import dataclasses

import numpy as np
from law_oracles import RobustAdaptive, lyapunov

from armdyn.sim.simloop import run_c


def test_robust_term_is_continuous_and_saturates(paper_config):
    ctrl = RobustAdaptive(paper_config())
    ctrl.rho_hat, ctrl.eps = 2.0, 0.5
    w = np.random.default_rng(0).normal(size=30)
    w_edge = w / np.linalg.norm(w) * (ctrl.eps / ctrl.rho_hat)  # rho |w| = eps: the boundary
    inside = ctrl.robust_term(w_edge * (1 - 1e-12))
    outside = ctrl.robust_term(w_edge * (1 + 1e-12))
    np.testing.assert_allclose(inside, outside, rtol=0, atol=1e-10)
    np.testing.assert_allclose(
        np.linalg.norm(ctrl.robust_term(10 * w)), ctrl.rho_hat, rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(
        ctrl.robust_term(w_edge / 4), -(2.0**2 / 0.5) * w_edge / 4, rtol=0, atol=1e-14
    )


def test_torque_is_eq7(paper_config, arm3):
    cfg = paper_config()
    ctrl = RobustAdaptive(cfg)
    ctrl.rho_hat, ctrl.eps = 3.0, 2.0
    q, dq, t = np.array([0.1, 0.2, -0.1]), np.array([0.3, -0.2, 0.1]), 0.7
    tau, L, nw = ctrl.control(t, q, dq)
    qd, dqd, ddqd = cfg.traj(t)
    e, de = q - qd, dq - dqd
    v, a = dqd - 30 * e, ddqd - 30 * de
    r = dq - v
    Y = arm3.regressor(q, dq, v, a)
    w = Y.T @ r
    u = -3.0 * w / np.linalg.norm(w) if 3.0 * np.linalg.norm(w) > 2.0 else -4.5 * w
    np.testing.assert_allclose(tau, Y @ (arm3.theta + u) - 30 * r, rtol=0, atol=1e-9)
    assert L == 1.0
    np.testing.assert_allclose(nw, np.linalg.norm(w), rtol=0, atol=1e-9)


def test_bound_and_layer_adapt_per_eq10(paper_config):
    ctrl = RobustAdaptive(paper_config(eps0=1.0, eps_k=2.0, eps_min=0.1, dt=1e-3))
    for _ in range(3):
        ctrl.advance(0.5, 4.0)
    np.testing.assert_allclose(ctrl.rho_hat, 3 * 1e-3 * 0.5 * 4.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(ctrl.eps, np.exp(-2.0 * 3e-3), rtol=0, atol=1e-15)
    for _ in range(5000):
        ctrl.advance(0.5, 0.0)
    assert ctrl.eps == 0.1  # the floor


def _lyapunov_rise(cfg):
    res = run_c(cfg)
    assert res.status == 0
    V = lyapunov(cfg, res.q, res.dq, res.rho_hat, res.eps, cfg.L)
    return V, np.max(V - np.minimum.accumulate(V))


def test_lyapunov_does_not_increase(paper_config):
    """V = 1/2 r'Mr + e'Lam Kd e + (rho - rho_hat)^2/(2L) + eps/(4k), eps_min = 0 (no floor).

    The continuous-time law gives dV/dt <= -r'Kd r. Sampling with a zero-order hold adds an
    O(dt) error in the applied torque: at 10 kHz V is monotone to rounding (1e-12 V0); at the
    paper's 1 kHz the largest rise above the running minimum is below 2e-5 V0 (measured
    7e-6 V0), while V itself falls by a factor of about 50 in 2 s.
    """
    cfg = paper_config(kind="sin", t_end=2.0, eps_min=0.0, dt=1e-4)
    V, rise = _lyapunov_rise(cfg)
    assert rise <= 1e-12 * V[0]
    assert V[-1] < V[0] / 20
    V, rise = _lyapunov_rise(dataclasses.replace(cfg, dt=1e-3))
    assert rise <= 2e-5 * V[0]
    assert V[-1] < V[0] / 20


def test_floor_removes_chatter(paper_config):
    """eps_min = 0: the law turns into a switching law and the 1 kHz torque chatters."""
    cfg = paper_config(kind="sin", t_end=10.0)
    chatter = {}
    for em in (0.0, 10.0):
        res = run_c(dataclasses.replace(cfg, eps_min=em))
        tail = res.tau[len(res.t) // 2 :]
        chatter[em] = np.sqrt(np.mean(np.diff(tail, axis=0) ** 2))
    assert chatter[0.0] > 20 * chatter[10.0]
