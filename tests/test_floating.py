"""Floating-base robots (``--root free-flyer``) against Pinocchio's free-flyer model.

Every reference is Pinocchio's ``buildModelFromUrdf(path, JointModelFreeFlyer())``: rnea,
crba, computeCoriolisMatrix, computeGeneralizedGravity, aba, and ``pin.integrate`` for the
finite differences of M along a motion. States are seeded, with random unit quaternions.
"""

from __future__ import annotations

import ctypes
import json
import shutil
import subprocess

import numpy as np
import pinocchio as pin
import pytest

from armdyn.derive import DeriveOptions, OptionError, build_model, derive, load, load_tree
from armdyn.derive.floating import QUAT_STATUS, QUAT_TOL
from armdyn.derive.params import random_configurations
from armdyn.derive.verify import run_checks
from armdyn.derive.verify_report import format_report
from helpers import ARM3_URDF, example_robot_urdf, run_armdyn

TOL = 1e-9
"""Relative tolerance of every identity (relative to the largest reference entry)."""
FD_TOL = 1e-6
"""Relative tolerance of Ṁ by central differences (h = 1e-5: truncation ~1e-10)."""

FLOATING_ROBOTS = [  # (id, URDF file, inertia check)
    pytest.param("solo12", "solo12.urdf", id="solo12"),
    pytest.param("anymal", "anymal.urdf", id="anymal", marks=pytest.mark.slow),
    pytest.param("go1", "go1.urdf", id="go1", marks=pytest.mark.slow),
    pytest.param("talos_full", "talos_full_v2.urdf", id="talos_full", marks=pytest.mark.slow),
    pytest.param("icub", "icub.urdf", id="icub", marks=pytest.mark.slow),
]

_folders: dict[str, object] = {}


def _derived(tmp_path_factory, key: str, urdf) -> object:
    """The robot derived once per session with a free-flyer root (--inertia-check warn:
    vendor files have placeholder inertias, which Pinocchio keeps too)."""
    if key not in _folders:
        out = tmp_path_factory.mktemp(f"floating-{key}")
        _folders[key] = derive(
            urdf, out=out, options=DeriveOptions(root="free-flyer", inertia="warn")
        ).folder
    return _folders[key]


def _pinocchio(urdf):
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    return model, model.createData()


def _sym(M: np.ndarray) -> np.ndarray:
    return np.triu(M) + np.triu(M, 1).T


def _rel(got: np.ndarray, ref: np.ndarray) -> float:
    return float(np.abs(got - ref).max() / max(1.0, np.abs(ref).max()))


@pytest.mark.parametrize(("key", "file_name"), FLOATING_ROBOTS)
def test_free_flyer_matches_pinocchio(key, file_name, tmp_path_factory):
    urdf = example_robot_urdf(file_name)
    model = load(_derived(tmp_path_factory, key, urdf))
    pm, pd = _pinocchio(urdf)
    assert (model.root, model.nq, model.nv) == ("free-flyer", pm.nq, pm.nv)
    assert model.joint_names == list(pm.names)[1:]
    tree = load_tree(urdf, inertia="warn", root="free-flyer")
    rng = np.random.default_rng(20261216)
    theta = model.theta
    for q in random_configurations(tree, rng, 5):
        assert abs(np.linalg.norm(q[3:7]) - 1.0) < 1e-15
        dq, v, a = rng.uniform(-2.0, 2.0, (3, model.nv))
        assert np.abs(v - dq).max() > 0.1  # v_r != v: the Slotine–Li case
        tau = pin.rnea(pm, pd, q, dq, a)
        assert _rel(model.regressor(q, dq, dq, a) @ theta, tau) <= TOL
        M = _sym(pin.crba(pm, pd, q))
        assert _rel(model.mass_matrix(q), M) <= TOL
        C = pin.computeCoriolisMatrix(pm, pd, q, dq)
        G = pin.computeGeneralizedGravity(pm, pd, q)
        ref = M @ a + C @ v + G
        assert _rel(model.regressor(q, dq, v, a) @ theta, ref) <= TOL
        assert _rel(model.torque(q, dq, v, a), ref) <= TOL
        assert _rel(model.coriolis(q, dq), C) <= TOL
        assert _rel(model.gravity(q), G) <= TOL
        h = 1e-5  # Ṁ by central differences along the motion, on Pinocchio's manifold
        Mdot = (
            model.mass_matrix(pin.integrate(pm, q, h * dq))
            - model.mass_matrix(pin.integrate(pm, q, -h * dq))
        ) / (2 * h)
        N = Mdot - 2 * model.coriolis(q, dq)
        assert np.abs(N + N.T).max() / max(1.0, np.abs(M).max()) <= FD_TOL
        ddq = pin.aba(pm, pd, q, dq, tau)  # compared through M: cond(M) is 1.3e11 on iCub
        assert _rel(M @ model.forward_dynamics(q, dq, tau), M @ ddq) <= TOL


@pytest.mark.parametrize(("key", "file_name"), FLOATING_ROBOTS)
def test_verify_passes_on_a_free_flyer_folder(key, file_name, tmp_path_factory):
    folder = _derived(tmp_path_factory, key, example_robot_urdf(file_name))
    report = run_checks(folder, n_states=5)
    assert report.passed, format_report(report)
    ids = [c.id for c in report.checks]
    assert "christoffel" not in ids  # no such identity with the base twist in the base frame
    for check_id in ("m_vs_crba", "skew", "yt_vs_pinocchio", "yt_vs_rnea", "fd_vs_aba", "stale"):
        assert check_id in ids
    for check_id in ("m_vs_crba", "yt_vs_pinocchio", "yt_vs_rnea", "skew"):
        assert report.check(check_id).error <= TOL


def test_floating_c_is_not_symmetric_in_its_velocities():
    """Why verify has no Christoffel row for a free-flyer: C(q, x) y != C(q, y) x."""
    urdf = example_robot_urdf("solo12.urdf")
    pm, pd = _pinocchio(urdf)
    rng = np.random.default_rng(3)
    q = pin.randomConfiguration(pm, -np.ones(pm.nq), np.ones(pm.nq))
    x, y = rng.uniform(-2.0, 2.0, (2, pm.nv))
    gap = pin.computeCoriolisMatrix(pm, pd, q, x) @ y - pin.computeCoriolisMatrix(pm, pd, q, y) @ x
    assert np.abs(gap).max() > 1e-2


@pytest.fixture(scope="module")
def small_floating(tmp_path_factory):
    """example-robot-data's TwoDofs (a 1 kg base, two joints) with a floating base, base
    parameters and friction: quick to derive. (arm3 floats badly: its base link is massless,
    so the base's yaw and joint 1 move the same, and M is singular.)"""
    out = tmp_path_factory.mktemp("small-floating")
    options = DeriveOptions(root="free-flyer", params="base", friction=("viscous", "coulomb"))
    return derive(example_robot_urdf("TwoDofs.urdf"), out=out, options=options).folder


def test_base_parameters_and_friction_with_a_floating_base(small_floating):
    model = load(small_floating)
    assert (model.nq, model.nv) == (9, 8)
    friction = [name for name in model.param_names if name.endswith((".fv", ".fc"))]
    assert friction == [f"{j}.{k}" for j in model.joint_names[1:] for k in ("fv", "fc")]
    report = run_checks(small_floating, n_states=5)
    assert report.passed, format_report(report)
    # the friction columns act on the joints only, never on the base's six velocities
    rng = np.random.default_rng(5)
    urdf = example_robot_urdf("TwoDofs.urdf")
    tree = load_tree(urdf, root="free-flyer")
    q = random_configurations(tree, rng, 1)[0]
    dq, v, a = rng.uniform(-2.0, 2.0, (3, 8))
    Y = model.regressor(q, dq, v, a)
    F = Y[:, -len(friction) :]
    assert np.all(F[:6] == 0.0)
    np.testing.assert_allclose(F[6:, 0::2], np.diag(dq[6:]), rtol=0, atol=0)
    # base parameters reproduce Pinocchio's dynamics with the URDF's inertias
    pm, pd = _pinocchio(urdf)
    theta = model.theta.copy()
    theta[-len(friction) :] = 0.0
    tau = pin.rnea(pm, pd, q, dq, a)
    assert _rel(model.regressor(q, dq, dq, a) @ theta, tau) <= TOL


def test_manifest_and_header_record_the_root(small_floating):
    doc = json.loads((small_floating / "manifest.json").read_text())
    assert (doc["root"], doc["nq"], doc["nv"]) == ("free-flyer", 9, 8)
    assert doc["options"]["root"] == "free-flyer"
    assert doc["layouts"]["q"] == [9] and doc["layouts"]["dq"] == [8]
    assert doc["joints"][0]["name"] == "root_joint" and doc["joints"][0]["type"] == "free-flyer"
    assert "--root free-flyer" in doc["command"]
    header = (small_floating / f"{doc['name']}.h").read_text()
    assert f"#define {doc['name'].upper()}_NQ 9" in header
    assert f"#define {doc['name'].upper()}_NV 8" in header


def test_a_fixed_manifest_without_root_reads_as_fixed(tmp_path):
    from armdyn.derive import Manifest

    folder = derive(ARM3_URDF, out=tmp_path).folder
    doc = json.loads((folder / "manifest.json").read_text())
    assert (doc["root"], doc["nq"]) == ("fixed", 3)
    del doc["root"], doc["nq"]  # as written before roots existed
    m = Manifest.from_dict(doc)
    assert (m.root, m.nq, m.nv) == ("fixed", 3, 3)


@pytest.mark.parametrize("binding", ["extension", "ctypes"])
@pytest.mark.parametrize(
    "scale", [0.0, 0.999, 1.001, float("nan")], ids=["zero", "short", "long", "nan"]
)
def test_a_quaternion_off_unit_norm_is_refused(small_floating, scale, binding, monkeypatch):
    monkeypatch.setenv("ARMDYN_BINDING", binding)
    model = load(small_floating)
    q = np.zeros(model.nq)
    q[6] = 1.0  # identity
    q[3:7] *= scale
    zeros = np.zeros(model.nv)
    if np.isnan(scale):  # non-finite inputs are refused before the C runs
        with pytest.raises(OptionError, match="non-finite"):
            model.gravity(q)
        return
    for call in (
        lambda: model.gravity(q),
        lambda: model.mass_matrix(q),
        lambda: model.coriolis(q, zeros),
        lambda: model.regressor(q, *[zeros] * 3),
        lambda: model.torque(q, *[zeros] * 3),
        lambda: model.forward_dynamics(q, zeros, zeros),
    ):
        with pytest.raises(OptionError, match=r"base quaternion q\[3:7\].*squared norm"):
            call()
    with pytest.raises(OptionError, match="regressor_batch sample 1"):
        good = q.copy()
        good[3:7] = [0.0, 0.0, 0.0, 1.0]
        model.regressor_batch(np.stack([good, q]), *[np.zeros((2, model.nv))] * 3)


def test_the_c_returns_the_quaternion_status_and_writes_nothing(small_floating):
    model = load(small_floating)
    fn = getattr(model.library, model.manifest.c_api["gravity"])
    fn.argtypes = [ctypes.c_void_p] * 3
    fn.restype = ctypes.c_int
    G = np.full(model.nv, 7.0)
    q = np.zeros(model.nq)
    q[6] = 1.0 + 2 * QUAT_TOL  # squared norm 1 + 4e-6 + ...: refused
    assert fn(q.ctypes.data, model.theta.ctypes.data, G.ctypes.data) == QUAT_STATUS
    assert np.all(G == 7.0)
    q[6] = 1.0 + 0.25 * QUAT_TOL  # within tolerance: accepted, the rotation of q / |q|
    assert fn(q.ctypes.data, model.theta.ctypes.data, G.ctypes.data) == 0
    q1 = q.copy()
    q1[3:7] /= np.linalg.norm(q1[3:7])
    np.testing.assert_allclose(G, model.gravity(q1), rtol=0, atol=1e-12)


def test_options_of_the_root_are_checked():
    with pytest.raises(OptionError, match="--root.*choose fixed or free-flyer"):
        DeriveOptions(root="floating")
    with pytest.raises(OptionError, match="--derivatives.*free-flyer"):
        DeriveOptions(root="free-flyer", derivatives=True)
    with pytest.raises(OptionError, match="--root"):
        load_tree(ARM3_URDF, root="free")
    tree = load_tree(ARM3_URDF, root="free-flyer")
    with pytest.raises(OptionError, match="fd_method.*ltl"):
        build_model(tree, fd_method="aba")


def test_symbolic_api_shapes():
    tree = load_tree(ARM3_URDF, root="free-flyer")
    assert (tree.nq, tree.nv, tree.joint_names[0]) == (10, 9, "root_joint")
    assert tree.dof_parents == [-1, 0, 1, 2, 3, 4, 5, 6, 7]
    sym = build_model(tree)
    assert sym.regressor.size_in(0) == (10, 1) and sym.regressor.size_in(1) == (9, 1)
    assert sym.regressor.size_out(0) == (9, 40)
    assert sym.mass_matrix.size_out(0) == (9, 9)


def test_fixed_stays_the_default(tmp_path):
    assert DeriveOptions().root == "fixed"
    assert load_tree(ARM3_URDF).root == "fixed"
    assert "--root" not in derive(ARM3_URDF, out=tmp_path).command


def test_cli_derive_and_verify_a_free_flyer(tmp_path):
    urdf = example_robot_urdf("TwoDofs.urdf")
    out = tmp_path / "gen"
    proc = run_armdyn("derive", str(urdf), "--root", "free-flyer", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "free-flyer base + 2 joints (nq 9, nv 8)" in proc.stdout
    proc = run_armdyn("verify", str(urdf), "--root", "free-flyer", "--states", "3")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "all checks passed" in proc.stdout
    proc = run_armdyn(
        "derive", str(urdf), "--root", "free-flyer", "--derivatives", "--out", str(out)
    )
    assert proc.returncode != 0 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_verify_flags_an_arm_floated_by_mistake():
    """arm3's root link is massless: floating it makes the base's yaw and joint 1 the same
    motion, M singular; verify fails its positive-definiteness row (fixed is the right root)."""
    report = run_checks(ARM3_URDF, n_states=3, options=DeriveOptions(root="free-flyer"))
    assert not report.check("m_positive_definite").passed
    assert report.check("yt_vs_pinocchio").passed  # the model is Pinocchio's, just singular


def test_the_free_flyer_c_compiles_without_warnings(small_floating, tmp_path):
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc is not installed")
    name = json.loads((small_floating / "manifest.json").read_text())["name"]
    proc = subprocess.run(
        [
            gcc,
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-c",
            str(small_floating / f"{name}.c"),
            "-o",
            str(tmp_path / "x.o"),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr


def test_simulate_and_identify_refuse_a_free_flyer_folder(small_floating):
    """They drive fixed-base arms: a floating folder gets one clear line, not a size error."""
    from armdyn.identify.errors import ModelError
    from armdyn.identify.source import load_model
    from armdyn.sim.errors import ScenarioError
    from armdyn.sim.scenario import load_scenario, runs

    with pytest.raises(ModelError, match="free-flyer base"):
        load_model(small_floating)
    with pytest.raises(ScenarioError, match="free-flyer base.*without --root"):
        runs(load_scenario("paper-cos"), load(small_floating))


def test_armature_with_a_floating_base_matches_pinocchio():
    """Armature columns act on the joints only: Pinocchio's model.armature has zeros on the
    base's six velocities, and verify (which sets it) passes, M = crba included."""
    from armdyn.derive.verify import run_checks

    options = DeriveOptions(root="free-flyer", friction=("viscous", "armature"))
    report = run_checks(example_robot_urdf("TwoDofs.urdf"), n_states=4, options=options)
    assert report.passed, [c for c in report.checks if not c.passed]
    assert report.check("m_vs_crba").error <= 1e-12


def test_a_bad_quaternion_in_a_later_thread_block_is_named(small_floating):
    model = load(small_floating)
    q = np.zeros((9, model.nq))
    q[:, 6] = 1.0
    q[7, 3:7] = [0.5, 0.0, 0.0, 0.5]  # squared norm 0.5, in the third of three blocks
    with pytest.raises(OptionError, match="regressor_batch sample 7"):
        model.regressor_batch(q, *[np.zeros((9, model.nv))] * 3, threads=3)
