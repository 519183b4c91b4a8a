"""derive/torque_jacobians.py: the structured world-frame ∂τ/∂(q, q̇, v, a)
(``SymbolicModel.structured_torque_derivatives``, shipped when smaller than AD) equals
CasADi's AD of the whole τ (the other route), Pinocchio's computeRNEADerivatives and
Coriolis matrix, at seeded random states; with base parameters, friction and armature, and on
random trees (test_random_trees's strategy)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_random_trees import trees

from armdyn.derive.errors import OptionError
from armdyn.derive.forward import torque_derivatives_function
from armdyn.derive.reader import load_tree
from armdyn.derive.reference import PinocchioReference, pinocchio_reference
from armdyn.derive.regressor import build_model
from armdyn.derive.torque_jacobians import torque_jacobians_expression
from armdyn.derive.verify import random_states
from helpers import ARM3_URDF, example_robot_urdf

REL = 1e-9  # relative to the largest entry: both sides are exact, rounding is ~1e-15
ROBOTS = ["arm3", "ur5", "panda"]
VARIANTS = {
    "standard": {},
    "base": {"params": "base"},
    "friction": {"friction": ("viscous", "coulomb")},
    "armature": {"friction": ("viscous", "armature")},
}


def _urdf(robot: str):
    return (
        ARM3_URDF
        if robot == "arm3"
        else example_robot_urdf("panda.urdf" if robot == "panda" else "ur5_robot.urdf")
    )


def _close(got, want) -> None:
    want = np.asarray(want, dtype=float)
    np.testing.assert_allclose(
        np.asarray(got, dtype=float), want, rtol=0, atol=REL * max(1.0, np.abs(want).max())
    )


def _theta(model, rng) -> np.ndarray:
    """The URDF's θ with random positive friction (and armature) values."""
    theta = model.theta.copy()
    n_f = len(model.friction) * model.nv
    if n_f:
        theta[-n_f:] = rng.uniform(0.1, 1.0, n_f)
    return theta


@pytest.mark.parametrize("variant", sorted(VARIANTS), ids=sorted(VARIANTS))
@pytest.mark.parametrize("robot", ROBOTS)
def test_equals_ad_of_the_whole_torque(robot, variant):
    """Every block at v ≠ q̇ against AD of τ."""
    tree = load_tree(_urdf(robot))
    model = build_model(tree, **VARIANTS[variant])
    ad = torque_derivatives_function(model.torque)
    theta = _theta(model, np.random.default_rng(30))
    for q, dq, v, a in random_states(tree, 5, seed=31):
        got = model.structured_torque_derivatives(q, dq, v, a, theta)
        for g, w in zip(got, ad(q, dq, v, a, theta), strict=True):
            _close(g.full(), w.full())


@pytest.mark.parametrize("params", ["standard", "base"])
@pytest.mark.parametrize("robot", ROBOTS)
def test_equals_pinocchio(robot, params):
    """At v = q̇: ∂τ/∂q = dtau_dq, ∂τ/∂q̇ + ∂τ/∂v = dtau_dv, ∂τ/∂a = M; ∂τ/∂v = C for v ≠ q̇."""
    tree = load_tree(_urdf(robot))
    model = build_model(tree, params=params)
    ref = pinocchio_reference(_urdf(robot))
    for q, dq, v, a in random_states(tree, 5, seed=32):
        fn = model.structured_torque_derivatives
        d_q, d_dq, d_v, d_a = (x.full() for x in fn(q, dq, dq, a, model.theta))
        pin.computeRNEADerivatives(ref.model, ref.data, ref.config(q), dq, a)
        M = ref.data.M
        _close(d_q, ref.data.dtau_dq)
        _close(d_dq + d_v, ref.data.dtau_dv)
        _close(d_a, np.triu(M) + np.triu(M, 1).T)
        _close(fn(q, dq, v, a, model.theta)[2].full(), ref.coriolis(q, dq))


@pytest.mark.parametrize("robot", ROBOTS)
def test_recursion_torque_equals_regressor_torque(robot):
    """The world-frame recursion's own τ is the regressor's τ (standard parameters)."""
    tree = load_tree(_urdf(robot))
    model = build_model(tree)
    ins = model.torque.sx_in()
    tau = ca.Function("tau", ins, [torque_jacobians_expression(tree, *ins)["tau"]])
    for q, dq, v, a in random_states(tree, 4, seed=33):
        _close(
            tau(q, dq, v, a, model.theta).full().ravel(),
            model.torque(q, dq, v, a, model.theta).full().ravel(),
        )


@pytest.mark.parametrize(("robot", "structured"), [("arm3", True), ("ur5", True), ("panda", True)])
def test_torque_derivatives_is_the_smaller_graph(robot, structured):
    model = build_model(load_tree(_urdf(robot)))
    ad = torque_derivatives_function(model.torque)
    chosen = model.torque_derivatives
    assert (chosen.n_instructions() < ad.n_instructions()) == structured
    assert chosen.n_instructions() == min(
        ad.n_instructions(), model.structured_torque_derivatives.n_instructions()
    )


def test_free_flyer_falls_back_to_ad():
    tree = load_tree(ARM3_URDF, root="free-flyer")
    model = build_model(tree)
    assert model.structured_torque_derivatives is None
    q, dq, v, a, theta = model.torque.sx_in()
    with pytest.raises(OptionError, match="fixed base"):
        torque_jacobians_expression(tree, q, dq, v, a, theta)


@pytest.fixture(scope="module")
def urdf_path(tmp_path_factory):
    return tmp_path_factory.mktemp("random_trees") / "tree.urdf"


@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(tree_text=trees(), seed=st.integers(0, 2**32 - 1))
def test_random_trees_equal_pinocchio_and_ad(urdf_path, tree_text, seed):
    """Serial and branched trees of revolute, continuous, prismatic and fixed joints, massless
    links included (test_random_trees's strategy)."""
    urdf_path.write_text(tree_text[0])
    tree = load_tree(urdf_path)
    model = build_model(tree)
    fn, ad = model.structured_torque_derivatives, torque_derivatives_function(model.torque)
    pmodel = pin.buildModelFromUrdf(str(urdf_path))
    ref = PinocchioReference(pmodel, pmodel.createData())
    rng = np.random.default_rng(seed)
    for _ in range(2):
        q, dq, v, a = (rng.uniform(-2, 2, tree.nv) for _ in range(4))
        for g, w in zip(fn(q, dq, v, a, model.theta), ad(q, dq, v, a, model.theta), strict=True):
            _close(g.full(), w.full())
        d_q, d_dq, d_v, _ = (x.full() for x in fn(q, dq, dq, a, model.theta))
        pin.computeRNEADerivatives(ref.model, ref.data, ref.config(q), dq, a)
        _close(d_q, ref.data.dtau_dq)
        _close(d_dq + d_v, ref.data.dtau_dv)
