"""sim.payload: the chain's tip on any arm, the tool body of trees, and the prior
uncertainty that shapes Slotine-Li's derived Gamma."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armdyn.derive.loader import load
from armdyn.sim.models import example_robot_urdf
from armdyn.sim.payload import (
    NOMINAL_UNCERTAINTY,
    link_placements,
    prior_uncertainty,
    tip_link,
    tool_body,
)
from helpers import example_robot_model


@pytest.mark.parametrize(
    "file_name, tip",
    [
        ("ur5_robot.urdf", "ee_link"),  # massless leaves tool0 and ee_link: the first
        ("panda.urdf", "panda_hand_tcp"),  # three fixed joints below panda_link7's body
        ("kinova.urdf", "j2s6s200_end_effector"),  # a massless frame beats finger tips
        ("z1.urdf", "gripperMover"),  # the moving jaw: no fixed link below it
        ("xarm7.urdf", "link_eef"),
    ],
    ids=lambda v: v.removesuffix(".urdf"),
)
def test_the_tip_is_the_arms_tool_frame(file_name, tip):
    model = example_robot_model(file_name)
    assert tip_link(model) == tip
    place = link_placements(model)[tip]
    assert place.body == tool_body(model)


def test_a_robot_branching_at_its_base_takes_the_longest_branch():
    """Baxter: two arms and a head branch from the torso, no body carries every leaf; the
    tool is the end of the longest branch (an arm, 7 joints), not the head's display."""
    model = example_robot_model("baxter.urdf")
    joints = model.manifest.joints
    parent = {j.name: j.parent for j in joints}

    def depth(name: str | None) -> int:
        return 0 if name is None else 1 + depth(parent[name])

    body = tool_body(model)
    assert depth(joints[body].name) == max(depth(j.name) for j in joints) >= 7
    assert "head" not in joints[body].name and "display" not in tip_link(model)
    assert "finger" in tip_link(model)


def test_prior_uncertainty_is_each_bodys_size_plus_the_payload(rng):
    model = example_robot_model("ur5_robot.urdf")
    body, mass, point = 5, 3.4, np.array([0.0, 0.1, 0.05])
    sigma = prior_uncertainty(model, body, mass, point)
    std = model.standard_theta
    assert sigma.shape == (model.n_params,) and np.all(sigma > 0.0)
    for b in range(model.nv):
        blk, sig = std[10 * b : 10 * b + 10], sigma[10 * b : 10 * b + 10]
        m = blk[0]
        lb = max(math.sqrt((blk[4] + blk[6] + blk[9]) / (2.0 * m)), 0.01)
        own = NOMINAL_UNCERTAINTY * m * np.array([1.0, lb, lb, lb] + [lb * lb] * 6)
        if b == body:
            lp = max(float(np.linalg.norm(point)), lb)
            own = own + mass * np.array([1.0, lp, lp, lp] + [lp * lp] * 6)
        np.testing.assert_allclose(sig, own, rtol=1e-14, atol=0)


def test_prior_uncertainty_of_base_parameters_adds_variances(tmp_path, rng):
    """Base parameters θ_b = K θ_std: σ_b² = (K∘K) σ_std², the variance of independent
    standard parameters (checked by sampling, 2e5 seeded draws)."""
    from armdyn.cli import main

    src = example_robot_urdf("ur5_robot.urdf")
    if src is None:
        pytest.skip("example-robot-data has no ur5_robot.urdf")
    out = tmp_path / "gen"
    assert main(["derive", str(src), "--out", str(out), "--params", "base"]) == 0
    model = load(next(out.iterdir()))
    sigma = prior_uncertainty(model, 5, 3.4, [0.0, 0.1, 0.0])
    std_model = example_robot_model("ur5_robot.urdf")
    sig_std = prior_uncertainty(std_model, 5, 3.4, [0.0, 0.1, 0.0])
    draws = rng.standard_normal((200_000, sig_std.size)) * sig_std
    sampled = np.std(draws @ model.base_map.T, axis=0)
    np.testing.assert_allclose(sigma[: sampled.size], sampled, rtol=0.01, atol=0)
