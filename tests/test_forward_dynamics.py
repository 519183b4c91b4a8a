"""Forward dynamics q̈ = M⁻¹ (τ − C q̇ − G − friction): the generated C and both symbolic forms
against Pinocchio's ``aba``, the identity M q̈ + C q̇ + G = τ, base parameters and friction."""

from __future__ import annotations

import importlib.metadata

import numpy as np
import pytest
from test_robots import ROBOTS as MORE_ROBOTS

from armdyn.derive.errors import DynamicsError, NotPositiveDefiniteError, OptionError
from armdyn.derive.forward import ltdl_factor, ltdl_solve
from armdyn.derive.loader import load
from armdyn.derive.pipeline import DeriveOptions, derive
from armdyn.derive.reader import load_tree
from armdyn.derive.reference import pinocchio_reference
from armdyn.derive.regressor import build_model
from armdyn.derive.verify import random_states
from helpers import ARM3_URDF

REL = 1e-9  # the bar: q̈ equal to pin.aba to 1e-9 relative


def _close(got, want, rel=REL):
    np.testing.assert_allclose(got, want, rtol=0, atol=rel * max(1.0, np.abs(want).max()))


def test_compiled_forward_dynamics_equals_pinocchio_aba(derived, robot_urdf):
    model = load(derived)
    ref = pinocchio_reference(robot_urdf)
    rng = np.random.default_rng(7)
    for q, dq, _v, _a in random_states(load_tree(robot_urdf), 10, seed=11):
        tau = rng.uniform(-5.0, 5.0, model.nv)
        _close(model.forward_dynamics(q, dq, tau), ref.aba(q, dq, tau))


def test_forward_dynamics_inverts_the_torque(derived, robot_urdf):
    """M q̈ + C q̇ + G = τ with M, C, G from their own entry points (no Pinocchio)."""
    model = load(derived)
    rng = np.random.default_rng(8)
    for q, dq, _v, _a in random_states(load_tree(robot_urdf), 10, seed=12):
        tau = rng.uniform(-5.0, 5.0, model.nv)
        ddq = model.forward_dynamics(q, dq, tau)
        back = model.mass_matrix(q) @ ddq + model.coriolis(q, dq) @ dq + model.gravity(q)
        _close(back, tau)
        _close(model.torque(q, dq, dq, ddq), tau)


@pytest.mark.parametrize("relative", MORE_ROBOTS, ids=lambda r: r.split("/")[-1][:-5])
@pytest.mark.parametrize("method", ["ltl", "aba"])
def test_both_forms_equal_aba_on_more_robots(relative, method):
    """Branched (Baxter), continuous joints (double pendulum), other vendors' arms."""
    dist = importlib.metadata.distribution("example-robot-data")
    found = [f for f in dist.files or [] if str(f).endswith("robots/" + relative)]
    if not found:
        pytest.skip(f"example-robot-data has no {relative}")
    path = dist.locate_file(found[0])
    tree = load_tree(path)
    sym = build_model(tree, fd_method=method)
    ref = pinocchio_reference(path)
    rng = np.random.default_rng(9)
    for q, dq, _v, _a in random_states(tree, 3, seed=13):
        tau = rng.uniform(-5.0, 5.0, tree.nv)
        got = np.asarray(sym.forward_dynamics(q, dq, tau, sym.theta)).ravel()
        _close(got, ref.aba(q, dq, tau))


def test_base_parameters_and_friction(tmp_path):
    """θ_b = K θ with viscous and Coulomb friction: q̈ = aba(τ − F(q̇) θ_f)."""
    options = DeriveOptions(params="base", friction=("viscous", "coulomb"))
    model = load(derive(ARM3_URDF, out=tmp_path, options=options))
    ref = pinocchio_reference(ARM3_URDF)
    rng = np.random.default_rng(10)
    theta = model.theta.copy()
    n_f = 2 * model.nv
    theta[-n_f:] = rng.uniform(0.1, 1.0, n_f)
    fv, fc = theta[-n_f::2], theta[-n_f + 1 :: 2]
    for q, dq, _v, _a in random_states(load_tree(ARM3_URDF), 10, seed=14):
        tau = rng.uniform(-5.0, 5.0, model.nv)
        friction = fv * dq + fc * np.tanh(dq / 0.01)
        _close(model.forward_dynamics(q, dq, tau, theta), ref.aba(q, dq, tau - friction))


def test_ltdl_has_the_tree_sparsity_and_solves():
    """The factor of a branched tree (Baxter) has no fill-in and M⁻¹ b is exact."""
    dist = importlib.metadata.distribution("example-robot-data")
    found = [
        f for f in dist.files or [] if str(f).endswith("robots/baxter_description/urdf/baxter.urdf")
    ]
    if not found:
        pytest.skip("example-robot-data has no baxter")
    import casadi as ca

    tree = load_tree(dist.locate_file(found[0]))
    n = tree.nv
    rng = np.random.default_rng(15)
    sym = build_model(tree)
    q = rng.uniform(-1, 1, n)
    M = np.asarray(sym.mass_matrix(q, sym.theta))
    L, D = ltdl_factor(tree, ca.SX(M))
    ancestors = {(k, i) for k in range(n) for i in range(n) if _is_ancestor(tree, i, k)}
    assert set(L) == ancestors  # only ancestor entries: the tree's sparsity, no fill-in
    Lm = np.eye(n)
    for (k, i), value in L.items():
        Lm[k, i] = float(value)
    Dm = np.diag([float(d) for d in D])
    np.testing.assert_allclose(Lm.T @ Dm @ Lm, M, rtol=0, atol=1e-12 * np.abs(M).max())
    b = rng.uniform(-1, 1, (n, 2))
    x = np.asarray(ca.DM(ltdl_solve(tree, (L, D), ca.SX(b))))
    np.testing.assert_allclose(
        x, np.linalg.solve(M, b), rtol=0, atol=1e-10 * np.abs(np.linalg.solve(M, b)).max()
    )


def _is_ancestor(tree, i: int, k: int) -> bool:
    j = tree.bodies[k].parent
    while j >= 0:
        if j == i:
            return True
        j = tree.bodies[j].parent
    return False


def test_out_and_bad_input(derived):
    model = load(derived)
    n = model.nv
    out = np.empty(n)
    got = model.forward_dynamics(np.zeros(n), np.zeros(n), np.ones(n), out=out)
    assert got is out
    with pytest.raises(OptionError, match="tau"):
        model.forward_dynamics(np.zeros(n), np.zeros(n), np.ones(n + 1))
    with pytest.raises(OptionError, match="fd_method"):
        build_model(load_tree(ARM3_URDF), fd_method="dense")


def test_not_positive_definite_mass_matrix_is_refused(derived):
    """θ = −θ₀ makes M = −M₀: the C returns NOT_PD_STATUS (its factorization's first pivot
    is negative), reported as one DynamicsError naming theta (not an OptionError: the
    state, not an option, is at fault), and out= is left untouched."""
    model = load(derived)
    n = model.nv
    out = np.full(n, 7.0)
    with pytest.raises(NotPositiveDefiniteError, match="theta.*not positive definite") as info:
        model.forward_dynamics(np.zeros(n), np.zeros(n), np.ones(n), -model.theta, out=out)
    assert "\n" not in str(info.value) and not isinstance(info.value, OptionError)
    assert isinstance(info.value, DynamicsError) and info.value.entry_point == "forward_dynamics"
    np.testing.assert_array_equal(out, np.full(n, 7.0))
