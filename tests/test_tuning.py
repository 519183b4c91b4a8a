"""Settings derived from the robot (sim.tuning, sim.payload, sim.derived, sim.models): gains
from a bandwidth, the sampled-loop check (and that it predicts divergence), references within
the joint limits, the payload at a link against Pinocchio, the bound rho, `--model`."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.linalg

from armdyn.cli import main
from armdyn.derive.loader import load
from armdyn.sim.config import RunConfig
from armdyn.sim.derived import design, loaded, payload_theta
from armdyn.sim.errors import ScenarioError
from armdyn.sim.models import example_robot_urdf
from armdyn.sim.payload import robot_mass, tool_body
from armdyn.sim.scenario import load_scenario, runs
from armdyn.sim.simloop import run_c
from armdyn.sim.trajectory import Sinusoids
from armdyn.sim.tuning import (
    MARGIN,
    JointRoom,
    LoopGains,
    bandwidth_gains,
    effective_inertia,
    reference_from_limits,
    sampled_loop,
    spectral_radius,
    spong_loop,
    stability_scale,
)
from helpers import example_robot_model


@pytest.fixture(scope="module")
def ur5():
    return example_robot_model("ur5_robot.urdf")


@pytest.fixture(scope="module")
def panda():
    return example_robot_model("panda.urdf")


def _spd(rng, n):
    A = rng.standard_normal((n, n))
    return A @ A.T + 0.05 * np.eye(n)


# ---------------------------------------------------------------- gains from a bandwidth


def test_each_joint_alone_has_the_bandwidth_as_a_double_pole(ur5, panda, rng):
    """Joint i driven against the free rest of the arm: both poles of its linearized loop
    are -2 pi f_b; over the coupled arm the rates of M^-1 K_D average 2 pi f_b."""
    for model in (ur5, panda):
        q0 = rng.uniform(-1.0, 1.0, model.nv)
        M0 = model.mass_matrix(q0)
        g = bandwidth_gains(M0, 3.0, "effective-inertia")
        Kd, Lam = g.Kd, g.Lam
        assert g.kd_mass == 0.0
        w = 2 * math.pi * 3.0
        Minv = np.linalg.inv(M0)
        for i in range(model.nv):
            kappa = Minv[i, i] * Kd[i]  # d2e_i = -Lam de_i - (M^-1)_ii K_D,i (de_i + Lam e_i)
            A = np.array([[0.0, 1.0], [-kappa * Lam[i], -(Lam[i] + kappa)]])
            np.testing.assert_allclose(np.linalg.eigvals(A).real, [-w, -w], rtol=0, atol=1e-6 * w)
        # the coupled continuous loop: eigenvalues -Lam and -eig(M^-1 K_D)
        P, Q = spong_loop(M0, np.diag(Kd), Lam)
        n = model.nv
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Q, -P]])
        eig = np.sort(np.linalg.eigvals(A).real)
        kappa = np.sort(np.linalg.eigvals(Minv @ np.diag(Kd)).real)
        np.testing.assert_allclose(eig, np.sort(np.concatenate([-Lam, -kappa])), rtol=1e-7, atol=0)
        np.testing.assert_allclose(kappa.mean(), w, rtol=1e-12, atol=0)
        assert kappa.max() <= n * w


def test_mass_matrix_gains_put_every_mode_at_the_bandwidth_everywhere(ur5, panda, rng):
    """K_D(q) = w M0(q), Lambda = w I: at any configuration (not only q0) the coupled
    continuous loop M0 (e'' + 2 w e' + w^2 e) = 0 has all 2n poles at -w (a defective double
    pole: checked through the characteristic matrix, not eigenvalue rounding); the
    constant K_D = w M0(q0) does so at q0 only, and its rates spread elsewhere."""
    w = 2 * math.pi * 3.0
    for model in (ur5, panda):
        n = model.nv
        q0 = rng.uniform(-1.0, 1.0, n)
        g = bandwidth_gains(model.mass_matrix(q0), 3.0)
        np.testing.assert_array_equal(g.Kd, np.zeros((n, n)))
        np.testing.assert_allclose(g.kd_mass, w, rtol=1e-15, atol=0)
        np.testing.assert_allclose(g.Lam, np.full(n, w), rtol=1e-15, atol=0)
        for _ in range(3):
            q = rng.uniform(-1.5, 1.5, n)
            M = model.mass_matrix(q)
            np.testing.assert_allclose(g.K(M), w * M, rtol=1e-15, atol=0)
            P, Q = spong_loop(M, g.K(M), g.Lam)
            np.testing.assert_allclose(P, 2 * w * np.eye(n), rtol=0, atol=1e-9 * w)
            np.testing.assert_allclose(Q, w * w * np.eye(n), rtol=0, atol=1e-9 * w * w)
        g0 = bandwidth_gains(model.mass_matrix(q0), 3.0, "mass-matrix-q0")
        K0 = g0.Kd
        assert g0.kd_mass == 0.0
        kap0 = scipy.linalg.eigh(K0, model.mass_matrix(q0), eigvals_only=True)
        np.testing.assert_allclose(kap0, np.full(n, w), rtol=1e-9, atol=0)
        far = scipy.linalg.eigh(K0, model.mass_matrix(q0 + 1.0), eigvals_only=True)
        assert far[-1] / far[0] > 1.5  # coupled rates spread away from q0


def test_gains_scale_with_the_mass_matrix(rng):
    M = _spd(rng, 5)
    for form in ("mass-matrix-q0", "effective-inertia"):
        g, g3 = bandwidth_gains(M, 2.0, form), bandwidth_gains(3.0 * M, 2.0, form)
        np.testing.assert_allclose(g3.Kd, 3.0 * g.Kd, rtol=1e-13, atol=0)
        np.testing.assert_array_equal(g3.Lam, g.Lam)
    np.testing.assert_allclose(
        effective_inertia(np.diag([2.0, 5.0])), [2.0, 5.0], rtol=0, atol=1e-15
    )


# ---------------------------------------------------------------- the sampled loop


def test_scalar_condition_is_exact():
    """One joint: stable iff dt (lambda + kappa) < 2."""
    for lam, kappa, dt in ((30.0, 45.0, 1e-3), (5.0, 2000.0, 1e-3), (100.0, 100.0, 1e-2)):
        s = stability_scale(np.array([[1.0]]), np.array([[kappa]]), np.array([lam]), dt)
        np.testing.assert_allclose(s, 2.0 / (dt * (lam + kappa)), rtol=1e-14, atol=0)
        P, Q = np.array([[lam + kappa]]), np.array([[kappa * lam]])
        assert (
            spectral_radius(P, Q, dt * s * (1 - 1e-6))
            < 1.0
            < spectral_radius(P, Q, dt * s * (1 + 1e-6))
        )


def test_closed_form_and_bisection_agree(rng):
    """Lambda = lambda I (closed form) against the general bisection on the spectral radius,
    and a non-uniform Lambda sits on the boundary of its spectral radius."""
    for n in (2, 4, 7):
        M, K = _spd(rng, n), np.diag(rng.uniform(1.0, 50.0, n))
        lam = np.full(n, 20.0)
        s = stability_scale(M, K, lam, 1e-3)
        s_bis = stability_scale(M, K, lam * (1 + 1e-13 * np.arange(n)), 1e-3)
        np.testing.assert_allclose(s_bis, s, rtol=1e-8, atol=0)
        lam = rng.uniform(5.0, 40.0, n)
        s = stability_scale(M, K, lam, 1e-3)
        P, Q = spong_loop(M, K, lam)
        assert spectral_radius(P, Q, 1e-3 * s * (1 - 1e-7)) < 1.0
        assert spectral_radius(P, Q, 1e-3 * s * (1 + 1e-6)) >= 1.0


def _loop_config(model, Kd, Lam, dt, traj, t_end):
    """A run with the exact model (no payload, no robust term) starting 0.01 rad off."""
    return RunConfig(
        model=model,
        theta_true=model.theta,
        theta0=model.theta,
        traj=traj,
        t_end=t_end,
        dt=dt,
        substeps=max(1, int(round(dt / 1e-3))),
        q0=traj(0.0)[0] + 0.01,
        dq0=np.zeros(model.nv),
        Kd=Kd,
        Lam=Lam,
        L=0.0,
        rho0=0.0,
        dq_limit=1e3,
    )


@pytest.mark.parametrize("robot", ["arm3", "ur5"])
def test_refused_dt_diverges_and_accepted_dt_does_not(robot, arm3, ur5):
    """The check's boundary is the loop's: beyond s* = 1 the error grows (or the run
    diverges), inside it the error decays (the margin refuses both); at s* >= MARGIN the
    check passes. Held at a configuration with an elbow bent, 300 control periods."""
    model = arm3 if robot == "arm3" else ur5
    n = model.nv
    c = np.zeros(n)
    c[min(2, n - 1)] = 1.5
    traj = Sinusoids(c, np.zeros(n), np.ones(n), np.full(n, math.pi / 2))
    if robot == "arm3":
        Kd, Lam = np.full(n, 30.0), np.full(n, 30.0)  # the paper's gains
    else:
        g = bandwidth_gains(model.mass_matrix(c), 5.0, "effective-inertia")
        Kd, Lam = g.Kd, g.Lam
    base = sampled_loop(model, LoopGains(Kd, Lam), 1e-3, traj, 1.0)
    for factor, grows, passes in (
        (0.8, True, False),
        (1.05, False, False),
        (MARGIN * 1.01, False, True),
    ):
        dt = 1e-3 * base.scale / factor  # s* at this dt is `factor`
        loop = sampled_loop(model, LoopGains(Kd, Lam), dt, traj, 300 * dt)
        np.testing.assert_allclose(loop.scale, factor, rtol=1e-6, atol=0)
        assert loop.ok is passes
        res = run_c(_loop_config(model, Kd, Lam, dt, traj, 300 * dt))
        final = np.max(np.abs(res.error[-1]))
        if grows:
            assert res.status != 0 or final > 0.1, (factor, res.status, final)
        else:
            assert res.status == 0 and final < 1e-3, (factor, res.status, final)


def _scenario(tmp_path, name="s", **settings):
    data = {
        "model": "arm3",
        "trajectory": {"kind": "cos", "fraction": 0.2},
        "t_end": 2.0,
        "dt": 0.001,
        "bandwidth_hz": 5.0,
        "payload": {"mass_fraction": 0.2},
        "controllers": [{"name": "fixed", "L": 0.001}],
    }
    data.update(settings)
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


@pytest.mark.parametrize("form", ["mass-matrix", "mass-matrix-q0", "effective-inertia"])
def test_a_bandwidth_beyond_the_sampled_limit_is_capped(tmp_path, ur5, form):
    """Asked 300 Hz at 1 kHz: the gains are those of the limit (the check just met, one
    warning naming the cap); asked less, the bandwidth is as given."""
    path = _scenario(tmp_path, bandwidth_hz=300.0, kd_form=form)
    cfg = runs(load_scenario(str(path), model=str(ur5.folder)), ur5)[0].config
    g, loop = cfg.derived["gains"], cfg.derived["sampled_loop"]
    assert g["asked"] == 300.0 and g["bandwidth_hz"] < 300.0
    np.testing.assert_allclose(g["bandwidth_hz"], g["limit_hz"], rtol=1e-8, atol=0)
    np.testing.assert_allclose(loop["stability_scale"], MARGIN, rtol=1e-6, atol=0)
    assert loop["stability_scale"] >= MARGIN
    (warning,) = cfg.derived["warnings"]
    assert "bandwidth_hz 300 is beyond the sampled loop's limit" in warning
    assert f"capped at {g['bandwidth_hz']:.3g} Hz" in warning
    low = _scenario(tmp_path, "low", bandwidth_hz=0.5 * g["limit_hz"], kd_form=form)
    cfg = runs(load_scenario(str(low), model=str(ur5.folder)), ur5)[0].config
    assert cfg.derived["gains"]["bandwidth_hz"] == 0.5 * g["limit_hz"]
    assert cfg.derived["warnings"] == []


def test_derived_bandwidth_leaves_a_third_of_the_sampled_room(tmp_path, ur5, panda):
    for model in (ur5, panda):
        path = _scenario(tmp_path, bandwidth_hz="derived")
        cfg = runs(load_scenario(str(path), model=str(model.folder)), model)[0].config
        g, loop = cfg.derived["gains"], cfg.derived["sampled_loop"]
        np.testing.assert_allclose(g["bandwidth_hz"], g["limit_hz"] / 1.5, rtol=1e-12, atol=0)
        np.testing.assert_allclose(loop["stability_scale"], 1.5 * MARGIN, rtol=1e-6, atol=0)
        # K_D = w M0(q): kappa = w at every sample, so the limit is dt (w + w) = 2 / MARGIN
        w = 2 * math.pi * g["bandwidth_hz"]
        np.testing.assert_allclose(loop["kappa_max"], w, rtol=1e-9, atol=0)
        f_lim = 1.0 / (MARGIN * 2 * math.pi * 1e-3)
        np.testing.assert_allclose(g["limit_hz"], f_lim, rtol=1e-9, atol=0)


def test_no_bandwidth_within_the_rules_is_refused_with_a_dt_that_works(tmp_path, ur5):
    """At dt = 0.2 s the loop would need a bandwidth below 10x the reference's 1 rad/s:
    refused before the run, in one line naming the joint, the limit and a dt; that dt
    (never below 1e-6 s) runs."""
    path = _scenario(tmp_path, bandwidth_hz="derived", dt=0.2, t_end=4.0)
    with pytest.raises(ScenarioError) as info:
        runs(load_scenario(str(path), model=str(ur5.folder)), ur5)
    msg = str(info.value)
    assert msg.startswith(f"{path}: dt: no bandwidth within the rules") and "\n" not in msg
    assert "every joint alike (K_D = w_b M0(q)" in msg and "limits it to " in msg
    dt_ok = float(msg.split("shorten dt to ")[1].split()[0])
    assert 1e-6 <= dt_ok < 0.2
    pd = [{"name": "pd-gravity"}]  # the sliding loop alone: the robust layer is the file's
    ok = _scenario(
        tmp_path, "ok", bandwidth_hz="derived", dt=0.99 * dt_ok, t_end=4.0, controllers=pd
    )
    spec = runs(load_scenario(str(ok), model=str(ur5.folder)), ur5)[0]
    assert spec.config.derived["sampled_loop"]["stability_scale"] >= MARGIN
    assert run_c(spec.config).status == 0
    diag = _scenario(
        tmp_path, "d", bandwidth_hz="derived", dt=0.2, t_end=4.0, kd_form="effective-inertia"
    )
    with pytest.raises(ScenarioError, match=r"the fastest mode, mostly joint '[a-z_0-9]+', limits"):
        runs(load_scenario(str(diag), model=str(ur5.folder)), ur5)


def test_given_gains_too_stiff_are_still_refused_with_the_fix(tmp_path, ur5):
    path = _scenario(tmp_path, bandwidth_hz=None, Kd=300.0, Lambda=300.0)
    data = json.loads(path.read_text())
    del data["bandwidth_hz"]
    path.write_text(json.dumps(data))
    with pytest.raises(ScenarioError) as info:
        runs(load_scenario(str(path), model=str(ur5.folder)), ur5)
    msg = str(info.value)
    assert msg.startswith(f"{path}: Kd: the sampled loop is unstable") and "\n" not in msg
    factor = float(msg.split("scale Kd and Lambda by ")[1].split()[0])
    fix_dt = float(msg.split(" or dt to ")[1].split()[0])
    for patch in (
        {"Kd": 300.0 * 0.99 * factor, "Lambda": 300.0 * 0.99 * factor},
        {"dt": 0.99 * fix_dt},
    ):
        ok = json.loads(path.read_text())
        ok.update(patch)
        okp = tmp_path / "ok.json"
        okp.write_text(json.dumps(ok))
        spec = runs(load_scenario(str(okp), model=str(ur5.folder)), ur5)[0]
        assert spec.config.derived["sampled_loop"]["stability_scale"] >= MARGIN


@pytest.mark.parametrize(
    "file_name",
    ["kinova.urdf", "z1.urdf", "ur10_robot.urdf", "double_pendulum_continuous.urdf", "iiwa.urdf"],
)
def test_robots_that_diverged_with_the_paper_settings(tmp_path, file_name):
    """Kd = Lambda = 30 at 1 kHz is refused before the run with the sampled-loop message;
    the gains derived from a 5 Hz bandwidth pass the check and run 2 s without diverging."""
    model = example_robot_model(file_name)
    paper = _scenario(tmp_path, "paper", Kd=30.0, Lambda=30.0, bandwidth_hz=None)
    data = json.loads(paper.read_text())
    del data["bandwidth_hz"]
    paper.write_text(json.dumps(data))
    with pytest.raises(
        ScenarioError,
        match=r": Kd: the sampled loop is unstable .* scale Kd "
        r"and Lambda by [0-9.e-]+ .* or dt to ",
    ):
        runs(load_scenario(str(paper), model=str(model.folder)), model)
    ok = _scenario(tmp_path, "derived", payload={})
    spec = runs(load_scenario(str(ok), model=str(model.folder)), model)[0]
    assert spec.config.derived["sampled_loop"]["stability_scale"] >= MARGIN
    res = run_c(spec.config)
    assert res.status == 0 and np.max(np.abs(res.error)) < 0.05


# ---------------------------------------------------------------- references from limits


def _rooms(model):
    return [JointRoom.from_manifest(j) for j in model.manifest.joints]


def test_references_respect_every_limit_at_every_sample(ur5, panda, rng):
    kinova = example_robot_model("kinova.urdf")  # continuous joints, velocity limits of 0.63 rad/s
    t = np.linspace(0.0, 20.0, 4001)
    for model in (ur5, panda, kinova):
        joints = _rooms(model)
        for _ in range(10):
            frac, vfrac = rng.uniform(0.05, 1.0), rng.uniform(0.05, 1.0)
            mid = np.array([j.middle for j in joints])
            room = np.array([j.room(j.middle) for j in joints])
            offset = mid + rng.uniform(-0.5, 0.5, len(joints)) * room
            for off in (None, offset):
                traj = reference_from_limits(
                    joints, rng.choice(["cos", "sin"]), frac, rng.uniform(0.5, 3.0), vfrac, off
                )
                qd, dqd, _ = traj.sample(t)
                for i, j in enumerate(joints):
                    if j.lower is not None:
                        assert np.all(qd[:, i] >= j.lower - 1e-12), (model, j.name)
                        assert np.all(qd[:, i] <= j.upper + 1e-12), (model, j.name)
                    else:  # continuous: within fraction * pi of its centre
                        assert np.all(np.abs(qd[:, i] - traj.c[i]) <= frac * math.pi + 1e-12)
                    if j.velocity is not None:
                        assert np.all(np.abs(dqd[:, i]) <= vfrac * j.velocity * (1 + 1e-12))


def test_held_joints_stay_and_the_start_matches_the_state(tmp_path, panda):
    fingers = ["panda_finger_joint1", "panda_finger_joint2"]
    for kind, initial in (("cos", "on-trajectory"), ("sin", "matched")):
        path = _scenario(
            tmp_path,
            trajectory={"kind": kind, "fraction": 0.3, "hold": fingers},
            initial=initial,
            bandwidth_hz=2.0,
        )
        sc = load_scenario(str(path), model=str(panda.folder))
        d = design(sc.path, sc.settings, panda)
        qd, dqd, _ = d.traj(0.0)
        np.testing.assert_array_equal(d.q0, qd)
        np.testing.assert_allclose(d.dq0, dqd, rtol=0, atol=1e-15)  # cos(pi/2) = 6e-17
        np.testing.assert_array_equal(d.traj.A[7:], [0.0, 0.0])
        np.testing.assert_allclose(d.traj.c[7:], [0.02, 0.02], rtol=0, atol=1e-15)
        assert np.all(d.traj.A[:7] > 0.0)
    bad = _scenario(tmp_path, trajectory={"kind": "cos", "fraction": 0.3, "hold": ["nope"]})
    with pytest.raises(ScenarioError, match=r"trajectory.hold\[0\]: 'nope' is no joint"):
        runs(load_scenario(str(bad), model=str(panda.folder)), panda)
    out = _scenario(tmp_path, trajectory={"kind": "cos", "fraction": 0.3, "offset": 5.0})
    with pytest.raises(ScenarioError, match="trajectory.offset: joint 'panda_joint1'"):
        runs(load_scenario(str(out), model=str(panda.folder)), panda)


# ---------------------------------------------------------------- the payload


def _pinocchio_gravity(urdf_text: str, tmp_path, qs):
    import pinocchio as pin

    path = tmp_path / "edited.urdf"
    path.write_text(urdf_text, encoding="utf-8")
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    return np.array([pin.computeGeneralizedGravity(model, data, q).copy() for q in qs])


def _with_payload(urdf: str, link: str, mass: float, xyz, rpy, inertia) -> str:
    ixx, ixy, ixz, iyy, iyz, izz = inertia
    extra = (
        f'<link name="payload"><inertial><origin xyz="0 0 0"/><mass value="{mass!r}"/>'
        f'<inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" '
        f'izz="{izz}"/></inertial></link><joint name="payload_joint" type="fixed">'
        f'<parent link="{link}"/><child link="payload"/>'
        f'<origin xyz="{" ".join(map(repr, xyz))}" rpy="{" ".join(map(repr, rpy))}"/>'
        "</joint></robot>"
    )
    return urdf.replace("</robot>", extra)


@pytest.mark.parametrize(
    ("robot", "link"), [("ur5", "tool0"), ("ur5", None), ("panda", "panda_hand"), ("panda", None)]
)
def test_payload_at_a_link_against_pinocchio(tmp_path, ur5, panda, rng, robot, link):
    """G of the model carrying the payload == Pinocchio's G of the URDF with a payload link
    fixed at that point (mass from mass_fraction, an inertia of its own)."""
    import pinocchio as pin

    model = ur5 if robot == "ur5" else panda
    urdf = (model.folder / "source.urdf").read_text(encoding="utf-8")
    robot_kg = sum(
        i.mass for i in pin.buildModelFromUrdf(str(model.folder / "source.urdf")).inertias[1:]
    )
    np.testing.assert_allclose(robot_mass(model), robot_kg, rtol=1e-12, atol=0)
    point = rng.uniform(-0.1, 0.1, 3).tolist()
    inertia = [0.01, 0.001, -0.002, 0.02, 0.0005, 0.015]
    pay = {"mass_fraction": 0.2, "point": point, "inertia": inertia}
    if link is not None:
        pay["link"] = link
    theta, rec = payload_theta("s.json", {"payload": pay}, model)
    carrier = link or model.manifest.joints[tool_body(model)].link
    assert rec["link"] == carrier
    assert rec["mass"] == pytest.approx(0.2 * robot_kg, rel=1e-12)
    edited = _with_payload(urdf, carrier, rec["mass"], point, [0.0, 0.0, 0.0], inertia)
    qs = rng.uniform(-1.0, 1.0, (5, model.nv))
    ref = _pinocchio_gravity(edited, tmp_path, qs)
    got = np.array([model.gravity(q, theta) for q in qs])
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-10 * np.abs(ref).max())
    assert not np.allclose(got, [model.gravity(q) for q in qs], rtol=0, atol=1e-3)


def test_tool_is_the_body_that_carries_every_leaf(ur5, panda, arm3):
    assert ur5.manifest.joints[tool_body(ur5)].link == "wrist_3_link"
    assert panda.manifest.joints[tool_body(panda)].link == "panda_link7"  # both fingers
    assert tool_body(arm3) == arm3.nv - 1


def test_rho_bounds_the_parameter_error(tmp_path, ur5, rng):
    """rho >= ||theta_true - theta0|| with theta_true from derive of the URDF edited to carry
    the payload (derive merges the fixed payload link itself), standard and base."""
    from armdyn.derive.pipeline import DeriveOptions, derive

    urdf = (ur5.folder / "source.urdf").read_text(encoding="utf-8")
    point, inertia = [0.01, 0.02, 0.05], [0.004, 0.0, 0.0, 0.004, 0.0, 0.002]
    mass = 0.2 * robot_mass(ur5)
    edited = tmp_path / "ur5_payload.urdf"
    edited.write_text(_with_payload(urdf, "tool0", mass, point, [0, 0, 0], inertia))
    plain = tmp_path / "ur5.urdf"
    plain.write_text(urdf)
    for params in ("standard", "base"):
        opts = DeriveOptions(params=params)
        m0 = load(derive(plain, out=tmp_path / f"plain-{params}", options=opts).folder)
        m1 = load(derive(edited, out=tmp_path / f"edited-{params}", options=opts).folder)
        true_error = np.linalg.norm(m1.theta - m0.theta)
        path = _scenario(
            tmp_path,
            payload={"mass": mass, "link": "tool0", "point": point, "inertia": inertia},
            rho0="bound",
        )
        sc = load_scenario(str(path), model=str(m0.folder))
        d = design(sc.path, sc.settings, m0)
        theta, rho0, _, _, rec = loaded(sc.path, sc.settings, m0, d)
        assert rec["rho"] >= true_error - 1e-12 * true_error and rho0 == rec["rho"]
        np.testing.assert_allclose(theta, m1.theta, rtol=0, atol=1e-12)


def test_derived_eps_min_puts_the_layer_at_its_sampled_limit(tmp_path, ur5):
    """eps_min = MARGIN rho^2 / gamma_max, and gamma_max is where s* reaches 1."""
    from armdyn.sim.tuning import layer_gain_limit, trajectory_samples

    path = _scenario(tmp_path, eps_min="derived", eps0=1.0)
    sc = load_scenario(str(path), model=str(ur5.folder))
    spec = runs(sc, ur5)[0]
    rec, cfg = spec.config.derived, spec.config
    g = rec["layer_gain_max"]
    np.testing.assert_allclose(cfg.eps_min, MARGIN * rec["rho"] ** 2 / g, rtol=1e-12, atol=0)
    assert cfg.eps0 == cfg.eps_min  # raised to the floor
    assert g == layer_gain_limit(ur5, cfg.gains, cfg.dt, cfg.traj, cfg.t_end)
    worst = math.inf
    for t in trajectory_samples(cfg.traj, cfg.t_end, 32):
        qd, dqd, ddqd = cfg.traj(float(t))
        Y = ur5.regressor(qd, dqd, dqd, ddqd)
        M = ur5.mass_matrix(qd)
        K = cfg.kd_matrix() + cfg.kd_mass * M  # K_D(q) = w M0(q)
        worst = min(worst, stability_scale(M, K + g * (Y @ Y.T), cfg.Lam, cfg.dt))
    np.testing.assert_allclose(worst, 1.0, rtol=1e-5, atol=0)


# ---------------------------------------------------------------- the command line


def test_simulate_a_urdf_with_derived_settings(tmp_path, capsys):
    """`armdyn simulate --model URDF --scenario FILE --out TMP` on UR5: the URDF's folder is
    left alone, the derived settings are printed and in every metrics entry."""
    urdf = example_robot_urdf("ur5_robot.urdf")
    if urdf is None:
        pytest.skip("example-robot-data has no ur5_robot.urdf")
    before = sorted(p.name for p in urdf.parent.iterdir())
    path = _scenario(tmp_path, "mine", t_end=1.0, bandwidth_hz=4.0)
    data = json.loads(path.read_text())
    del data["model"]
    path.write_text(json.dumps(data))
    out = tmp_path / "out"
    code = main(
        [
            "simulate",
            "--model",
            str(urdf),
            "--scenario",
            str(path),
            "--out",
            str(out),
            "--no-figures",
            "--jobs",
            "1",
        ]
    )
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert sorted(p.name for p in urdf.parent.iterdir()) == before
    assert "mine: bandwidth 4 Hz" in printed and "payload 3.4 kg at wrist_3_link" in printed
    doc = json.loads((out / "metrics.json").read_text())
    (entry,) = doc["runs"]
    assert entry["status"] == "finished" and entry["derived"]["robot"] == "ur5"
    assert entry["derived"]["gains"]["source"] == "bandwidth_hz"
    assert len(entry["rms_tail"]) == 6


def test_model_option_errors_are_one_line(tmp_path, capsys):
    path = _scenario(tmp_path)
    out = tmp_path / "out"
    for model, match in (
        (str(tmp_path / "none.urdf"), "no URDF file at"),
        ("example-robot-data:nope.urdf", "has no such URDF"),
        (str(tmp_path), "no generated folder at"),
    ):
        code = main(["simulate", "--model", model, "--scenario", str(path), "--out", str(out)])
        err = capsys.readouterr().err.strip()
        assert code == 2 and "\n" not in err and match in err, err
        assert err.startswith("armdyn simulate: error: --model: value: ")
        assert not out.exists()


@pytest.mark.parametrize("scenario", ["paper", "paper-sin", "sweep-L", "all"])
def test_the_papers_scenarios_on_another_robot_name_the_arms(tmp_path, capsys, ur5, scenario):
    """One line: the paper's arm only, the vector that shows it, and the scenario to use."""
    out = tmp_path / "out"
    code = main(["simulate", "--model", str(ur5.folder), "--scenario", scenario, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert "is the paper's 3-joint arm only (Kd has 3 entries, ur5 has 6 joints)" in err
    assert "use --scenario arms" in err
    assert not out.exists()


def test_locked_joints_leave_the_model(tmp_path, panda, rng):
    """lock: the fingers become fixed at q = 0; G of the 7-joint arm equals Pinocchio's
    with the fingers held at 0 (their weight acts on the arm)."""
    import pinocchio as pin

    fingers = ["panda_finger_joint1", "panda_finger_joint2"]
    path = _scenario(tmp_path, lock=fingers, bandwidth_hz=2.0)
    sc = load_scenario(str(path), model=str(panda.folder))
    arm = load(sc.settings["model"])
    assert arm.nv == 7 and arm.joint_names == panda.joint_names[:7]
    full = pin.buildModelFromUrdf(str(panda.folder / "source.urdf"))
    data = full.createData()
    for q in rng.uniform(-1.0, 1.0, (4, 7)):
        ref = pin.computeGeneralizedGravity(full, data, np.concatenate([q, [0.0, 0.0]]))
        np.testing.assert_allclose(arm.gravity(q), ref[:7], rtol=0, atol=1e-10)
    spec = runs(sc, arm)[0]
    assert spec.config.derived["payload"]["link"] == "panda_link7"
    bad = _scenario(tmp_path, "bad", lock=["panda_joint9"])
    with pytest.raises(ScenarioError, match=r"lock\[0\]: 'panda_joint9' is no movable joint"):
        load_scenario(str(bad), model=str(panda.folder))


@pytest.mark.parametrize("seed", range(5))
def test_layer_room_keeps_the_margin_at_the_guarded_gain(seed):
    """The layer guard's bound (Weyl): with γ = room / ‖L0⁻¹ Y‖_F², K_D + γ Y Yᵀ keeps
    s* ≥ the margin, by stability_scale's generalized eigenvalues (another route than the
    bound); and the gain is not wasted: 1.5 γ loses it, for a Y of rank one."""
    from armdyn.sim.tuning import MARGIN, SampledLoop, layer_room, stability_scale

    rng = np.random.default_rng(seed)
    n, dt, lam = 5, 1e-3, 40.0
    A = rng.standard_normal((n, n))
    M = A @ A.T + 0.05 * np.eye(n)
    Kd = rng.uniform(1.0, 20.0, n)
    kappa = scipy.linalg.eigh(np.diag(Kd), M, eigvals_only=True)
    loop = SampledLoop(
        dt,
        stability_scale(M, np.diag(Kd), np.full(n, lam), dt),
        0.0,
        (float(kappa[0]), float(kappa[-1])),
    )
    room = layer_room(loop, np.full(n, lam))
    assert room > 0
    for Y in (rng.standard_normal((n, 12)), np.outer(rng.standard_normal(n), np.ones(3))):
        L0 = np.linalg.cholesky(M)
        gamma = room / float(np.sum(np.linalg.solve(L0, Y) ** 2))
        s = stability_scale(M, np.diag(Kd) + gamma * Y @ Y.T, np.full(n, lam), dt)
        assert s >= MARGIN * (1 - 1e-9)
    # rank one: ‖·‖_F = ‖·‖₂, so κ(K_D + 1.5 γ Y Yᵀ) ≥ 1.5 room > room + κ_K, the most the
    # margin allows, whenever κ_K < room / 2
    assert kappa[-1] < 0.5 * room
    s_over = stability_scale(M, np.diag(Kd) + 1.5 * gamma * Y @ Y.T, np.full(n, lam), dt)
    assert s_over < MARGIN
