"""Scenario files: strict validation, the paper's scenarios converge, the L sweep fails at
both ends."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sim.errors import ScenarioError
from sim.metrics import run_metrics
from sim.scenario import PAPER, SWEEPS, available, load_scenario, resolve, runs
from sim.study import simulate


def test_packaged_scenarios_load():
    assert set(available()) == {*PAPER, *SWEEPS}
    for name in available():
        sc = load_scenario(name)
        assert sc.settings["Kd"] == [30.0, 30.0, 30.0] and sc.settings["Lambda"] == [30.0] * 3
    assert resolve("paper") == list(PAPER)
    assert resolve("all") == [*PAPER, *SWEEPS]


def test_paper_runs_differ_only_in_the_law(arm3):
    for name in PAPER:
        fixed, fuzzy = runs(load_scenario(name), arm3)
        assert (fixed.controller, fuzzy.controller) == ("fixed", "fuzzy")
        a, b = fixed.config, fuzzy.config
        for key in ("t_end", "dt", "eps0", "eps_k", "eps_min", "rho0", "substeps"):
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
]


@pytest.mark.parametrize(("patch", "key"), BAD, ids=[k for _, k in BAD])
def test_bad_scenario_is_one_clear_error(tmp_path, patch, key):
    data = json.loads(json.dumps(load_scenario("paper-cos").settings))
    data.update(patch)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ScenarioError) as info:
        load_scenario(str(path))
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: {key}:"), msg


def test_unknown_name_and_broken_json(tmp_path):
    with pytest.raises(ScenarioError, match="unknown scenario"):
        resolve("paper-tan")
    path = tmp_path / "broken.json"
    path.write_text("{")
    with pytest.raises(ScenarioError, match="not valid JSON"):
        load_scenario(str(path))
