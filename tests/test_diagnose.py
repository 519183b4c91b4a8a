"""sim.diagnose: the sampled-loop radius against its closed form, each divergence cause forced
in the C loop and named, and the suggested stable dt / Kd checked by running them."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armdyn.sim.advice import GAMMA_KEY, apply_fix
from armdyn.sim.diagnose import CAUSES, diagnose, sampled_radius
from armdyn.sim.simloop import run_c
from armdyn.sim.trajectory import Sinusoids


@pytest.mark.parametrize("m, k, lam", [(0.01, 30.0, 30.0), (2.0, 300.0, 5.0), (0.5, 1.0, 80.0)])
def test_one_joint_radius_crosses_one_at_the_jury_limit(m, k, lam):
    """One joint, M = M̂ = m: the Jury test of z² - (2 - a - b/2) z + (1 - a + b/2) with
    a = dt (λ + k/m), b = dt² k λ / m gives stability iff a < 2 (while a > b/2)."""
    dt_lim = 2.0 / (lam + k / m)
    M, K = np.array([[m]]), np.array([[k]])
    below = sampled_radius(M, M, K, np.array([lam]), 0.999 * dt_lim)
    above = sampled_radius(M, M, K, np.array([lam]), 1.001 * dt_lim)
    assert below < 1.0 < above, (below, above)


def test_radius_is_batched(rng):
    """A stack of states gives the radii of each state alone."""
    A = rng.standard_normal((4, 3, 3))
    M = A @ np.transpose(A, (0, 2, 1)) + 0.1 * np.eye(3)
    K = np.broadcast_to(np.diag([30.0, 20.0, 10.0]), M.shape)
    lam = np.array([30.0, 10.0, 5.0])
    got = sampled_radius(M, M, K, lam, 0.01)
    ref = [sampled_radius(M[i], M[i], K[i], lam, 0.01) for i in range(4)]
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-14)


@pytest.fixture(scope="module")
def ur5_any_arm():
    """law -> the any-arm run of that law on UR5, 2 s."""
    from armdyn.sim.models import example_robot_urdf
    from armdyn.sim.scenario import ANY_ARM, Scenario, load_scenario, runs

    if example_robot_urdf("ur5_robot.urdf") is None:
        pytest.skip("example-robot-data has no ur5_robot.urdf")
    sc = load_scenario(ANY_ARM, model="example-robot-data:ur5_robot.urdf")
    short = Scenario(sc.name, sc.path, {**sc.settings, "t_end": 2.0})
    specs = {spec.controller: spec.config for spec in runs(short)}
    return specs.__getitem__


def _diverged(cfg):
    res = run_c(cfg)
    assert res.status != 0, "the run was meant to diverge"
    return res, diagnose(cfg, res)


FORCED = {
    "stiffness": (dict(dt=0.05), "dt"),  # K_D = 30 and Lambda = 30 far too stiff at 20 Hz
    "robust-gain": (dict(L=30.0), "layer_guard"),  # rho_hat grows until rho_hat^2/eps explodes
    "saturation": (dict(tau_max=np.full(3, 20.0), q_limit=1.5), "tau_max"),  # gravity > 20 N m
    "joint-limit": (dict(q_limit=0.3), "q_limit"),  # the 0.5 rad reference leaves the limit
}


@pytest.mark.parametrize("cause", sorted(FORCED))
def test_each_cause_is_named_with_its_setting(paper_config, cause):
    kw, setting = FORCED[cause]
    cfg = paper_config("sin", **kw)
    res, d = _diverged(cfg)
    assert d.cause == cause, d.message
    assert d.t == res.t[-1] and d.onset is not None and 0.0 <= d.onset <= d.t
    assert setting in d.message and setting in d.settings, (d.message, d.settings)
    assert f"{d.onset:.4f}" in d.message and "\n" not in d.message
    json.dumps(d.as_dict(), allow_nan=False)  # JSON-ready, no NaN
    if cause in ("stiffness", "robust-gain"):
        assert d.value > d.limit == 1.0  # a radius or a gain ratio above its limit
    if cause == "saturation":
        assert d.joint is not None and d.value >= 0.5
    if cause == "joint-limit":
        assert d.joint is not None and d.value > d.limit == 0.3
        assert d.settings["q_limit"] == pytest.approx(0.5, abs=1e-6)  # the reference's reach


@pytest.mark.parametrize(
    "law, gain",
    [("slotine-li", "K_D*dt"), ("computed-torque", "Lambda*dt"), ("pd-gravity", "K_D*dt")],
)
def test_baselines_too_stiff_at_10_hz(paper_config, law, gain):
    """Every law's sampled loop has its own D and B: each is diagnosed at dt = 0.1 s."""
    _, d = _diverged(paper_config("sin", controller=law, dt=0.1))
    assert d.cause == "stiffness" and d.onset == 0.0 and gain in d.message, d.message
    assert 0.0 < d.settings["dt"] < 0.1


def test_robust_gain_onset_is_before_a_late_divergence(paper_config):
    """L = 10 chatters beyond the sampled limit long before the state leaves its bounds."""
    _, d = _diverged(paper_config("sin", L=10.0))
    assert d.cause == "robust-gain" and d.onset < 1.0 < d.t, (d.onset, d.t)


def _stiff(paper_config, dt, **kw):
    """No payload (M̂ = M), a negligible robust term, and an initial error of 0.01 rad."""
    traj = Sinusoids.paper("sin", 0.5, 3)
    return paper_config(
        "sin",
        payload=0.0,
        L=1e-9,
        dt=dt,
        t_end=400 * dt,
        q0=traj(0.0)[0] + 0.01,
        **{"traj": traj, **kw},
    )


def test_linearized_limit_is_the_c_loops_limit(arm3, paper_config):
    """Held at one configuration, the nonlinear C loop is stable 3 % inside the dt at which
    the sampled radius reaches 1 and diverges (by stiffness) 3 % beyond it."""
    from armdyn.sim.plant import loaded_theta

    qc = np.array([0.3, 0.5, -0.4])
    still = Sinusoids(qc, np.zeros(3), np.ones(3), np.zeros(3))
    M = arm3.mass_matrix(qc, loaded_theta(arm3, 0.0))
    K, lam = np.diag(np.full(3, 30.0)), np.full(3, 30.0)
    lo, hi = 1e-4, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if sampled_radius(M, M, K, lam, mid) < 1.0 else (lo, mid)
    for factor, diverges in ((0.97, False), (1.03, True)):
        dt = factor * lo
        cfg = paper_config(
            "sin", payload=0.0, L=1e-9, dt=dt, t_end=600 * dt, traj=still, q0=qc + 1e-3
        )
        res = run_c(cfg)
        assert (res.status != 0) == diverges, (factor, res.t[-1])
        if diverges:
            assert diagnose(cfg, res).cause == "stiffness"


def test_suggested_dt_and_kd_make_the_run_stable(paper_config):
    """The fix the stiffness message suggests works: the same run at 0.8x the suggested dt,
    or with 0.8x the suggested Kd, finishes. (The suggestion is taken at the worst logged
    state, including the divergence's own: measured, it is conservative by 10-30 %.)"""
    _, d = _diverged(_stiff(paper_config, 0.05))
    assert d.cause == "stiffness"
    dt_ok, kd_ok = d.settings["dt"], np.array(d.settings["Kd"])
    assert 0.0 < dt_ok < 0.05 and np.all(kd_ok < 30.0)
    assert run_c(_stiff(paper_config, 0.8 * dt_ok)).status == 0
    assert run_c(_stiff(paper_config, 0.05, Kd=0.8 * kd_ok)).status == 0


@pytest.mark.parametrize("cause", sorted(FORCED))
def test_the_named_fix_applied_finishes_the_run(paper_config, cause):
    """Each forced divergence names one change (``fix``, in the message as a scenario
    fragment); applied, the same run finishes. A dt in a fix is never below 1e-6 s."""
    kw, _ = FORCED[cause]
    cfg = paper_config("sin", **kw)
    _, d = _diverged(cfg)
    assert d.fix and "apply " in d.message, d.message
    assert d.fix.get("dt", 1.0) >= 1e-6
    fixed = apply_fix(cfg, d.fix)
    res = run_c(fixed)
    assert res.status == 0, (cause, d.fix, res.t[-1], diagnose(fixed, res).message)


def test_baselines_fix_finishes_the_run(paper_config):
    for law in ("slotine-li", "computed-torque", "pd-gravity"):
        cfg = paper_config("sin", controller=law, dt=0.1)
        _, d = _diverged(cfg)
        assert run_c(apply_fix(cfg, d.fix)).status == 0, (law, d.fix)


def test_a_drifting_estimate_is_told_from_stiffness_and_fixed(ur5_any_arm):
    """Slotine-Li with 1e5 x the derived Gamma on UR5 (3e4 x runs): theta_hat drifts until
    M_hat makes the held loop unstable (with theta_hat = theta0 it is stable): cause
    "adaptation", and the named gamma_scale finishes the run (the advice was a dt of
    2.8e-9 s before)."""
    cfg = ur5_any_arm("slotine-li")
    cfg = apply_fix(cfg, {GAMMA_KEY: 1e5})
    res, d = _diverged(cfg)
    assert d.cause == "adaptation", d.message
    assert set(d.fix) == {GAMMA_KEY} and 0.0 < d.fix[GAMMA_KEY] < 1.0
    assert run_c(apply_fix(cfg, d.fix)).status == 0


def test_a_hand_given_gamma_that_drifts_is_replaced_by_the_derived_one():
    """Slotine-Li with a stiffness gamma of 1e4 N m/rad (scaled per parameter by the
    torque its columns make) on UR5's any-arm: the weak columns get huge gains, theta_hat
    drifts within 0.1 s; the fix names the derived Gamma, and with it the run finishes."""
    from armdyn.sim.advice import GAMMA_SOURCE_KEY
    from armdyn.sim.models import example_robot_urdf
    from armdyn.sim.scenario import ANY_ARM, Scenario, load_scenario, runs

    if example_robot_urdf("ur5_robot.urdf") is None:
        pytest.skip("example-robot-data has no ur5_robot.urdf")
    sc = load_scenario(ANY_ARM, model="example-robot-data:ur5_robot.urdf")
    law = [{"name": "slotine-li", "gamma": 1e4}]
    short = Scenario(sc.name, sc.path, {**sc.settings, "t_end": 2.0, "controllers": law})
    (spec,) = runs(short)
    _, d = _diverged(spec.config)
    assert d.cause == "adaptation" and d.fix == {GAMMA_SOURCE_KEY: "derived"}, d.message
    assert run_c(apply_fix(spec.config, d.fix)).status == 0


def test_bandwidth_gains_too_stiff_name_a_bandwidth(ur5_any_arm):
    """Gains from a bandwidth, made 8x too stiff for the sampled loop: the fix is a
    bandwidth (the scenario's own knob), and it runs."""
    cfg = ur5_any_arm("pd-gravity")
    f = cfg.derived["gains"]["bandwidth_hz"]
    stiff = apply_fix(cfg, {"bandwidth_hz": 8.0 * f})
    assert stiff.derived["gains"]["bandwidth_hz"] == 8.0 * f
    _, d = _diverged(stiff)
    assert d.cause == "stiffness" and set(d.fix) == {"bandwidth_hz"}, d.message
    assert d.fix["bandwidth_hz"] < 8.0 * f
    assert run_c(apply_fix(stiff, d.fix)).status == 0


def test_unclassified_when_no_cause_fits(paper_config):
    """A free-falling arm (no control) passing its joint limit is a joint-limit case; a
    stopped run within its limits and with a stable loop is unclassified."""
    cfg = paper_config("sin", controller="none", q_limit=0.3)
    _, d = _diverged(cfg)
    assert d.cause == "joint-limit"
    res = run_c(paper_config("sin"))  # converged: rho_hat stays near the true bound
    res.status = 1  # pretend the loop stopped here, for no reason the logs show
    d = diagnose(paper_config("sin"), res)
    assert d.cause == "unclassified" and d.onset is None and d.value is None
    assert set(CAUSES) >= {d.cause} and "no cause found" in d.message


def test_chatter_without_runaway_is_not_the_cause(paper_config):
    """The paper's converged run chatters beyond the layer's sampled limit for much of its
    tail with rho_hat near the true bound: a joint limit crossed late is the joint limit."""
    cfg = paper_config("sin", q_limit=0.5 + 1e-4)  # the reference's peak, plus a little
    _, d = _diverged(cfg)
    assert d.t > 1.0 and d.cause == "joint-limit", d.message
