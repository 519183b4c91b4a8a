"""Armature columns (reflected rotor inertia, ``--friction ...,armature``) against Pinocchio's
``model.armature`` (crba, rnea, aba and their derivatives add it to M's diagonal), and the
base parameters with them: the first joint's armature is collinear with its body's inertia
about the fixed first axis (and the second's, for a second axis meeting the first at a
right angle).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from armdyn.derive import derive, load
from armdyn.derive.errors import OptionError
from armdyn.derive.params import base_parameters, position_range
from armdyn.derive.pipeline import DeriveOptions
from armdyn.derive.reader import load_tree
from armdyn.derive.reference import pinocchio_reference
from armdyn.derive.regressor import build_model
from armdyn.derive.verify import run_checks
from armdyn.identify import ident_model, ols
from armdyn.identify.regression import armature_estimates
from helpers import ARM3_URDF, example_robot_urdf

KINDS = ("viscous", "armature")
ROBOTS = {"arm3": lambda: ARM3_URDF, "ur5": lambda: example_robot_urdf("ur5_robot.urdf")}


def _setup(robot: str, fd_method: str, rng):
    urdf = ROBOTS[robot]()
    tree = load_tree(urdf)
    sym = build_model(tree, friction=KINDS, fd_method=fd_method)
    n = tree.nv
    fv, ia = rng.uniform(0.1, 1.0, n), rng.uniform(0.05, 0.5, n)
    theta = np.concatenate([tree.theta, np.column_stack([fv, ia]).ravel()])
    ref = pinocchio_reference(urdf)
    ref.model.armature = ia
    ref.data = ref.model.createData()
    return sym, theta, ref, fv, ia


@pytest.mark.parametrize("fd_method", ["ltl", "aba"])
@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_armature_matches_pinocchio(robot, fd_method, rng):
    sym, theta, ref, fv, ia = _setup(robot, fd_method, rng)
    n = sym.nv
    assert sym.param_names[-2 * n :] == tuple(
        f"{j}.{p}" for j in sym.tree.joint_names for p in ("fv", "Ia")
    )
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, n)
        dq, v, a = rng.uniform(-2, 2, (3, n))
        Y = np.asarray(sym.regressor(q, dq, v, a))
        np.testing.assert_allclose(Y[:, -2 * n + 1 :: 2], np.diag(a), rtol=0, atol=0)
        scale = max(1.0, np.abs(ref.rnea(q, dq, a)).max())
        # Slotine-Li with armature: (M + diag I_a) a + C v + G (crba carries the armature)
        np.testing.assert_allclose(
            Y @ theta, ref.slotine_li(q, dq, v, a) + fv * dq, rtol=0, atol=1e-10 * scale
        )
        np.testing.assert_allclose(
            np.asarray(sym.regressor(q, dq, dq, a)) @ theta,
            ref.rnea(q, dq, a) + fv * dq,
            rtol=0,
            atol=1e-10 * scale,
        )
        M = np.asarray(sym.mass_matrix(q, theta))
        np.testing.assert_allclose(M, ref.mass_matrix(q), rtol=0, atol=1e-10 * scale)
        tau = rng.uniform(-5, 5, n)
        ddq = np.asarray(sym.forward_dynamics(q, dq, tau, theta)).ravel()
        ref_ddq = ref.aba(q, dq, tau - fv * dq)
        np.testing.assert_allclose(
            ddq, ref_ddq, rtol=0, atol=1e-9 * max(1.0, np.abs(ref_ddq).max())
        )
        d_a = np.asarray(sym.torque_derivatives(q, dq, dq, a, theta)[3])
        np.testing.assert_allclose(d_a, ref.mass_matrix(q), rtol=0, atol=1e-10 * scale)
    # armature changes the dynamics: without it Pinocchio's M differs by diag(I_a)
    ref.model.armature = np.zeros(n)
    ref.data = ref.model.createData()
    np.testing.assert_allclose(M - ref.mass_matrix(q), np.diag(ia), rtol=0, atol=1e-10 * scale)


def test_armature_with_base_parameters_is_refused():
    with pytest.raises(OptionError, match="armature needs --params standard"):
        build_model(load_tree(ARM3_URDF), params="base", friction=("armature",))


@pytest.fixture(scope="module")
def arm3_armature(tmp_path_factory):
    out = tmp_path_factory.mktemp("arm3_armature")
    options = DeriveOptions(friction=("viscous", "coulomb", "armature"))
    return derive(ARM3_URDF, out=out, options=options).folder


def test_generated_armature_verifies(arm3_armature):
    report = run_checks(arm3_armature)  # random armature, compiled C and Pinocchio's
    assert report.passed, [c.id for c in report.checks if not c.passed]
    by_id = {c.id: c for c in report.checks}
    assert "fd_vs_aba" in by_id and "yt_vs_rnea" in by_id


def test_base_parameters_absorb_collinear_armature(arm3_armature, generated_root, rng):
    """arm3: joint1 turns about the fixed world z axis through the turntable's origin, so
    its armature column a_1 e_1 is the turntable's Izz column; joint2's axis meets joint1's
    at a right angle, so link1's Iyy (about joint2's axis) has the column a_2 e_2; joint3's
    armature is a new direction. The QR finds exactly that."""
    im = ident_model(load(arm3_armature))
    plain = ident_model(
        load(
            derive(
                ARM3_URDF,
                out=generated_root / "arm3_vc",
                options=DeriveOptions(friction=("viscous", "coulomb")),
            )
        )
    )
    n, names = im.nv, list(im.names)
    assert len(im.base_names) == len(plain.base_names) + 1
    q = rng.uniform(-np.pi, np.pi, (40, n))
    dq, ddq = rng.uniform(-2, 2, (2, 40, n))
    W = im.stack(q, dq, ddq)
    for arm, body in (("joint1.Ia", "turntable.Izz"), ("joint2.Ia", "link1.Iyy")):
        d = np.zeros(len(names))
        d[names.index(arm)], d[names.index(body)] = 1.0, -1.0
        np.testing.assert_allclose(W @ d, 0.0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(im.K @ d, 0.0, rtol=0, atol=1e-12)
    assert "joint3.Ia" in im.base_names
    # noise-free data with a known armature: K θ is recovered, and I_a,3 itself
    theta = im.theta_urdf.copy()
    ia = np.array([0.07, 0.3, 0.12])
    for j, joint in enumerate(("joint1", "joint2", "joint3")):
        theta[names.index(f"{joint}.Ia")] = ia[j]
        theta[names.index(f"{joint}.fv")] = 0.4 + 0.1 * j
    est = ols(W[:, list(im.columns)], W @ theta, n)
    np.testing.assert_allclose(est.theta, im.K @ theta, rtol=1e-8, atol=1e-10)
    arm = armature_estimates(im, est, theta)
    assert [arm[j]["separable"] for j in ("joint1", "joint2", "joint3")] == [False, False, True]
    assert arm["joint1"]["value"] is None and arm["joint1"]["base"]
    np.testing.assert_allclose(arm["joint3"]["value"], ia[2], rtol=0, atol=1e-9)
    assert arm["joint3"]["std"] >= 0


def test_ur5_armature_base_parameters():
    """UR5: the shoulder pan's and shoulder lift's armatures are absorbed (the same two
    geometric reasons), the four others are base parameters of their own."""
    tree = load_tree(ROBOTS["ur5"]())
    ranks, names = [], None
    for kinds in (("viscous",), KINDS):
        sym = build_model(tree, friction=kinds)
        base = base_parameters(sym.regressor, tree.nv, list(sym.param_names), position_range(tree))
        ranks.append(base.rank)
        names = base.names
    assert ranks[1] == ranks[0] + 4
    alone = {b for b in names if b.endswith(".Ia") and " " not in b}
    assert alone == {
        f"{j}.Ia" for j in ("elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
    }


def test_pinocchio_armature_reference_is_independent():
    """Pinocchio's rnea adds I_a q̈ (the reference the tests above rely on)."""
    model = pin.buildModelFromUrdf(str(ARM3_URDF))
    data = model.createData()
    q, v, a = np.array([0.3, 0.2, -0.4]), np.array([0.5, -0.3, 0.2]), np.array([1.0, 2, -1])
    t0 = pin.rnea(model, data, q, v, a).copy()
    model.armature = np.array([0.1, 0.2, 0.3])
    data = model.createData()
    np.testing.assert_allclose(
        pin.rnea(model, data, q, v, a) - t0, model.armature * a, rtol=0, atol=1e-12
    )
