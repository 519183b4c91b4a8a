"""The symbolic Slotine-Li regressor and M, C, G against Pinocchio."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from armdyn.derive.reader import load_tree
from armdyn.derive.recursion import regressor_expression
from armdyn.derive.reference import pinocchio_reference
from armdyn.derive.regressor import build_model
from armdyn.derive.verify import random_states


@pytest.fixture(scope="module")
def models(robot_urdf):
    tree = load_tree(robot_urdf)
    return tree, build_model(tree), pinocchio_reference(robot_urdf)


def _scale(ref, states):
    return max(np.abs(ref.slotine_li(*s)).max() for s in states)


def test_regressor_equals_pinocchio_for_v_not_dq(models):
    tree, sym, ref = models
    states = random_states(tree, 10, seed=3)
    scale = _scale(ref, states)
    for q, dq, v, a in states:
        Y = np.asarray(sym.regressor(q, dq, v, a))
        assert Y.shape == (tree.nv, 10 * tree.nv)
        np.testing.assert_allclose(
            Y @ tree.theta, ref.slotine_li(q, dq, v, a), rtol=0, atol=1e-12 * scale
        )


def test_regressor_equals_pinocchio_joint_torque_regressor(models):
    """A matrix-level second reference: Y_SL = Y(q,0,a) + [Y(q,dq+v,0) - Y(q,dq-v,0)] / 4."""
    tree, sym, ref = models
    m, d = ref.model, ref.data
    zero = np.zeros(tree.nv)
    for q, dq, v, a in random_states(tree, 5, seed=4):
        want = pin.computeJointTorqueRegressor(m, d, q, zero, a).copy() + 0.25 * (
            pin.computeJointTorqueRegressor(m, d, q, dq + v, zero)
            - pin.computeJointTorqueRegressor(m, d, q, dq - v, zero)
        )
        np.testing.assert_allclose(
            np.asarray(sym.regressor(q, dq, v, a)),
            want,
            rtol=0,
            atol=1e-11 * max(1.0, np.abs(want).max()),
        )


def test_mass_coriolis_gravity_functions_equal_pinocchio(models):
    tree, sym, ref = models
    th = tree.theta
    for q, dq, _v, _a in random_states(tree, 5, seed=5):
        np.testing.assert_allclose(
            np.asarray(sym.mass_matrix(q, th)), ref.mass_matrix(q), rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(
            np.asarray(sym.coriolis(q, dq, th)), ref.coriolis(q, dq), rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(
            np.asarray(sym.gravity(q, th)).ravel(), ref.gravity(q), rtol=0, atol=1e-11
        )


def test_torque_and_velocity_product_match_regressor(models):
    tree, sym, _ref = models
    th = tree.theta
    for q, dq, v, a in random_states(tree, 5, seed=6):
        Y = np.asarray(sym.regressor(q, dq, v, a))
        np.testing.assert_allclose(
            np.asarray(sym.torque(q, dq, v, a, th)).ravel(), Y @ th, rtol=0, atol=1e-11
        )
        Cv = np.asarray(sym.coriolis(q, dq, th)) @ v
        np.testing.assert_allclose(
            np.asarray(sym.velocity_product(q, dq, v, th)).ravel(), Cv, rtol=0, atol=1e-12
        )


def test_regressor_transpose_equals_pinocchio_and_the_regressor(models):
    """Yᵀ r by reverse AD of the torque recursion: against Pinocchio's joint-torque regressor
    at v = q̇ and against the regressor recursion at v ≠ q̇; θ drops out, and it costs about
    one torque recursion, O(n) (Panda 1,701 SX operations, τ 1,760, Y 4,694)."""
    tree, sym, ref = models
    rng = np.random.default_rng(21)
    for q, dq, v, a in random_states(tree, 5, seed=22):
        r = rng.uniform(-1.0, 1.0, tree.nv)
        got = np.asarray(sym.regressor_transpose(q, dq, v, a, r)).ravel()
        Y = np.asarray(sym.regressor(q, dq, v, a))
        np.testing.assert_allclose(got, Y.T @ r, rtol=0, atol=1e-12 * max(1.0, np.abs(Y).max()))
        Y_pin = pin.computeJointTorqueRegressor(ref.model, ref.data, q, dq, a)
        np.testing.assert_allclose(
            np.asarray(sym.regressor_transpose(q, dq, dq, a, r)).ravel(),
            Y_pin.T @ r,
            rtol=0,
            atol=1e-11 * max(1.0, np.abs(Y_pin).max()),
        )
    assert sym.regressor_transpose.name_in() == ["q", "dq", "v", "a", "r"]
    assert not sym.regressor_transpose.has_free()
    assert sym.regressor_transpose.n_instructions() < 1.2 * sym.torque.n_instructions()


def test_functions_have_named_inputs_and_outputs(models):
    _tree, sym, _ref = models
    assert sym.regressor.name_in() == ["q", "dq", "v", "a"]
    assert sym.regressor.name_out() == ["Y"]
    assert sym.mass_matrix.name_in() == ["q", "theta"] and sym.mass_matrix.name_out() == ["M"]
    assert sym.coriolis.name_in() == ["q", "dq", "theta"] and sym.coriolis.name_out() == ["C"]
    assert sym.gravity.name_out() == ["G"]


def _chain(n: int, tmp_path) -> str:
    joints = []
    for i in range(n):
        axis = ["0 0 1", "0 1 0", "1 0 0"][i % 3]
        joints.append(
            f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
            f'<origin xyz="0.1 0.2 0.3" rpy="0.1 0.2 0.3"/><axis xyz="{axis}"/>'
            '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
            f'<link name="l{i + 1}"><inertial><origin xyz="0.1 0.02 0.03"/><mass value="1"/>'
            '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>'
        )
    path = tmp_path / f"chain{n}.urdf"
    path.write_text(f'<robot name="c"><link name="l0"/>{"".join(joints)}</robot>')
    return path


def test_regressor_size_grows_like_n_squared(tmp_path):
    sizes = {}
    for n in (8, 16, 32):
        tree = load_tree(_chain(n, tmp_path))
        syms = [ca.SX.sym(s, n) for s in ("q", "dq", "v", "a")]
        Y = regressor_expression(tree, *syms)
        sizes[n] = ca.Function("f", syms, [Y]).n_instructions()
    # Doubling n multiplies an O(n^2) expression by about 4 (from above: the first bodies
    # fold to less); n^3 would give 8, exponential growth far more.
    assert sizes[16] / sizes[8] < 4.5
    assert sizes[32] / sizes[16] < 4.3
