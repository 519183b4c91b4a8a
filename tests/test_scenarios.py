"""Scenario files: strict validation, the paper's scenarios converge, the L sweep fails at
both ends."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armdyn.sim.errors import ScenarioError
from armdyn.sim.metrics import run_metrics
from armdyn.sim.scenario import (
    ANY_ARM,
    ARMS,
    PAPER,
    SWEEPS,
    available,
    load_scenario,
    resolve,
    runs,
)
from armdyn.sim.study import simulate


def test_packaged_scenarios_load():
    assert set(available()) == {*PAPER, *SWEEPS, *ARMS, ANY_ARM}  # arms: tests/test_arms.py
    for name in (*PAPER, *SWEEPS):
        sc = load_scenario(name)
        assert sc.settings["Kd"] == [30.0, 30.0, 30.0] and sc.settings["Lambda"] == [30.0] * 3
    assert resolve("paper") == list(PAPER)
    assert resolve("all") == [*PAPER, *SWEEPS]


def test_paper_runs_differ_only_in_the_law(arm3):
    for name in PAPER:
        fixed, fuzzy = runs(load_scenario(name), arm3)
        assert (fixed.controller, fuzzy.controller) == ("fixed", "fuzzy")
        a, b = fixed.config, fuzzy.config
        for key in ("t_end", "dt", "eps0", "eps_k", "eps_min", "rho0", "substeps", "integrator"):
            assert getattr(a, key) == getattr(b, key)
        for key in ("theta_true", "theta0", "Kd", "Lam", "q0", "dq0"):
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key))


@pytest.mark.parametrize("name", PAPER)
def test_paper_scenarios_converge(arm3, name):
    """Both laws reach rms_tail <= 1e-3 rad on every joint (the issue's bar)."""
    for spec in runs(load_scenario(name), arm3):
        res, div = simulate(spec, in_sweep=False)
        assert div is None
        m = run_metrics(spec, res)
        assert max(m["rms_tail"]) <= 1e-3, (spec.stem, m["rms_tail"])


def test_sweep_L_fails_when_too_small_and_too_large(arm3):
    sc = load_scenario("sweep-L")
    entries = {}
    for spec in runs(sc, arm3):
        if spec.controller == "fixed" and spec.L in (0.01, 1.0, 30.0):
            res, div = simulate(spec, in_sweep=True)
            entries[spec.L] = run_metrics(spec, res, div)
    assert max(entries[0.01]["rms_tail"]) > 1e-2  # slow adaptation
    assert max(entries[1.0]["rms_tail"]) <= 1e-3
    assert entries[30.0]["diverged_at"] is not None  # the sampled loop goes unstable


BAD = [
    ({"bogus": 1}, "bogus"),
    ({"dt": 0}, "dt"),
    ({"dt": -1e-3}, "dt"),
    ({"t_end": float("inf")}, "t_end"),
    ({"Kd": [30, 30, float("nan")]}, "Kd[2]"),
    ({"Kd": [30, 30, 0]}, "Kd[2]"),
    ({"Lambda": -30}, "Lambda"),
    ({"eps0": 0}, "eps0"),
    ({"substeps": 0}, "substeps"),
    ({"integrator": "rk45"}, "integrator"),
    ({"controllers": [{"name": "pid", "L": 1}]}, "controllers[0].name"),
    ({"controllers": [{"name": "fixed", "L": -1}]}, "controllers[0].L"),
    ({"controllers": [{"name": "fixed"}]}, "controllers[0].L"),
    ({"controllers": [{"name": "fuzzy", "fuzzy": {"e_max": 0}}]}, "controllers[0].fuzzy"),
    ({"controllers": [{"name": "fuzzy", "fuzzy": {"gain": 2}}]}, "controllers[0].fuzzy.gain"),
    ({"trajectory": {"kind": "square", "amplitude": 0.1}}, "trajectory.kind"),
    ({"payload": {"mass": -1}}, "payload.mass"),
    ({"sweep": {"key": "Kd", "values": [1]}}, "sweep.key"),
    ({"sweep": {"key": "L", "values": [0.1, 0]}}, "sweep.values[1]"),
    ({"extends": "nope"}, "extends"),
    # settings derived from the robot (sim.derived); None deletes the key
    ({"bandwidth_hz": 5.0}, "Kd"),  # both ways of giving gains in one file
    ({"Kd": None, "Lambda": None, "bandwidth_hz": 0.0}, "bandwidth_hz"),
    ({"Kd": None}, "Kd"),
    ({"Lambda": None}, "Lambda"),
    ({"trajectory": {"kind": "cos", "fraction": 1.5}}, "trajectory.fraction"),
    ({"trajectory": {"kind": "cos", "fraction": 0}}, "trajectory.fraction"),
    ({"trajectory": {"kind": "cos", "fraction": 0.3, "amplitude": 0.1}}, "trajectory.amplitude"),
    (
        {"trajectory": {"kind": "cos", "fraction": 0.3, "velocity_fraction": 2}},
        "trajectory.velocity_fraction",
    ),
    ({"trajectory": {"kind": "cos", "fraction": 0.3, "hold": "joint1"}}, "trajectory.hold"),
    ({"trajectory": {"kind": "cos", "amplitude": 0.1, "hold": ["joint1"]}}, "trajectory.hold"),
    ({"trajectory": {"kind": "cos", "amplitude": 0.1, "offset": "middle"}}, "trajectory.offset"),
    ({"payload": {"mass": 1.0, "mass_fraction": 0.2}}, "payload.mass_fraction"),
    ({"payload": {"mass_fraction": -0.2}}, "payload.mass_fraction"),
    ({"payload": {"link": 3}}, "payload.link"),
    ({"payload": {"inertia": [1, 0, 0, 1, 0, 3]}}, "payload.inertia"),  # triangle inequality
    ({"payload": {"inertia": [1, 2, 0, 1, 0, 1]}}, "payload.inertia"),  # not PSD
    ({"payload": {"inertia": [1, 0, 0]}}, "payload.inertia"),
    ({"rho0": "guess"}, "rho0"),
    ({"eps_min": "auto"}, "eps_min"),
    ({"initial": "moving"}, "initial"),
    ({"lock": "panda_finger_joint1"}, "lock"),
    ({"layer_guard": "yes"}, "layer_guard"),
]


@pytest.mark.parametrize(("patch", "key"), BAD, ids=[k for _, k in BAD])
def test_bad_scenario_is_one_clear_error(tmp_path, patch, key):
    data = json.loads(json.dumps(load_scenario("paper-cos").settings))
    data.update(patch)
    data = {k: v for k, v in data.items() if v is not None}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ScenarioError) as info:
        load_scenario(str(path))
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: {key}:"), msg


def test_paper_runs_are_built_as_before(arm3):
    """The paper's scenarios give every setting: their runs are the arrays the simulator
    built before settings were derived (payload at link2's [1, 0, 0], the gains of the
    file), so their results are unchanged bit for bit; the sampled loop passes with room."""
    from armdyn.sim.plant import loaded_theta

    for name in (*PAPER, *SWEEPS):
        sc = load_scenario(name)
        s = sc.settings
        for spec in runs(sc, arm3):
            cfg = spec.config
            mass = spec.sweep_value if spec.sweep_key == "payload" else s["payload"]["mass"]
            np.testing.assert_array_equal(cfg.theta_true, loaded_theta(arm3, mass, (1, 0, 0)))
            np.testing.assert_array_equal(cfg.Kd, np.full(3, 30.0))
            np.testing.assert_array_equal(cfg.Lam, np.full(3, 30.0))
            amp = s["trajectory"]["amplitude"]
            phase = np.pi / 2 if s["trajectory"]["kind"] == "cos" else 0.0
            np.testing.assert_array_equal(cfg.traj.A, np.full(3, amp))
            np.testing.assert_array_equal(cfg.traj.phi, np.full(3, phase))
            np.testing.assert_array_equal(cfg.traj.c, np.zeros(3))
            np.testing.assert_array_equal(cfg.q0, cfg.traj(0.0)[0])
            np.testing.assert_array_equal(cfg.dq0, np.zeros(3))
            assert (cfg.rho0, cfg.eps0, cfg.eps_k) == (0.0, 10.0, 1.0)
            assert cfg.eps_min == (spec.sweep_value if spec.sweep_key == "eps_min" else 3.0)
            loop = cfg.derived["sampled_loop"]
            assert cfg.derived["gains"]["source"] == "given" and loop["stability_scale"] > 20


def test_gains_of_a_parent_give_way_to_a_bandwidth(tmp_path, arm3):
    """A file extending the paper with bandwidth_hz drops the inherited Kd and Lambda."""
    path = tmp_path / "bw.json"
    path.write_text(json.dumps({"extends": "paper-cos", "bandwidth_hz": 2.0}))
    sc = load_scenario(str(path))
    assert "Kd" not in sc.settings and "Lambda" not in sc.settings
    cfg = runs(sc, arm3)[0].config
    np.testing.assert_allclose(cfg.Lam, np.full(3, 4 * np.pi), rtol=1e-15, atol=0)
    back = tmp_path / "back.json"
    back.write_text(json.dumps({"extends": str(path), "Kd": 30.0, "Lambda": 30.0}))
    assert "bandwidth_hz" not in load_scenario(str(back)).settings


def test_payload_sweep_replaces_a_mass_fraction(tmp_path, arm3):
    path = tmp_path / "frac.json"
    path.write_text(
        json.dumps(
            {
                "extends": "paper-sin",
                "sweep": {"key": "payload", "values": [0.0, 2.5]},
                "payload": {"mass_fraction": 0.1, "point": [1.0, 0.0, 0.0]},
            }
        )
    )
    masses = [s.config.derived["payload"]["mass"] for s in runs(load_scenario(str(path)), arm3)]
    assert masses == [0.0, 2.5] * 2


def test_unknown_name_and_broken_json(tmp_path):
    with pytest.raises(ScenarioError, match="unknown scenario"):
        resolve("paper-tan")
    path = tmp_path / "broken.json"
    path.write_text("{")
    with pytest.raises(ScenarioError, match="not valid JSON"):
        load_scenario(str(path))


# ---------------------------------------------------------------- a 1-joint model

PENDULUM = """<?xml version="1.0"?>
<robot name="pend1">
  <link name="world"/>
  <joint name="joint1" type="revolute">
    <parent link="world"/>
    <child link="rod"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14" upper="3.14" effort="500" velocity="5"/>
  </joint>
  <link name="rod">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.17" iyz="0" izz="0.17"/>
    </inertial>
  </link>
</robot>
"""


@pytest.fixture(scope="module")
def pend1(tmp_path_factory):
    """A generated 1-joint pendulum."""
    from armdyn.derive.loader import load
    from armdyn.derive.pipeline import derive

    folder = tmp_path_factory.mktemp("pend1")
    urdf = folder / "pend1.urdf"
    urdf.write_text(PENDULUM)
    return load(derive(str(urdf), out=folder / "gen").folder)


def _one_joint_scenario(tmp_path, **patch):
    data = json.loads(json.dumps(load_scenario("paper-sin").settings))
    data.pop("description")
    data["payload"].pop("link")  # arm3's link2: the pendulum carries it at its tool, rod
    data.update(
        {
            "Kd": [30.0],
            "Lambda": [30.0],
            "t_end": 0.2,
            "trajectory": {"kind": "sin", "amplitude": [0.5], "omega": 1.0},
        }
    )
    data.update(patch)
    path = tmp_path / "one.json"
    path.write_text(json.dumps(data))
    return load_scenario(str(path)), path


def test_one_joint_model_runs_and_plots(tmp_path, pend1):
    from armdyn.sim.plots import scenario_figures

    sc, _ = _one_joint_scenario(tmp_path)
    results = []
    for spec in runs(sc, pend1):
        assert spec.config.n == 1
        res, div = simulate(spec, in_sweep=False)
        assert div is None and res.q.shape == (201, 1)
        results.append((spec, res, run_metrics(spec, res)))
    figs = scenario_figures(sc, results)
    assert sorted(figs) == [f"fig-one-{k}.png" for k in ("adaptation", "errors", "torques")]
    sweep, _ = _one_joint_scenario(
        tmp_path, sweep={"key": "L", "values": [0.5, 1.0]}, Kd=30.0, Lambda=30.0
    )  # scalar gains, 1-entry amplitude
    results = [(s, *simulate(s, in_sweep=True)[:1]) for s in runs(sweep, pend1)]
    results = [(s, r, run_metrics(s, r)) for s, r in results]
    assert list(scenario_figures(sweep, results)) == ["fig-one.png"]


@pytest.mark.parametrize(
    "key",
    [
        "Kd",
        "Lambda",
        "tau_max",
        "trajectory.amplitude",
        "trajectory.offset",
        "initial.q",
        "initial.dq",
    ],
)
def test_vector_length_is_checked_against_the_model(tmp_path, pend1, arm3, key):
    """A 3-entry vector on the 1-joint model, a 1-entry one on arm3: one clear error."""
    for model, n_bad in ((pend1, 3), (arm3, 1)):
        sc, path = _one_joint_scenario(tmp_path)
        data = json.loads(json.dumps(sc.settings))
        if model is arm3:
            data.update(
                {"Kd": 30.0, "Lambda": 30.0, "trajectory": {"kind": "sin", "amplitude": 0.5}}
            )
        vec = [0.5] * n_bad
        if key == "tau_max":
            data["tau_max"] = vec
        elif key.startswith("initial."):
            data["initial"] = {key.split(".")[1]: vec}
        elif key.startswith("trajectory."):
            data["trajectory"][key.split(".")[1]] = vec
        else:
            data[key] = vec
        path.write_text(json.dumps(data))
        with pytest.raises(ScenarioError) as info:
            runs(load_scenario(str(path)), model)
        msg = str(info.value)
        assert msg.startswith(f"{path}: {key}:") and f"has {model.nv} joints" in msg, msg


def test_sweep_L_fuzzy_reference_is_a_sweep_run(arm3):
    specs = runs(load_scenario("sweep-L"), arm3)
    ref = [s for s in specs if s.controller == "fuzzy"]
    assert len(ref) == 1 and ref[0].sweep_key == "L" and ref[0].sweep_value is None
    assert ref[0].stem == "sweep-L__fuzzy" and ref[0].L is None
    m = run_metrics(ref[0], simulate(ref[0], in_sweep=True)[0])
    assert m["sweep"] == {"key": "L", "value": None}


def test_eps_min_default_is_one_constant(tmp_path, arm3):
    from armdyn.sim.config import EPS_MIN, RunConfig

    data = json.loads(json.dumps(load_scenario("paper-cos").settings))
    del data["eps_min"]
    path = tmp_path / "noeps.json"
    path.write_text(json.dumps(data))
    spec = runs(load_scenario(str(path)), arm3)[0]
    assert spec.config.eps_min == EPS_MIN == RunConfig.__dataclass_fields__["eps_min"].default


def test_integrator_key_reaches_the_run(tmp_path, arm3):
    data = json.loads(json.dumps(load_scenario("paper-cos").settings))
    data["integrator"] = "semi-implicit-euler"
    path = tmp_path / "euler.json"
    path.write_text(json.dumps(data))
    assert {spec.config.integrator for spec in runs(load_scenario(str(path)), arm3)} == {
        "semi-implicit-euler"
    }
    assert {spec.config.integrator for spec in runs(load_scenario("paper-cos"), arm3)} == {"rk4"}
