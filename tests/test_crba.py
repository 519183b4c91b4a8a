"""M by composite rigid bodies (derive/crba.py) against Pinocchio and against ∂τ/∂a."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from armdyn.derive.cemit import with_cse as _with_cse
from armdyn.derive.crba import COMPOSITE_M_JOINTS, mass_matrix_expression
from armdyn.derive.reader import load_tree
from armdyn.derive.recursion import torque_expression
from armdyn.derive.reference import pinocchio_reference
from armdyn.derive.regressor import build_model
from armdyn.derive.verify import random_states
from helpers import ARM3_URDF, example_robot_urdf

REL = 1e-9

ROBOTS = {
    "arm3": lambda: ARM3_URDF,
    "ur5": lambda: example_robot_urdf("ur5_robot.urdf"),
    "panda": lambda: example_robot_urdf("panda.urdf"),
    "baxter": lambda: example_robot_urdf("baxter.urdf"),
}


def _functions(tree):
    n = tree.nv
    q, a = ca.SX.sym("q", n), ca.SX.sym("a", n)
    theta = ca.SX.sym("theta", 10 * n)
    zeros = ca.SX.zeros(n)
    composite = ca.Function("Mc", [q, theta], [ca.densify(mass_matrix_expression(tree, q, theta))])
    jac = ca.Function(
        "Mj",
        [q, theta],
        [ca.densify(ca.jacobian(torque_expression(tree, q, zeros, zeros, a, theta), a))],
    )
    return composite, jac


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_composite_mass_matrix_equals_pinocchio_and_the_jacobian(robot, rng):
    """Pinocchio's crba with the URDF's θ and with random θ (the expression is linear in θ,
    any θ must agree), and ∂τ/∂a of the recursion, at seeded random states."""
    urdf = ROBOTS[robot]()
    tree = load_tree(urdf)
    composite, jac = _functions(tree)
    ref = pinocchio_reference(urdf)
    for q, _, _, _ in random_states(tree, 8, seed=5):
        M_ref = ref.mass_matrix(q)
        M = np.asarray(composite(q, tree.theta))
        np.testing.assert_allclose(M, M_ref, rtol=0, atol=REL * np.abs(M_ref).max())
        theta = rng.uniform(-1.0, 1.0, 10 * tree.nv)
        Mj = np.asarray(jac(q, theta))
        np.testing.assert_allclose(
            np.asarray(composite(q, theta)), Mj, rtol=0, atol=REL * max(1.0, np.abs(Mj).max())
        )


def test_large_trees_use_composites_and_they_are_smaller():
    """Baxter (19 joints) gets the composite M in build_model; it needs fewer than half the
    operations of ∂τ/∂a (Panda: 1,041 against 3,122; Talos full: 8,147 against 25,020)."""
    tree = load_tree(example_robot_urdf("baxter.urdf"))
    assert tree.nv >= COMPOSITE_M_JOINTS
    composite, jac = _functions(tree)
    n_composite = _with_cse(composite).n_instructions()
    assert n_composite < 0.5 * _with_cse(jac).n_instructions()
    assert _with_cse(build_model(tree).mass_matrix).n_instructions() == n_composite
