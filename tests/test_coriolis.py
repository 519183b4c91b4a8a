"""The composite-body Coriolis matrix (derive/coriolis.py) and its generated C."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from armdyn.derive import derive
from armdyn.derive.cemit import with_cse as _with_cse
from armdyn.derive.coriolis import coriolis_expression
from armdyn.derive.loader import load
from armdyn.derive.pipeline import DeriveOptions
from armdyn.derive.reader import load_tree
from armdyn.derive.recursion import torque_expression
from armdyn.derive.reference import pinocchio_reference
from armdyn.derive.regressor import build_model
from armdyn.derive.verify import random_states
from helpers import ARM3_URDF, example_robot_urdf

REL = 1e-9  # the bar, relative to the matrix's scale


def _scale(C: np.ndarray) -> float:
    return max(1.0, float(np.abs(C).max()))


def test_compiled_coriolis_equals_pinocchio(derived, robot_urdf):
    """NAME_coriolis against computeCoriolisMatrix, and C(q, q̇) q̇ against the bias of rnea."""
    model = load(derived)
    ref = pinocchio_reference(robot_urdf)
    for q, dq, _, _ in random_states(load_tree(robot_urdf), 10, seed=31):
        C_ref = ref.coriolis(q, dq)
        C = model.coriolis(q, dq)
        np.testing.assert_allclose(C, C_ref, rtol=0, atol=REL * _scale(C_ref))
        bias = ref.rnea(q, dq, np.zeros_like(q)) - ref.gravity(q)
        np.testing.assert_allclose(C @ dq, bias, rtol=0, atol=REL * max(1.0, np.abs(bias).max()))


def test_compiled_coriolis_follows_theta(derived, robot_urdf):
    """θ is an input of NAME_coriolis: a heavier last body changes C as in Pinocchio."""
    model = load(derived)
    ref = pinocchio_reference(robot_urdf)
    theta = model.theta.copy()
    theta[-10:] *= 1.5
    ref.set_theta(theta)
    q, dq, _, _ = random_states(load_tree(robot_urdf), 1, seed=32)[0]
    C_ref = ref.coriolis(q, dq)
    np.testing.assert_allclose(
        model.coriolis(q, dq, theta), C_ref, rtol=0, atol=REL * _scale(C_ref)
    )


@pytest.fixture(scope="module")
def symbolic(robot_urdf):
    """(tree, C, ∂τ/∂v by AD, M) as Functions of (q, dq, theta) for one robot."""
    tree = load_tree(robot_urdf)
    n = tree.nv
    q, dq, v, theta = (
        ca.SX.sym("q", n),
        ca.SX.sym("dq", n),
        ca.SX.sym("v", n),
        ca.SX.sym("theta", 10 * n),
    )
    C = coriolis_expression(tree, q, dq, theta)
    tau = torque_expression(tree, q, dq, v, ca.SX.zeros(n), theta, with_gravity=False)
    a = ca.SX.sym("a", n)
    M = ca.jacobian(torque_expression(tree, q, dq, v, a, theta, with_gravity=False), a)
    Mdot = ca.jtimes(M, q, dq)  # Ṁ = Σ_m ∂M/∂q_m q̇_m, by AD
    fns = {
        name: ca.Function(name, [q, dq, theta], [ca.densify(e)])
        for name, e in (("C", C), ("dtau_dv", ca.jacobian(tau, v)), ("Mdot", Mdot))
    }
    return tree, fns


def test_composite_form_equals_derivative_of_the_recursion(symbolic):
    """An independent construction: C = ∂τ/∂v of the Slotine–Li recursion, by CasADi AD."""
    tree, fns = symbolic
    rng = np.random.default_rng(33)
    for q, dq, _, _ in random_states(tree, 6, seed=33):
        theta = tree.theta * rng.uniform(0.5, 1.5, tree.theta.size)  # any θ: C is linear in θ
        ref = np.asarray(fns["dtau_dv"](q, dq, theta))
        np.testing.assert_allclose(
            np.asarray(fns["C"](q, dq, theta)), ref, rtol=0, atol=1e-12 * _scale(ref)
        )


def test_christoffel_consistent_and_mdot_minus_2c_skew(symbolic):
    tree, fns = symbolic
    theta = tree.theta
    for q, dq, x, y in random_states(tree, 6, seed=34):
        C = np.asarray(fns["C"](q, dq, theta))
        Cx_y = np.asarray(fns["C"](q, x, theta)) @ y
        Cy_x = np.asarray(fns["C"](q, y, theta)) @ x
        np.testing.assert_allclose(Cx_y, Cy_x, rtol=0, atol=1e-12 * max(1.0, np.abs(Cx_y).max()))
        N = np.asarray(fns["Mdot"](q, dq, theta)) - 2 * C
        np.testing.assert_allclose(N, -N.T, rtol=0, atol=1e-12 * _scale(C))
        assert np.abs(N).max() > 1e-6 * _scale(C)  # skew, not zero: C is not ½ Ṁ


@pytest.mark.parametrize("urdf", [ARM3_URDF, "ur5_robot.urdf"], ids=["arm3", "ur5"])
def test_base_parameter_coriolis_equals_pinocchio(urdf, tmp_path):
    """--params base: NAME_coriolis(θ_b) is the same C, compiled, against Pinocchio."""
    path = urdf if isinstance(urdf, Path) else example_robot_urdf(urdf)
    derive(path, out=tmp_path, options=DeriveOptions(params="base"))
    (folder,) = (p for p in tmp_path.iterdir() if p.is_dir())
    model = load(folder)
    assert model.base_map is not None
    ref = pinocchio_reference(path)
    for q, dq, _, _ in random_states(load_tree(path), 6, seed=35):
        C_ref = ref.coriolis(q, dq)
        np.testing.assert_allclose(model.coriolis(q, dq), C_ref, rtol=0, atol=REL * _scale(C_ref))


def test_friction_does_not_enter_coriolis(rng):
    tree = load_tree(ARM3_URDF)
    plain, rough = build_model(tree), build_model(tree, friction=("viscous", "coulomb"))
    theta = np.concatenate([tree.theta, rng.uniform(0.1, 1.0, 2 * tree.nv)])
    q, dq = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
    np.testing.assert_array_equal(
        np.asarray(rough.coriolis(q, dq, theta)), np.asarray(plain.coriolis(q, dq, tree.theta))
    )


def test_coriolis_costs_about_as_much_as_the_mass_matrix():
    """Panda: the emitted C(q, q̇) has at most 1.5x the operations of M (issue 13: time ≤ 2x).

    Operation counts of the CSE'd Functions that derive.cemit prints one per C statement;
    deterministic, unlike timings (benchmarks/bench_coriolis.py measures those).
    """
    model = build_model(load_tree(example_robot_urdf("panda.urdf")))
    n_c = _with_cse(model.coriolis).n_instructions()
    n_m = _with_cse(model.mass_matrix).n_instructions()
    assert n_c <= 1.5 * n_m, (n_c, n_m)


def test_generated_coriolis_is_one_function(derived):
    """No per-column helper: NAME_coriolis is straight-line code like the other entry points."""
    name = derived.name
    text = (derived / f"{name}.c").read_text()
    assert f"{name}__cv" not in text
    body = text.split(f"int {name}_coriolis(", 1)[1].split("\n}\n", 1)[0]
    assert "for (j" not in body and f"{name}_" not in body
