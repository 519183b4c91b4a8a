"""More robots no one here wrote (example-robot-data), against Pinocchio, through CasADi.

Fixed-base interpretations of the installed URDFs (a floating base is not modelled): branched
trees (Baxter), continuous joints (the double pendulum), arms of other vendors.
"""

from __future__ import annotations

import importlib.metadata

import numpy as np
import pytest

from armdyn.derive.reader import load_tree
from armdyn.derive.reference import pinocchio_reference
from armdyn.derive.regressor import build_model
from armdyn.derive.verify import random_states

ROBOTS = [
    "baxter_description/urdf/baxter.urdf",
    "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
    "finger_edu_description/robots/finger_edu.urdf",
    "kinova_description/robots/kinova.urdf",
    "so_arm_description/urdf/so101.urdf",
    "ur_description/urdf/ur10_robot.urdf",
    "xarm_description/urdf/xarm7.urdf",
    "z1_description/urdf/z1.urdf",
]


def _installed(relative: str):
    dist = importlib.metadata.distribution("example-robot-data")
    for f in dist.files or []:
        if str(f).endswith("robots/" + relative):
            return dist.locate_file(f)
    pytest.skip(f"example-robot-data has no {relative}")


@pytest.mark.parametrize("relative", ROBOTS, ids=lambda r: r.split("/")[-1][:-5])
def test_regressor_matches_pinocchio(relative):
    path = _installed(relative)
    tree = load_tree(path)
    ref = pinocchio_reference(path)
    assert tree.joint_names == ref.joint_names
    np.testing.assert_allclose(tree.theta, ref.theta, rtol=0, atol=1e-12)
    sym = build_model(tree)
    for q, dq, v, a in random_states(tree, 3, seed=31):
        want = ref.slotine_li(q, dq, v, a)
        got = np.asarray(sym.regressor(q, dq, v, a)) @ tree.theta
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * max(1.0, np.abs(want).max()))
