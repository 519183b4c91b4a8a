"""Base parameters and friction columns."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from armdyn.derive.errors import OptionError
from armdyn.derive.loader import load
from armdyn.derive.params import base_parameters
from armdyn.derive.pipeline import DeriveOptions, derive
from armdyn.derive.reader import load_tree
from armdyn.derive.reference import pinocchio_reference
from armdyn.derive.regressor import build_model
from armdyn.derive.verify import random_states, run_checks

EXPECTED_RANK = {"arm3.urdf": 15, "ur5_robot.urdf": 36}


@pytest.fixture(scope="module")
def base_models(robot_urdf):
    tree = load_tree(robot_urdf)
    return tree, build_model(tree), build_model(tree, params="base")


def test_base_regressor_reproduces_standard_torques(base_models):
    tree, std, base = base_models
    theta_b = base.theta
    for q, dq, v, a in random_states(tree, 10, seed=21):  # not the identification states
        Y = np.asarray(std.regressor(q, dq, v, a))
        Yb = np.asarray(base.regressor(q, dq, v, a))
        scale = max(1.0, np.abs(Y @ tree.theta).max())
        np.testing.assert_allclose(Yb @ theta_b, Y @ tree.theta, rtol=0, atol=1e-10 * scale)
        # M, C, G of the base model (by the recursion) against the standard ones.
        np.testing.assert_allclose(
            np.asarray(base.mass_matrix(q, theta_b)),
            np.asarray(std.mass_matrix(q, tree.theta)),
            rtol=0,
            atol=1e-10 * scale,
        )
        np.testing.assert_allclose(
            np.asarray(base.coriolis(q, dq, theta_b)),
            np.asarray(std.coriolis(q, dq, tree.theta)),
            rtol=0,
            atol=1e-10 * scale,
        )


def test_base_rank_equals_count_and_is_full(base_models, robot_urdf):
    tree, std, base = base_models
    r = base.base.rank
    states = random_states(tree, 40, seed=22)
    W = np.vstack([np.asarray(std.regressor(*s)) for s in states])
    s = np.linalg.svd(W, compute_uv=False)
    assert r == int(np.sum(s > 1e-9 * s[0]))  # an SVD, not the QR that chose the columns
    Wb = np.vstack([np.asarray(base.regressor(*st)) for st in states])
    assert np.linalg.matrix_rank(Wb) == r == Wb.shape[1]
    if robot_urdf.name in EXPECTED_RANK:
        assert r == EXPECTED_RANK[robot_urdf.name]


def test_base_coefficients_are_exact_rationals_for_arm3():
    tree = load_tree("urdf/arm3.urdf")
    base = build_model(tree, params="base").base
    for row_exact, row in zip(base.K_exact, base.K, strict=True):
        for text, x in zip(row_exact, row, strict=True):
            assert float(Fraction(text)) == x
    # The classic grouping of m2 with link1's first moment along the link (L1 = 1); the
    # kept column comes first in the name.
    assert "link2.m + link1.mcx" in base.names
    assert all(
        n.split(" ")[0] == tree.param_names[c]
        for n, c in zip(base.names, base.columns, strict=True)
    )


def test_base_map_is_recorded_and_loaded(tmp_path):
    folder = derive("urdf/arm3.urdf", out=tmp_path, options=DeriveOptions(params="base")).folder
    model = load(folder)
    assert model.base_map.shape == (15, 30)
    np.testing.assert_allclose(
        model.theta, model.base_map @ model.standard_theta, rtol=0, atol=1e-15
    )
    ref = pinocchio_reference("urdf/arm3.urdf")
    for q, dq, v, a in random_states(load_tree("urdf/arm3.urdf"), 5, seed=23):
        np.testing.assert_allclose(
            model.regressor(q, dq, v, a) @ model.theta,
            ref.slotine_li(q, dq, v, a),
            rtol=0,
            atol=1e-11,
        )
        np.testing.assert_allclose(model.mass_matrix(q), ref.mass_matrix(q), rtol=0, atol=1e-12)


def test_dependent_columns_are_grouped_exactly():
    """Y = [sin q, 2 sin q + cos q / 4, cos q, 0]: rank 2, θ_b = K θ with exact rationals."""
    import casadi as ca

    q, dq, v, a = (ca.SX.sym(s, 1) for s in ("q", "dq", "v", "a"))
    Y = ca.horzcat(ca.sin(q), 2 * ca.sin(q) + ca.cos(q) / 4, ca.cos(q), ca.SX(1, 1))
    f = ca.Function("Y", [q, dq, v, a], [Y])
    bp = base_parameters(f, 1, ["p0", "p1", "p2", "p3"], (np.array([-3.0]), np.array([3.0])))
    assert bp.rank == 2 and len(bp.columns) == 2
    theta = np.array([0.3, -1.2, 0.7, 5.0])
    for x in np.linspace(-3, 3, 7):
        Yx = np.asarray(f(x, 0, 0, 0))
        np.testing.assert_allclose(
            Yx[:, list(bp.columns)] @ (bp.K @ theta), Yx @ theta, rtol=0, atol=1e-14
        )
    assert all("/" in s or s in ("0", "1", "2", "-1") for row in bp.K_exact for s in row)


@pytest.mark.parametrize("width", [0.01, 0.0])
def test_friction_columns(tmp_path, width):
    opts = DeriveOptions(friction=("viscous", "coulomb"), coulomb_width=width)
    folder = derive("urdf/arm3.urdf", out=tmp_path, options=opts).folder
    model = load(folder)
    assert model.n_params == 36
    assert model.param_names[-6:] == [
        "joint1.fv",
        "joint1.fc",
        "joint2.fv",
        "joint2.fc",
        "joint3.fv",
        "joint3.fc",
    ]
    q, dq, v, a = random_states(load_tree("urdf/arm3.urdf"), 1, seed=24)[0]
    Y = model.regressor(q, dq, v, a)
    sign = np.tanh(dq / width) if width > 0 else np.sign(dq)
    np.testing.assert_allclose(Y[:, 30::2], np.diag(dq), rtol=0, atol=0)
    np.testing.assert_allclose(Y[:, 31::2], np.diag(sign), rtol=0, atol=1e-15)
    report = run_checks(folder, n_states=5)
    assert report.passed


def test_help_shows_the_default_coulomb_width():
    from armdyn.cli import COULOMB_WIDTH_HELP
    from armdyn.derive.regressor import COULOMB_WIDTH

    assert float(COULOMB_WIDTH_HELP) == COULOMB_WIDTH


@pytest.mark.parametrize(
    "kwargs",
    [
        {"params": "minimal"},
        {"friction": ("stiction",)},
        {"friction": ("viscous", "viscous")},
        {"friction": ("coulomb",), "coulomb_width": -1.0},
        {"friction": ("coulomb",), "coulomb_width": float("nan")},
    ],
)
def test_bad_options(kwargs):
    with pytest.raises(OptionError):
        DeriveOptions(**kwargs)


def test_paper_lumped_parameters_from_the_arm3_base_set():
    """The table of docs/base-parameters.md: P1..P6 of Eq. 12 from arm3's base parameters."""
    from armdyn.derive.eq12 import lumped_params

    tree = load_tree("urdf/arm3.urdf")
    base = build_model(tree, params="base")
    b = dict(zip(base.param_names, base.theta, strict=True))
    g = 9.81
    from_base = [
        b["turntable.Izz + link1.Ixx + link2.Ixx"],
        b["link1.Iyy - link1.mcx"] + b["link2.m + link1.mcx"],
        b["link2.mcx"],
        b["link2.Iyy"],
        g * b["link2.m + link1.mcx"],
        g * b["link2.mcx"],
    ]
    np.testing.assert_allclose(from_base, lumped_params(), rtol=0, atol=1e-12)


def test_friction_parameters_default_to_the_urdf_dynamics(tmp_path):
    from helpers import ARM3_URDF

    text = ARM3_URDF.read_text().replace(
        '<axis xyz="0 -1 0"/>', '<axis xyz="0 -1 0"/><dynamics damping="0.5" friction="0.25"/>'
    )
    path = tmp_path / "arm3_dyn.urdf"
    path.write_text(text)
    ref = pinocchio_reference(path)
    tree = load_tree(path)
    np.testing.assert_array_equal([b.damping for b in tree.bodies], ref.model.damping)
    np.testing.assert_array_equal([b.friction for b in tree.bodies], ref.model.friction)
    model = build_model(tree, friction=("viscous", "coulomb"))
    np.testing.assert_array_equal(model.theta[30:], [0, 0, 0.5, 0.25, 0.5, 0.25])
