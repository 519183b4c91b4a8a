"""The `arms` scenario set and the robot-aware `any-arm` scenario it is made of: every law
on an arm with a payload of 20 % of the robot's mass at the chain's tip, every setting
derived from the robot (issue 9's bars on real arms, issue 23's on any arm).

Bars: no run diverges; Spong's law with fixed and fuzzy L and Slotine-Li reach rms_tail
<= 1e-3 rad on every joint; computed torque and PD + gravity (nominal theta) run beside them
and finish; the settings derived from the robot are in every metrics entry.
"""

from __future__ import annotations

import json
import math

import pytest

from armdyn.sim.law_names import CONTROLLER_NAMES
from armdyn.sim.metrics import run_metrics
from armdyn.sim.models import example_robot_urdf
from armdyn.sim.scenario import ANY_ARM, ARMS, load_scenario, resolve, runs
from armdyn.sim.study import simulate

ADAPTIVE = ("fixed", "fuzzy", "slotine-li")
BAR = 1e-3
"""rad, rms_tail on every joint (the paper's bar, issue 9)."""
URDFS = {
    "arms-ur5": "ur5_robot.urdf",
    "arms-panda": "panda.urdf",
    "arms-kinova": "kinova.urdf",
    "arms-z1": "z1.urdf",
}
OTHER_ARMS = (
    "xarm7.urdf",
    "so101.urdf",
    "ur10_robot.urdf",
    "ur3_robot.urdf",
    "talos_left_arm.urdf",
    "double_pendulum.urdf",
    "finger_edu.urdf",
)
"""example-robot-data arms no packaged scenario names: any-arm through ``--model``."""
DERIVED = {"Kd", "Lambda", "trajectory", "payload.mass", "payload.link", "eps_min", "rho0", "gamma"}


def _entries(name: str, model: str | None = None) -> list[dict]:
    """The metrics entries of one scenario (on ``model`` if given), run in this process."""
    file_name = URDFS.get(name) if model is None else model.split(":")[1]
    if file_name is not None and example_robot_urdf(file_name) is None:
        pytest.skip(f"example-robot-data has no {file_name}")
    out = []
    for spec in runs(load_scenario(name, model=model)):
        res, cause = simulate(spec, in_sweep=True)
        out.append(run_metrics(spec, res, cause))
    return out


def _check_bars(name: str, entries: list[dict]) -> None:
    assert [e["controller"] for e in entries] == list(CONTROLLER_NAMES), name
    for e in entries:
        assert e["status"] == "finished", (name, e["controller"], e["cause"])
        if e["controller"] in ADAPTIVE:
            worst = max(e["rms_tail"])
            assert worst <= BAR, (name, e["controller"], e["rms_tail"])
    rec = entries[0]["derived"]
    assert set(rec["derived"]) >= DERIVED
    p = rec["payload"]
    assert p["mass"] == pytest.approx(0.2 * p["robot_mass"], rel=0, abs=1e-12)
    assert rec["sampled_loop"]["stability_scale"] >= rec["sampled_loop"]["margin"]
    w = 2 * math.pi * rec["gains"]["bandwidth_hz"]
    assert rec["gains"]["kd_mass"] == pytest.approx(w, rel=1e-15, abs=0)  # K_D(q) = w M0(q)
    assert all(e["derived"] == rec for e in entries)  # everything else equal
    json.dumps(entries)  # JSON-ready


def test_arms_expands_to_the_four_robots_or_the_model():
    assert resolve("arms") == list(ARMS) == list(URDFS)
    assert resolve("arms", "my_arm.urdf") == [ANY_ARM] == resolve(None, "my_arm.urdf")
    assert resolve(None) == resolve("paper")
    assert not set(ARMS) & set(resolve("all"))  # the study stays the fast arm3 set
    base = load_scenario(ANY_ARM).settings
    for name in ARMS:
        s = load_scenario(name).settings
        assert {k: v for k, v in s.items() if k not in ("model", "description")} == {
            k: v for k, v in base.items() if k not in ("model", "description")
        }  # only the robot differs: nothing tuned by hand per arm
        assert s["payload"] == {"mass_fraction": 0.2, "link": "tip"}
        assert [c["name"] for c in s["controllers"]] == list(CONTROLLER_NAMES)


@pytest.mark.parametrize("name", ARMS)
def test_arms_meet_the_bars(name):
    """Each robot in about 1-2 s of CPU (10 s simulated at 4 kHz, five laws): quick enough
    for the quick subset, so a regression of any law or derived setting is caught there."""
    _check_bars(name, _entries(name))


@pytest.mark.slow
@pytest.mark.parametrize("file_name", OTHER_ARMS, ids=lambda f: f.removesuffix(".urdf"))
def test_any_arm_meets_the_bars_on_arms_it_was_not_written_for(file_name):
    _check_bars(file_name, _entries(ANY_ARM, f"example-robot-data:{file_name}"))


def test_a_known_bound_needs_the_layer_guard():
    """ρ̂(0) = ρ (`rho0: "bound"`) on Panda: the boundary layer's gain leaves the sampled
    limit within milliseconds (Y grows with Λ ė), unless the layer guard floors ε at every
    sample; with it the run finishes and tracks within the bar (docs/controller.md)."""
    from armdyn.sim.scenario import Scenario

    if example_robot_urdf("panda.urdf") is None:
        pytest.skip("example-robot-data has no panda.urdf")
    base = load_scenario("arms-panda")
    fixed = [c for c in base.settings["controllers"] if c["name"] == "fixed"]
    out = {}
    for guard in (False, True):
        s = {
            **base.settings,
            "rho0": "bound",
            "t_end": 1.0,
            "layer_guard": guard,
            "controllers": fixed,
        }
        (spec,) = runs(Scenario(base.name, base.path, s))
        res, cause = simulate(spec, in_sweep=True)
        out[guard] = run_metrics(spec, res, cause)
    assert out[False]["status"] == "diverged" and out[False]["derived"]["layer_room"] == 0.0
    cause = out[False]["cause"]  # diagnosed as what it is, though rho_hat did not run away
    assert cause["cause"] == "robust-gain" and cause["onset"] < 0.01, cause
    assert "|Y|_F grew" in cause["message"] and cause["settings"]["layer_guard"] is True
    assert out[True]["status"] == "finished", out[True]["cause"]
    assert out[True]["derived"]["layer_room"] > 0.0
    assert max(out[True]["rms_tail"]) <= BAR
