"""Exact derivatives: ``NAME_torque_derivatives``, ``NAME_rnea_derivatives`` and
``NAME_forward_dynamics_derivatives`` against Pinocchio's ``computeRNEADerivatives`` /
``computeABADerivatives`` and central finite differences of the generated C, at seeded random
states.

Finite differences: central, h = 1e-6. Their error is the truncation h²/6 |f'''| (about 1e-13
for these smooth trigonometric functions) plus the rounding ε |f| / h (about 2e-10 |f| with
ε = 2.2e-16), so 1e-6 relative to the largest entry leaves a wide margin while any wrong
entry (an error of order 1) fails. Complex steps are not available: the C takes doubles.
"""

from __future__ import annotations

import importlib.metadata
import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from armdyn.derive.errors import OptionError
from armdyn.derive.loader import load
from armdyn.derive.pipeline import DeriveOptions, derive
from armdyn.derive.reader import load_tree
from armdyn.derive.reference import pinocchio_reference
from armdyn.derive.regressor import build_model
from armdyn.derive.verify import random_states
from helpers import ARM3_URDF, ROOT, example_robot_urdf

H = 1e-6
FD_REL = 1e-6  # finite differences, relative to the largest entry (module docstring)
PIN_REL = 1e-9  # Pinocchio, relative to the largest entry
FRICTION = ("viscous", "coulomb")
_folders: dict[tuple, object] = {}


def _urdf(robot: str):
    return (
        ARM3_URDF
        if robot == "arm3"
        else example_robot_urdf(f"{robot}.urdf" if robot == "panda" else "ur5_robot.urdf")
    )


def _model(robot: str, tmp_root, **options):
    key = (robot, tuple(sorted(options.items())))
    if key not in _folders:
        opts = DeriveOptions(derivatives=True, **options)
        _folders[key] = load(derive(_urdf(robot), out=tmp_root / str(len(_folders)), options=opts))
    return _folders[key]


@pytest.fixture(scope="module")
def tmp_root(tmp_path_factory):
    return tmp_path_factory.mktemp("derivatives")


ROBOTS = ["arm3", "ur5", pytest.param("panda", marks=pytest.mark.slow)]


def _close(got, want, rel):
    np.testing.assert_allclose(got, want, rtol=0, atol=rel * max(1.0, np.abs(want).max()))


def _rnea_derivatives(ref, q, dq, a):
    pin.computeRNEADerivatives(ref.model, ref.data, ref.config(q), dq, a)
    M = ref.data.M
    return ref.data.dtau_dq.copy(), ref.data.dtau_dv.copy(), np.triu(M) + np.triu(M, 1).T


def _aba_derivatives(ref, q, dq, tau):
    pin.computeABADerivatives(ref.model, ref.data, ref.config(q), dq, tau)
    Minv = ref.data.Minv
    return ref.data.ddq_dq.copy(), ref.data.ddq_dv.copy(), np.triu(Minv) + np.triu(Minv, 1).T


def _central(f, x, k):
    e = np.zeros_like(x)
    e[k] = H
    return (f(x + e) - f(x - e)) / (2 * H)


def _jacobian(f, x):
    """Central-difference Jacobian of f at x, column by column."""
    return np.column_stack([_central(f, x, k) for k in range(len(x))])


@pytest.mark.parametrize("robot", ROBOTS)
def test_torque_derivatives_equal_pinocchio(robot, tmp_root):
    """At v = q̇: ∂τ/∂q = dtau_dq, ∂τ/∂q̇ + ∂τ/∂v = dtau_dv, ∂τ/∂a = M; ∂τ/∂v = C for v ≠ q̇."""
    model = _model(robot, tmp_root)
    ref = pinocchio_reference(_urdf(robot))
    for q, dq, v, a in random_states(load_tree(_urdf(robot)), 8, seed=21):
        d_q, d_dq, d_v, d_a = model.torque_derivatives(q, dq, dq, a)
        r_q, r_v, r_a = _rnea_derivatives(ref, q, dq, a)
        _close(d_q, r_q, PIN_REL)
        _close(d_dq + d_v, r_v, PIN_REL)
        _close(d_a, r_a, PIN_REL)
        for got, want in zip(model.rnea_derivatives(q, dq, a), (r_q, r_v, r_a), strict=True):
            _close(got, want, PIN_REL)  # NAME_rnea_derivatives: Pinocchio's triple itself
        _, _, d_v, _ = model.torque_derivatives(q, dq, v, a)
        _close(d_v, ref.coriolis(q, dq), PIN_REL)


@pytest.mark.parametrize("robot", ROBOTS)
def test_forward_dynamics_derivatives_equal_pinocchio(robot, tmp_root):
    model = _model(robot, tmp_root)
    ref = pinocchio_reference(_urdf(robot))
    rng = np.random.default_rng(22)
    for q, dq, _v, _a in random_states(load_tree(_urdf(robot)), 8, seed=23):
        tau = rng.uniform(-5.0, 5.0, model.nv)
        ddq, f_q, f_dq, f_tau = model.forward_dynamics_derivatives(q, dq, tau)
        a_q, a_v, a_tau = _aba_derivatives(ref, q, dq, tau)
        _close(ddq, ref.aba(q, dq, tau), PIN_REL)
        _close(f_q, a_q, PIN_REL)
        _close(f_dq, a_v, PIN_REL)
        _close(f_tau, a_tau, PIN_REL)


@pytest.mark.parametrize("robot", ["arm3", pytest.param("ur5", marks=pytest.mark.slow)])
def test_derivatives_equal_central_differences(robot, tmp_root):
    """Every block against differences of the compiled torque and forward dynamics, with
    friction (its ∂/∂q̇ included) and v ≠ q̇."""
    model = _model(robot, tmp_root, friction=FRICTION)
    rng = np.random.default_rng(24)
    theta = model.theta.copy()
    theta[-2 * model.nv :] = rng.uniform(0.1, 1.0, 2 * model.nv)
    for q, dq, v, a in random_states(load_tree(_urdf(robot)), 4, seed=25):
        got = model.torque_derivatives(q, dq, v, a, theta)
        args = [q, dq, v, a]
        for k, block in enumerate(got):

            def tau_of(x, k=k, args=args):
                return model.torque(*[x if j == k else args[j] for j in range(4)], theta)

            _close(block, _jacobian(tau_of, args[k]), FD_REL)
        # rnea_derivatives: τ(q, q̇, q̇, q̈), so q̇ moves v too
        rnea_args = [q, dq, a]
        for k, block in enumerate(model.rnea_derivatives(q, dq, a, theta)):

            def rnea_of(x, k=k, rnea_args=rnea_args):
                q_, dq_, a_ = [x if j == k else rnea_args[j] for j in range(3)]
                return model.torque(q_, dq_, dq_, a_, theta)

            _close(block, _jacobian(rnea_of, rnea_args[k]), FD_REL)
        tau = rng.uniform(-5.0, 5.0, model.nv)
        ddq, *blocks = model.forward_dynamics_derivatives(q, dq, tau, theta)
        fargs = [q, dq, tau]
        for k, block in enumerate(blocks):

            def fd_of(x, k=k, fargs=fargs):
                return model.forward_dynamics(*[x if j == k else fargs[j] for j in range(3)], theta)

            _close(block, _jacobian(fd_of, fargs[k]), FD_REL)
        _close(ddq, model.forward_dynamics(q, dq, tau, theta), 1e-14)


def test_base_parameters(tmp_root):
    """θ_b: the same derivatives as the URDF's standard θ (Pinocchio)."""
    model = _model("arm3", tmp_root, params="base")
    ref = pinocchio_reference(_urdf("arm3"))
    for q, dq, _v, a in random_states(load_tree(_urdf("arm3")), 4, seed=26):
        d_q, d_dq, d_v, _ = model.torque_derivatives(q, dq, dq, a)
        r_q, r_v, _ = _rnea_derivatives(ref, q, dq, a)
        _close(d_q, r_q, PIN_REL)
        _close(d_dq + d_v, r_v, PIN_REL)
        tau = ref.rnea(q, dq, a)
        _, f_q, f_dq, f_tau = model.forward_dynamics_derivatives(q, dq, tau)
        a_q, a_v, a_tau = _aba_derivatives(ref, q, dq, tau)
        for got, want in ((f_q, a_q), (f_dq, a_v), (f_tau, a_tau)):
            _close(got, want, PIN_REL)


def test_continuous_joints_are_derived_by_angle():
    """Pinocchio's q of a continuous joint is (cos, sin); its derivatives are in the tangent
    space, the angle: armdyn's derivatives by the angle equal them."""
    dist = importlib.metadata.distribution("example-robot-data")
    rel = "double_pendulum_description/urdf/double_pendulum_continuous.urdf"
    found = [f for f in dist.files or [] if str(f).endswith("robots/" + rel)]
    if not found:
        pytest.skip(f"example-robot-data has no {rel}")
    path = dist.locate_file(found[0])
    tree = load_tree(path)
    assert {b.joint_type for b in tree.bodies} == {"continuous"}
    sym = build_model(tree)
    ref = pinocchio_reference(path)
    assert ref.model.nq == 2 * ref.model.nv
    rng = np.random.default_rng(27)
    for q, dq, _v, a in random_states(tree, 4, seed=28):
        d_q, d_dq, d_v, _ = (x.full() for x in sym.torque_derivatives(q, dq, dq, a, sym.theta))
        r_q, r_v, _ = _rnea_derivatives(ref, q, dq, a)
        _close(d_q, r_q, PIN_REL)
        _close(d_dq + d_v, r_v, PIN_REL)
        tau = rng.uniform(-2.0, 2.0, tree.nv)
        _, f_q, f_dq, _ = (
            x.full() for x in sym.forward_dynamics_derivatives(q, dq, tau, sym.theta)
        )
        a_q, a_v, _ = _aba_derivatives(ref, q, dq, tau)
        _close(f_q, a_q, PIN_REL)
        _close(f_dq, a_v, PIN_REL)


def test_pinocchio_route_equals_plain_ad_of_forward_dynamics():
    """−M⁻¹ ∂τ/∂x at a = q̈ is the Jacobian of the q̈ expression itself (CasADi AD)."""
    import casadi as ca

    sym = build_model(load_tree(example_robot_urdf("ur5_robot.urdf")))
    q, dq, tau, theta = sym.forward_dynamics.sx_in()
    ddq = sym.forward_dynamics.call([q, dq, tau, theta])[0]
    plain = ca.Function("plain", [q, dq, tau, theta], [ca.jacobian(ddq, x) for x in (q, dq, tau)])
    rng = np.random.default_rng(29)
    for _ in range(4):
        x = [rng.uniform(-2, 2, sym.nv) for _ in range(3)]
        route = sym.forward_dynamics_derivatives(*x, sym.theta)[1:]
        for got, want in zip(route, plain(*x, sym.theta), strict=True):
            _close(got.full(), want.full(), 1e-10)


def test_without_derivatives_the_loader_names_the_option(derived):
    model = load(derived)
    n = model.nv
    for call in (
        lambda: model.torque_derivatives(*np.zeros((4, n))),
        lambda: model.rnea_derivatives(*np.zeros((3, n))),
        lambda: model.forward_dynamics_derivatives(*np.zeros((3, n))),
    ):
        with pytest.raises(OptionError, match="--derivatives"):
            call()
    assert "torque_derivatives" not in model.manifest.c_api


def test_manifest_layouts_of_several_outputs(tmp_root):
    manifest = _model("arm3", tmp_root).manifest
    n = manifest.nv
    layout = manifest.layouts.entries["forward_dynamics_derivatives"]
    assert [name for name, _ in layout.outputs] == ["ddq", "ddq_dq", "ddq_ddq", "ddq_dtau"]
    assert manifest.output_shapes("forward_dynamics_derivatives") == [(n,)] + [(n, n)] * 3
    assert manifest.output_shapes("torque_derivatives") == [(n, n)] * 4
    assert manifest.output_shapes("rnea_derivatives") == [(n, n)] * 3
    assert manifest.layouts.entries["rnea_derivatives"].inputs == ("q", "dq", "ddq", "theta")
    assert manifest.layouts.inputs["ddq"] == n
    assert "regressor" in manifest.layouts.entries["torque_derivatives"].note  # dτ/dθ is Y
    assert manifest.layouts.entries["forward_dynamics"].shapes == [(n,)]
    assert manifest.layouts.inputs["tau"] == n
    assert manifest.options.derivatives is True
    assert manifest.command.endswith(" --derivatives")
    assert manifest.c_files.parts == 5
    doc = json.loads((manifest.folder / "manifest.json").read_text())  # as written
    assert doc["layouts"]["ddq"] == [n] and doc["layouts"]["forward_dynamics"]["shape"] == [n]
    assert [o["name"] for o in doc["layouts"]["forward_dynamics_derivatives"]["outputs"]] == [
        "ddq",
        "ddq_dq",
        "ddq_ddq",
        "ddq_dtau",
    ]
    out = tuple(np.empty(s) for s in manifest.output_shapes("torque_derivatives"))
    model = _model("arm3", tmp_root)
    got = model.torque_derivatives(*np.ones((4, n)), out=out)
    assert all(g is o for g, o in zip(got, out, strict=True))


def test_derivatives_option_is_typed():
    with pytest.raises(OptionError, match="--derivatives"):
        DeriveOptions(derivatives="yes")
    opts = DeriveOptions(derivatives=True)
    assert DeriveOptions.from_dict(opts.as_dict()) == opts
    assert DeriveOptions.from_dict({**DeriveOptions().as_dict()}).derivatives is False
    assert "--derivatives" not in DeriveOptions().command_flags()


def test_cli_flag(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "armdyn",
            "derive",
            str(ARM3_URDF),
            "--out",
            str(tmp_path),
            "--derivatives",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "arm3_forward_dynamics_derivatives" in proc.stdout
    assert "arm3_torque_derivatives" in (tmp_path / "arm3" / "arm3.h").read_text()
