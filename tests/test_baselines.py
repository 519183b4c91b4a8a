"""The baselines beside Spong's law: Slotine-Li, computed torque, PD + gravity.

Each numpy law is checked against its formula built from independent pieces (M, C, G of
the generated model rather than the regressor or the recursion the law uses), the C loop
against the numpy loop, and each law against a property of its closed loop.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from law_oracles import ComputedTorque, PDGravity, SlotineLi
from reference_loop import run_reference

from armdyn.derive.errors import OptionError
from armdyn.sim.errors import ScenarioError
from armdyn.sim.gamma import SCALE_FLOOR, scaled_gamma
from armdyn.sim.law_names import CONTROLLERS
from armdyn.sim.scenario import load_scenario, runs
from armdyn.sim.simloop import run_c
from armdyn.sim.trajectory import Sinusoids
from helpers import ARM3_URDF

BASELINES = ("slotine-li", "computed-torque", "pd-gravity")
FIELDS = ("q", "dq", "tau", "L", "rho_hat", "eps")
Q, DQ, T = np.array([0.1, 0.2, -0.1]), np.array([0.3, -0.2, 0.1]), 0.7


@pytest.fixture(scope="module")
def arm3_base(tmp_path_factory):
    """arm3 derived with --params base (15 parameters)."""
    from armdyn.derive.loader import load
    from armdyn.derive.pipeline import DeriveOptions, derive

    out = tmp_path_factory.mktemp("base")
    return load(derive(ARM3_URDF, out=out, options=DeriveOptions(params="base")).folder)


def _gamma(arm3, paper_config, stiffness=1000.0):
    cfg = paper_config()
    return scaled_gamma(arm3, cfg.traj, cfg.t_end, stiffness)


def _errors(cfg, t, q, dq):
    qd, dqd, ddqd = cfg.traj(t)
    e, de = q - qd, dq - dqd
    return e, de, de + cfg.Lam * e, ddqd


def test_slotine_li_torque_and_update(paper_config, arm3, rng):
    gamma = rng.uniform(0.1, 2.0, arm3.n_params)
    cfg = paper_config(controller="slotine-li", gamma=gamma, dt=2e-3)
    law = SlotineLi(cfg)
    law.theta_hat = arm3.theta + rng.normal(size=arm3.n_params)
    th = law.theta_hat.copy()
    tau, L, nw = law.control(T, Q, DQ)
    e, de, r, ddqd = _errors(cfg, T, Q, DQ)
    qd, dqd, _ = cfg.traj(T)
    v, a = dqd - 30 * e, ddqd - 30 * de
    ref = arm3.mass_matrix(Q, th) @ a + arm3.coriolis(Q, DQ, th) @ v + arm3.gravity(Q, th) - 30 * r
    np.testing.assert_allclose(tau, ref, rtol=0, atol=1e-9)
    assert (L, nw) == (0.0, 0.0) and law.rho_hat == law.eps == 0.0
    law.advance(L, nw)
    Y = arm3.regressor(Q, DQ, v, a)
    np.testing.assert_allclose(law.theta_hat, th - 2e-3 * gamma * (Y.T @ r), rtol=0, atol=1e-12)


def test_computed_torque_is_inverse_dynamics_with_theta0(paper_config, arm3):
    cfg = paper_config(controller="computed-torque", Lam=np.array([20.0, 30.0, 40.0]))
    tau, _, _ = ComputedTorque(cfg).control(T, Q, DQ)
    e, de, _, ddqd = _errors(cfg, T, Q, DQ)
    a_cmd = ddqd - 2 * cfg.Lam * de - cfg.Lam**2 * e
    th = arm3.theta
    ref = arm3.mass_matrix(Q, th) @ a_cmd + arm3.coriolis(Q, DQ, th) @ DQ + arm3.gravity(Q, th)
    np.testing.assert_allclose(tau, ref, rtol=0, atol=1e-9)


def test_pd_gravity_is_g0_minus_kd_r(paper_config, arm3):
    cfg = paper_config(
        controller="pd-gravity", Kd=np.array([10.0, 20.0, 30.0]), tau_max=np.array([1e3, 1e3, 5.0])
    )
    tau, _, _ = PDGravity(cfg).control(T, Q, DQ)
    e, de, _, _ = _errors(cfg, T, Q, DQ)
    ref = arm3.gravity(Q, arm3.theta) - cfg.Kd * de - cfg.Kd * cfg.Lam * e
    assert abs(ref[2]) > 5.0  # the limit acts on joint 3
    np.testing.assert_allclose(tau, np.clip(ref, -cfg.tau_max, cfg.tau_max), rtol=0, atol=1e-9)


CASES = {  # (settings, horizon s); saturating most of the time, a loop is chaotic: 0.3 s
    "plain": ({}, 1.0),
    "noise-substeps": ({"noise_q": 1e-4, "noise_dq": 1e-3, "seed": 3, "substeps": 2}, 1.0),
    "limits-offset": (
        {"tau_max": np.array([200.0, 400.0, 150.0]), "q0": np.array([0.05, -0.05, 0.1])},
        0.3,
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("law", BASELINES)
def test_c_loop_equals_numpy_loop(paper_config, arm3, law, case):
    """Same trajectories (1e-9 rad), and every other log to 1e-9 of its scale."""
    options, t_end = CASES[case]
    cfg = paper_config(
        kind="sin", t_end=t_end, controller=law, gamma=_gamma(arm3, paper_config), **options
    )
    got, ref = run_c(cfg), run_reference(cfg)
    m = cfg.n_steps + 1
    assert got.status == ref.status == 0 and len(got.t) == m
    np.testing.assert_allclose(got.q, ref.q, rtol=0, atol=1e-9)
    for name in FIELDS:
        a, b = getattr(got, name), getattr(ref, name)
        np.testing.assert_allclose(
            a, b, rtol=0, atol=1e-9 * (1.0 + np.max(np.abs(b))), err_msg=name
        )
    if law == "slotine-li":
        scale = 1.0 + np.max(np.abs(ref.theta_hat))
        np.testing.assert_allclose(got.theta_hat, ref.theta_hat, rtol=0, atol=1e-9 * scale)
        assert got.theta_hat.shape == (m, arm3.n_params)
        assert "theta_hat" in got.arrays()
    else:
        assert got.theta_hat is None and "theta_hat" not in got.arrays()


@pytest.mark.parametrize("law", BASELINES)
def test_base_parameter_model(paper_config, arm3, arm3_base, law):
    """With --params base (p = 15) each law runs, C == numpy; the non-adaptive laws, which
    see theta only through Y theta0 = Y_b K theta0, give the standard model's trajectory."""
    theta_b = arm3_base.base_map @ paper_config().theta_true
    gamma = _gamma(arm3_base, paper_config)
    assert gamma.shape == (15,)
    cfg = paper_config(
        t_end=1.0,
        controller=law,
        model=arm3_base,
        theta_true=theta_b,
        theta0=arm3_base.theta,
        gamma=gamma,
    )
    got, ref = run_c(cfg), run_reference(cfg)
    assert got.status == ref.status == 0
    np.testing.assert_allclose(got.q, ref.q, rtol=0, atol=1e-9)
    if law != "slotine-li":
        std = run_c(paper_config(t_end=1.0, controller=law))
        np.testing.assert_allclose(got.q, std.q, rtol=0, atol=1e-9)
        np.testing.assert_allclose(got.tau, std.tau, rtol=0, atol=1e-6)


def test_computed_torque_with_exact_model_has_the_double_pole(paper_config, arm3):
    """theta_true = theta0: e'' + 2 Lam e' + Lam^2 e = 0, so from e(0) = e0, e'(0) = 0,
    e(t) = e0 (1 + Lam t) exp(-Lam t). The zero-order hold adds an O(dt) error: measured
    4.3e-3 |e0| at 1 kHz and 4.3e-4 |e0| at 10 kHz (bounds 6e-3 and 6e-4)."""
    e0 = np.array([0.02, -0.01, 0.015])
    cfg = paper_config(
        controller="computed-torque",
        theta_true=arm3.theta,
        t_end=0.3,
        Lam=np.array([10.0, 20.0, 30.0]),
    )
    cfg = dataclasses.replace(cfg, q0=cfg.traj(0.0)[0] + e0, dq0=cfg.traj(0.0)[1])
    for dt, bound in ((1e-3, 6e-3), (1e-4, 6e-4)):
        res = run_c(dataclasses.replace(cfg, dt=dt))
        want = e0 * (1 + np.outer(res.t, cfg.Lam)) * np.exp(-np.outer(res.t, cfg.Lam))
        np.testing.assert_allclose(res.error, want, rtol=0, atol=bound * np.max(np.abs(e0)))


def test_pd_gravity_settles_where_the_gravity_error_is_balanced(paper_config, arm3):
    """A set point (A = 0) with the 5 kg payload unknown: at rest G0(q) - Kd Lam e = G(q),
    so the offset is e = (Kd Lam)^-1 (G0 - G)(q); exact gravity (no payload) leaves none.
    K_P = Kd Lam = 1000 N m/rad with Kd = 200 N m s/rad, well damped: after 15 s the
    transient left is 7e-12 rad (measured)."""
    traj = Sinusoids(np.array([0.3, 0.5, -0.4]), np.zeros(3), np.ones(3), np.zeros(3))
    cfg = paper_config(
        controller="pd-gravity",
        traj=traj,
        q0=np.zeros(3),
        t_end=15.0,
        Kd=np.full(3, 200.0),
        Lam=np.full(3, 5.0),
    )
    res = run_c(cfg)
    q = res.q[-1]
    gap = arm3.gravity(q, cfg.theta0) - arm3.gravity(q, cfg.theta_true)
    assert np.max(np.abs(gap)) > 10.0  # the payload matters
    np.testing.assert_allclose(res.error[-1], gap / (cfg.Kd * cfg.Lam), rtol=0, atol=1e-10)
    exact = run_c(dataclasses.replace(cfg, theta_true=arm3.theta))
    np.testing.assert_allclose(exact.error[-1], 0.0, rtol=0, atol=1e-10)


def _slotine_li_lyapunov(cfg, res):
    """V = 1/2 r'Mr + 1/2 (theta_hat - theta)' Gamma^-1 (theta_hat - theta)."""
    qd, dqd, _ = cfg.traj.sample(res.t)
    e = res.q - qd
    r = res.dq - dqd + cfg.Lam * e
    d = res.theta_hat - cfg.theta_true
    V = 0.5 * np.sum(d * d / cfg.gamma, axis=1)
    for k in range(len(res.t)):
        V[k] += 0.5 * r[k] @ cfg.model.mass_matrix(res.q[k], cfg.theta_true) @ r[k]
    return V


def test_slotine_li_lyapunov_does_not_increase(paper_config, arm3, rng):
    """dV/dt = -r'Kd r in continuous time. Sampled, V rises above its running minimum by
    the zero-order hold's error only, which vanishes as dt -> 0: at most 1e-3 V0 at 1 kHz,
    1e-7 V0 at 10 kHz (measured 9.8e-4, 4.2e-8), none at 20 kHz; V falls by 30 % in 2 s."""
    cfg = paper_config(
        controller="slotine-li",
        gamma=rng.uniform(0.5, 2.0, arm3.n_params),
        t_end=2.0,
        q0=paper_config().q0 + 0.02,
    )
    for dt, bound in ((1e-3, 1e-3), (1e-4, 1e-7), (5e-5, 1e-12)):
        res = run_c(dataclasses.replace(cfg, dt=dt))
        assert res.status == 0
        V = _slotine_li_lyapunov(cfg, res)
        assert np.max(V - np.minimum.accumulate(V)) <= bound * V[0], dt
        assert V[-1] < 0.75 * V[0]


def test_adaptation_buys_tracking(paper_config, arm3):
    """With the unknown 5 kg payload on paper-sin, Slotine-Li ends with a smaller tracking
    error than computed torque and PD + gravity, which keep the wrong theta0 (measured
    worst-joint RMS over the last half: 2.5e-3, 1.5e-2 and 9.7e-2 rad)."""
    tail = {}
    for law in BASELINES:
        res = run_c(paper_config(t_end=10.0, controller=law, gamma=_gamma(arm3, paper_config)))
        assert res.status == 0
        e = res.error[len(res.t) // 2 :]
        tail[law] = np.max(np.sqrt(np.mean(e**2, axis=0)))
    assert tail["slotine-li"] < 0.5 * tail["computed-torque"] < 0.5 * tail["pd-gravity"]


def test_scaled_gamma_sets_the_mean_adaptation_stiffness(paper_config, arm3):
    """mean over the trajectory of trace(Y Gamma Y^T) = n * stiffness; zero columns get 0."""
    cfg = paper_config()
    gamma = scaled_gamma(arm3, cfg.traj, cfg.t_end, 250.0)
    ts = np.linspace(0.0, cfg.t_end, 500)
    Ys = [arm3.regressor(*cfg.traj(t)[:2], *cfg.traj(t)[1:]) for t in ts]
    col = np.mean([np.sum(Y * Y, axis=0) for Y in Ys], axis=0)
    zero = col <= 1e-24 * col.max()
    assert np.any(zero) and np.all(gamma[zero] == 0.0) and np.all(gamma[~zero] > 0.0)
    assert np.all(col[~zero] >= SCALE_FLOOR**2 * col.max())  # the floor does not act here
    trace = np.mean([np.trace(Y @ np.diag(gamma) @ Y.T) for Y in Ys])
    np.testing.assert_allclose(trace, 3 * 250.0, rtol=1e-12, atol=0)


def test_run_c_checks_gamma(paper_config):
    cfg = paper_config(t_end=0.01, controller="slotine-li")
    with pytest.raises(OptionError, match="gamma"):
        run_c(dataclasses.replace(cfg, gamma=np.ones(7)))
    with pytest.raises(OptionError, match="gamma"):
        run_c(dataclasses.replace(cfg, gamma=-1.0))
    with pytest.raises(OptionError, match="controller"):
        run_c(dataclasses.replace(cfg, controller="slotine"))
    with pytest.raises(OptionError, match="controller"):
        run_reference(dataclasses.replace(cfg, controller="slotine"))
    assert CONTROLLERS[:2] == ("none", "robust")  # simloop.h's ARMDYN_CTRL_NONE, _ROBUST


def _scenario(tmp_path, controllers, **extra):
    data = {"extends": "paper-sin", "controllers": controllers, **extra}
    path = tmp_path / "s.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    return str(path)


def test_scenario_builds_every_law(tmp_path, arm3):
    ctrls = [
        {"name": "fixed", "L": 1.0},
        {"name": "slotine-li", "gamma": 500.0},
        {"name": "slotine-li-list", "gamma": [0.5] * 30},
        {"name": "computed-torque"},
        {"name": "pd-gravity"},
    ]
    with pytest.raises(ScenarioError, match="slotine-li-list"):
        load_scenario(_scenario(tmp_path, ctrls))
    del ctrls[2]
    specs = runs(load_scenario(_scenario(tmp_path, ctrls)), arm3)
    got = [(s.controller, s.config.controller) for s in specs]
    assert got == [
        ("fixed", "robust"),
        ("slotine-li", "slotine-li"),
        ("computed-torque", "computed-torque"),
        ("pd-gravity", "pd-gravity"),
    ]
    cfg = specs[1].config
    np.testing.assert_allclose(
        cfg.gamma, scaled_gamma(arm3, cfg.traj, cfg.t_end, 500.0), rtol=0, atol=0
    )
    listed = runs(
        load_scenario(_scenario(tmp_path, [{"name": "slotine-li", "gamma": [0.5] * 30}])), arm3
    )
    np.testing.assert_array_equal(listed[0].config.gamma, np.full(30, 0.5))


@pytest.mark.parametrize(
    ("ctrl", "key"),
    [
        ({"name": "slotine-li"}, "controllers[0].gamma"),
        ({"name": "slotine-li", "gamma": -1.0}, "controllers[0].gamma"),
        ({"name": "slotine-li", "gamma": []}, "controllers[0].gamma"),
        ({"name": "slotine-li", "gamma": [1.0, "x"]}, "controllers[0].gamma[1]"),
        ({"name": "pd-gravity", "gamma": 1.0}, "controllers[0].gamma"),
        ({"name": "computed-torque", "L": 1.0}, "controllers[0].L"),
    ],
)
def test_scenario_rejects_bad_controller_settings(tmp_path, ctrl, key):
    with pytest.raises(ScenarioError) as info:
        load_scenario(_scenario(tmp_path, [ctrl]))
    assert key in str(info.value) and "\n" not in str(info.value)


def test_scenario_checks_gamma_length_against_the_model(tmp_path, arm3):
    sc = load_scenario(_scenario(tmp_path, [{"name": "slotine-li", "gamma": [1.0] * 15}]))
    with pytest.raises(ScenarioError, match="15 entries but the model has 30 parameters"):
        runs(sc, arm3)


def test_sweeps_run_a_law_once_when_it_does_not_use_the_setting(tmp_path, arm3):
    ctrls = [
        {"name": "fixed", "L": 1.0},
        {"name": "pd-gravity"},
        {"name": "slotine-li", "gamma": 100.0},
    ]
    eps = runs(
        load_scenario(_scenario(tmp_path, ctrls, sweep={"key": "eps_min", "values": [1.0, 3.0]})),
        arm3,
    )
    assert [(s.controller, s.sweep_value) for s in eps] == [
        ("fixed", 1.0),
        ("fixed", 3.0),
        ("pd-gravity", None),
        ("slotine-li", None),
    ]
    pay = runs(
        load_scenario(_scenario(tmp_path, ctrls, sweep={"key": "payload", "values": [0.0, 5.0]})),
        arm3,
    )
    assert len(pay) == 6
    added = [s.config.theta_true[20] - arm3.theta[20] for s in pay if s.controller == "pd-gravity"]
    np.testing.assert_allclose(added, [0.0, 5.0], rtol=0, atol=1e-12)  # last body's mass
