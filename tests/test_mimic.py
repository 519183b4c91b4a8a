"""Mimic joints as constraints (``--mimic couple``) against Pinocchio's mimic model.

Two independent references: Pinocchio's own mimic model (``buildModelFromUrdf(path,
mimic=True)``: rnea returns the reduced τ_r = Gᵀ τ, crba M_r = Gᵀ M G; its aba refuses mimic
joints), and the chain rule on armdyn's and Pinocchio's full models (every joint
independent) with a map G written out by hand here. States are seeded.
"""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from armdyn.derive import (
    DeriveOptions,
    OptionError,
    URDFError,
    build_model,
    derive,
    load,
    load_tree,
)
from armdyn.derive.pipeline import build_symbolic
from armdyn.derive.verify import run_checks
from helpers import ARM3_URDF, example_robot_urdf, run_armdyn

TOL = 1e-9
"""Relative tolerance (to the largest reference entry, at least 1)."""

_LINK = """  <link name="{n}">
    <inertial><origin xyz="{cx} 0.02 0.1" rpy="0.1 0.2 0.3"/><mass value="{m}"/>
      <inertia ixx="0.02" ixy="0.001" ixz="0.002" iyy="0.03" iyz="0.003" izz="0.025"/>
    </inertial>
  </link>"""


def _joint(
    name: str, parent: str, child: str, axis: str = "0 0 1", mimic=None, jtype: str = "revolute"
) -> str:
    tag = (
        ""
        if mimic is None
        else (f'\n    <mimic joint="{mimic[0]}" multiplier="{mimic[1]}" offset="{mimic[2]}"/>')
    )
    limit = (
        "" if jtype == "fixed" else ('\n    <limit lower="-2" upper="2" effort="10" velocity="3"/>')
    )
    return (
        f'  <joint name="{name}" type="{jtype}">\n'
        f'    <parent link="{parent}"/><child link="{child}"/>\n'
        f'    <origin xyz="0.05 0 0.3" rpy="0.3 -0.2 0.1"/><axis xyz="{axis}"/>{limit}{tag}\n'
        f'    <dynamics damping="0.2" friction="0.1"/>\n  </joint>'
    )


def _robot(name: str, joints: list[str], links: list[str]) -> str:
    body = "\n".join(_LINK.format(n=n, m=1 + 0.3 * k, cx=0.05 * k) for k, n in enumerate(links))
    return (
        f'<robot name="{name}">\n  <link name="base"/>\n{body}\n'
        + "\n".join(joints)
        + "\n</robot>\n"
    )


def _arm(j4_mimic=None, j3_mimic=("j2", -0.5, 0.1), j4_type="revolute") -> str:
    """j0 .. j4 in a chain; j3 mimics j2 (multiplier -0.5, offset 0.1); j4 is independent
    below the follower unless ``j4_mimic``."""
    return _robot(
        "mimic_arm",
        [
            _joint("j0", "base", "l0"),
            _joint("j1", "l0", "l1"),
            _joint("j2", "l1", "l2", axis="0 1 0"),
            _joint("j3", "l2", "l3", axis="1 0 0", mimic=j3_mimic),
            _joint("j4", "l3", "l4", axis="0 1 1", mimic=j4_mimic, jtype=j4_type),
        ],
        ["l0", "l1", "l2", "l3", "l4"],
    )


def _reversed() -> str:
    """jA mimics jB2 (multiplier 0.7, offset 0.05), a joint that comes after it in q."""
    return _robot(
        "reversed",
        [
            _joint("j0", "base", "l0"),
            _joint("jA", "l0", "la", axis="0 1 0", mimic=("jB2", 0.7, 0.05)),
            _joint("jA2", "la", "la2"),
            _joint("jB", "l0", "lb", axis="1 0 0"),
            _joint("jB2", "lb", "lb2", axis="0 1 0"),
        ],
        ["l0", "la", "la2", "lb", "lb2"],
    )


def _branch() -> str:
    """Two branches off l0: jA -> jA2 and jB -> jB2, with jB2 mimicking jA (multiplier 1.5,
    offset -0.2): M_r couples jA with jB, which are not ancestors of each other."""
    return _robot(
        "branch",
        [
            _joint("j0", "base", "l0"),
            _joint("jA", "l0", "la", axis="0 1 0"),
            _joint("jA2", "la", "la2"),
            _joint("jB", "l0", "lb", axis="1 0 0"),
            _joint("jB2", "lb", "lb2", axis="0 1 0", mimic=("jA", 1.5, -0.2)),
        ],
        ["l0", "la", "la2", "lb", "lb2"],
    )


# Full coordinates of each robot's reduced ones, q = G q_r + o, written out by hand.
_G_ARM = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, -0.5, 0], [0, 0, 0, 1.0]])
_O_ARM = np.array([0, 0, 0, 0.1, 0])
_G_CHAIN = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, -0.5], [0, 0, -1.0]])
_O_CHAIN = np.array([0, 0, 0, 0.1, 2 * 0.1 - 0.3])  # q4 = 2 q3 - 0.3 = -q2 - 0.1
_G_BRANCH = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [0, 1.5, 0, 0.0]])
_O_BRANCH = np.array([0, 0, 0, 0, -0.2])
_G_REVERSED = np.array([[1, 0, 0, 0], [0, 0, 0, 0.7], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
_O_REVERSED = np.array([0, 0.05, 0, 0, 0])


@pytest.fixture(scope="module")
def urdfs(tmp_path_factory):
    """The small robots' URDF files, and the chain resolved by hand into one mimic."""
    folder = tmp_path_factory.mktemp("mimic")
    texts = {
        "offset": _arm(),
        "chain": _arm(j4_mimic=("j3", 2.0, -0.3)),
        "chain_resolved": _arm(j4_mimic=("j2", -1.0, -0.1)),
        "branch": _branch(),
        "reversed": _reversed(),
        "continuous": _arm()
        .replace('"j2" type="revolute"', '"j2" type="continuous"')
        .replace('"j3" type="revolute"', '"j3" type="continuous"'),
    }
    paths = {}
    for key, text in texts.items():
        paths[key] = folder / f"{key}.urdf"
        paths[key].write_text(text)
    paths["panda"] = example_robot_urdf("panda.urdf")
    return paths


def _panda_map() -> tuple[np.ndarray, np.ndarray]:
    G = np.zeros((9, 8))
    G[:8, :8] = np.eye(8)
    G[8, 7] = 1.0  # panda_finger_joint2 mimics panda_finger_joint1, multiplier 1, offset 0
    return G, np.zeros(9)


def _maps(key: str):
    return {
        "offset": (_G_ARM, _O_ARM),
        "chain": (_G_CHAIN, _O_CHAIN),
        "branch": (_G_BRANCH, _O_BRANCH),
        "reversed": (_G_REVERSED, _O_REVERSED),
    }.get(key) or _panda_map()


def _sym(M: np.ndarray) -> np.ndarray:
    return np.triu(M) + np.triu(M, 1).T


def _rel(got, ref) -> float:
    ref = np.asarray(ref, dtype=float)
    got = np.asarray(got, dtype=float).reshape(ref.shape)  # a DM column is (n, 1)
    return float(np.abs(got - ref).max() / max(1.0, np.abs(ref).max()))


def _states(rng, n: int, count: int = 5):
    return [tuple(rng.uniform(-1.5, 1.5, n) for _ in range(4)) for _ in range(count)]


@pytest.mark.parametrize("key", ["offset", "branch", "panda"])
def test_coupled_model_matches_pinocchios_mimic_model(key, urdfs, rng):
    """Y_r θ = rnea, M_r = crba, g_r = gravity of Pinocchio's mimic model; q̈ solves
    Pinocchio's M_r q̈ = τ_r − rnea(q, q̇, 0) (its aba has no mimic joints)."""
    tree = load_tree(urdfs[key], mimic="couple")
    sym = build_model(tree)
    model = pin.buildModelFromUrdf(str(urdfs[key]), mimic=True)
    assert model.nv == sym.nv == tree.nv - 1
    theta = sym.theta
    for q, dq, _v, a in _states(rng, sym.nv):
        data = model.createData()  # Pinocchio 4.1's crba of a mimic model needs a new Data
        M_ref = _sym(pin.crba(model, data, q))
        tau = pin.rnea(model, model.createData(), q, dq, a)
        assert _rel(np.asarray(sym.regressor(q, dq, dq, a)) @ theta, tau) < TOL
        assert _rel(sym.mass_matrix(q, theta), M_ref) < TOL
        g = pin.computeGeneralizedGravity(model, model.createData(), q)
        assert _rel(np.asarray(sym.gravity(q, theta)).ravel(), g) < TOL
        bias = pin.rnea(model, model.createData(), q, dq, np.zeros_like(dq))
        ddq = np.asarray(sym.forward_dynamics(q, dq, tau, theta)).ravel()
        assert _rel(M_ref @ ddq, M_ref @ np.linalg.solve(M_ref, tau - bias)) < TOL
        np.testing.assert_allclose(ddq, a, rtol=0, atol=1e-8)


@pytest.mark.parametrize("key", ["offset", "chain", "branch", "reversed", "panda"])
def test_coupled_model_is_the_chain_rule_on_the_full_model(key, urdfs, rng):
    """Y_r = Gᵀ Y(G q + o, G q̇, G v, G a), M_r = Gᵀ M G, C_r = Gᵀ C G, τ_r and q̈_r with
    armdyn's full (independent) model and Pinocchio's full model (computeCoriolisMatrix...).
    ``reversed``: a follower before its leader, which Pinocchio's mimic model refuses."""
    G, o = _maps(key)
    coupled = build_model(load_tree(urdfs[key], mimic="couple"))
    full = build_model(load_tree(urdfs[key]))
    np.testing.assert_array_equal(coupled.coupling.G, G)
    np.testing.assert_allclose(coupled.coupling.offset, o, rtol=0, atol=1e-15)
    model = pin.buildModelFromUrdf(str(urdfs[key]))
    theta = coupled.theta
    for q, dq, v, a in _states(rng, coupled.nv):
        qf, dqf, vf, af = G @ q + o, G @ dq, G @ v, G @ a
        Y_ref = G.T @ np.asarray(full.regressor(qf, dqf, vf, af))
        assert _rel(coupled.regressor(q, dq, v, a), Y_ref) < TOL
        assert (
            _rel(
                coupled.mass_matrix(q, theta),
                G.T @ _sym(pin.crba(model, model.createData(), qf)) @ G,
            )
            < TOL
        )
        C_ref = G.T @ pin.computeCoriolisMatrix(model, model.createData(), qf, dqf) @ G
        assert _rel(coupled.coriolis(q, dq, theta), C_ref) < TOL
        tau_ref = G.T @ pin.rnea(model, model.createData(), qf, dqf, af)
        assert _rel(coupled.torque(q, dq, dq, a, theta), tau_ref) < TOL
        # q̈_r for τ_r = v solves M_r q̈_r = τ_r − Gᵀ rnea(q, q̇, 0): through M (backward error)
        M_ref = G.T @ _sym(pin.crba(model, model.createData(), qf)) @ G
        bias = G.T @ pin.rnea(model, model.createData(), qf, dqf, np.zeros_like(qf))
        ddq = np.asarray(coupled.forward_dynamics(q, dq, v, theta)).ravel()
        assert _rel(M_ref @ ddq, v - bias) < TOL


def test_a_chain_of_mimics_resolves_to_the_root_leader(urdfs, rng):
    """j4 mimics j3 (x2, -0.3), which mimics j2 (x-0.5, +0.1): the same as j4 mimicking j2
    with -1 and -0.1, which Pinocchio can build (it refuses the chain itself)."""
    with pytest.raises(ValueError):
        pin.buildModelFromUrdf(str(urdfs["chain"]), mimic=True)
    sym = build_model(load_tree(urdfs["chain"], mimic="couple"))
    follower = {f.joint: f for f in sym.coupling.followers}["j4"]
    assert (follower.leader, follower.mimics) == ("j2", "j3")
    assert follower.multiplier == -1.0 and abs(follower.offset + 0.1) < 1e-15
    model = pin.buildModelFromUrdf(str(urdfs["chain_resolved"]), mimic=True)
    for q, dq, _v, a in _states(rng, sym.nv):
        tau = pin.rnea(model, model.createData(), q, dq, a)
        assert _rel(np.asarray(sym.regressor(q, dq, dq, a)) @ sym.theta, tau) < TOL
        assert (
            _rel(sym.mass_matrix(q, sym.theta), _sym(pin.crba(model, model.createData(), q))) < TOL
        )


def test_a_mimic_across_branches_factors_without_fill_in_outside_its_parents(urdfs):
    """jB2 (below jB) follows jA: M_r[jA, jB] is non-zero, so M_r's elimination tree makes
    jA jB's parent (the kinematic tree would not)."""
    tree = load_tree(urdfs["branch"], mimic="couple")
    assert tree.dof_parents == [-1, 0, 1, 0, 3]
    assert tree.coupling.dof_parents == [-1, 0, 1, 1]


def test_the_generated_c_takes_the_reduced_vectors(urdfs, tmp_path, rng):
    """derive + load: the compiled entry points (and the batch) on the independent joints,
    equal to the CasADi functions; the manifest lists the reduced joints and the coupling."""
    options = DeriveOptions(mimic="couple", friction=("viscous", "coulomb"))
    manifest = derive(urdfs["offset"], out=tmp_path, options=options)
    compiled = load(manifest.folder)
    assert (compiled.nv, compiled.nq) == (4, 4)
    assert compiled.joint_names == ["j0", "j1", "j2", "j4"]
    full = {j.name: j for j in derive(urdfs["offset"], out=tmp_path / "full").joints}
    for j in compiled.manifest.joints:  # the reduced joints' limits: their own (the leaders')
        assert j.limits == full[j.name].limits
    doc = json.loads((manifest.folder / "manifest.json").read_text())
    assert doc["options"]["mimic"] == "couple" and "--mimic couple" in doc["command"]
    assert doc["mimic"]["couplings"] == [
        {"follower": "j3", "leader": "j2", "multiplier": -0.5, "offset": 0.1, "mimics": "j2"}
    ]
    np.testing.assert_array_equal(doc["mimic"]["G"], _G_ARM)
    assert doc["mimic"]["full_joints"] == ["j0", "j1", "j2", "j3", "j4"]
    sym = build_symbolic(load_tree(urdfs["offset"], mimic="couple"), options)
    theta = sym.theta
    states = _states(rng, 4, 3)
    for q, dq, v, a in states:
        for got, want in (
            (compiled.regressor(q, dq, v, a), sym.regressor(q, dq, v, a)),
            (compiled.mass_matrix(q), sym.mass_matrix(q, theta)),
            (compiled.torque(q, dq, v, a), sym.torque(q, dq, v, a, theta)),
            (compiled.forward_dynamics(q, dq, v), sym.forward_dynamics(q, dq, v, theta)),
        ):
            np.testing.assert_allclose(got, np.asarray(want).reshape(got.shape), rtol=0, atol=1e-12)
    Q = [np.stack([s[k] for s in states]) for k in range(4)]
    Y = compiled.regressor_batch(*Q)
    np.testing.assert_allclose(Y[1], compiled.regressor(*states[1]), rtol=0, atol=0)
    with pytest.raises(OptionError, match="expected 4 values"):  # the full q is refused
        compiled.regressor(np.zeros(5), *states[0][1:])


def test_follower_friction_reflects_onto_its_leader(urdfs):
    """Damping d_f of a follower adds m² d_f to its leader's viscous coefficient (q̇_f =
    m q̇_l and τ_l gains m d_f q̇_f), Coulomb |m| f_f; the columns are the leaders' only."""
    sym = build_model(load_tree(urdfs["offset"], mimic="couple"), friction=("viscous", "coulomb"))
    names = list(sym.param_names)
    assert [n for n in names if n.endswith(".fv")] == ["j0.fv", "j1.fv", "j2.fv", "j4.fv"]
    nominal = dict(zip(names, sym.theta, strict=True))
    assert nominal["j2.fv"] == pytest.approx(0.2 + 0.25 * 0.2, abs=1e-15)
    assert nominal["j2.fc"] == pytest.approx(0.1 + 0.5 * 0.1, abs=1e-15)
    assert nominal["j1.fv"] == 0.2 and nominal["j4.fc"] == 0.1
    # the reflected damping is the follower's own viscous torque projected by Gᵀ
    dq = np.array([0.3, -0.7, 1.1, 0.4])
    F = np.asarray(sym.regressor(np.zeros(4), dq, dq, np.zeros(4)))[:, 10 * 5 :]
    fv = np.array([nominal[f"{j}.fv"] for j in ("j0", "j1", "j2", "j4")])
    damping = np.full(5, 0.2)
    np.testing.assert_allclose(
        F[:, 0::2] @ fv, _G_ARM.T @ (damping * (_G_ARM @ dq)), rtol=0, atol=1e-15
    )


@pytest.mark.parametrize("key", ["offset", "continuous", "panda"])
def test_verify_checks_a_coupled_model_against_pinocchios_mimic_model(key, urdfs):
    """The bar: Panda's finger in couple mode matches Pinocchio's mimic model (and the
    small arm with offset, friction and armature; a continuous joint following a continuous
    one, which Pinocchio stores as (cos, sin))."""
    options = DeriveOptions(mimic="couple", friction=("viscous", "coulomb", "armature"))
    report = run_checks(urdfs[key], n_states=5, options=options)
    assert report.check("mimic.rnea").passed and report.check("mimic.crba").passed
    assert report.check("mimic.rnea").error < 1e-12
    assert report.passed, [c for c in report.checks if not c.passed]


def test_verify_notes_when_pinocchio_cannot_build_the_mimic_model(urdfs):
    report = run_checks(
        urdfs["chain"], n_states=3, options=DeriveOptions(mimic="couple", params="base")
    )
    assert report.passed
    with pytest.raises(KeyError):
        report.check("mimic.rnea")
    assert any("cannot build its mimic model" in w and "'j4'" in w for w in report.warnings)


def test_independent_stays_the_default(urdfs, tmp_path):
    """No option: every joint a coordinate, the warning, no ``mimic`` in options or manifest
    (so the files of a default folder are those of before)."""
    assert DeriveOptions().mimic == "independent"
    assert "mimic" not in DeriveOptions().as_dict()
    assert DeriveOptions.from_dict(DeriveOptions(mimic="couple").as_dict()).mimic == "couple"
    tree = load_tree(urdfs["panda"])
    assert tree.nv == 9 and tree.coupling is None and len(tree.warnings) == 1
    assert load_tree(urdfs["panda"], mimic="couple").warnings == ()
    manifest = derive(urdfs["offset"], out=tmp_path)
    doc = json.loads((manifest.folder / "manifest.json").read_text())
    assert "mimic" not in doc and "mimic" not in doc["options"] and manifest.nv == 5
    # couple on a URDF without mimic joints is the independent model
    assert load_tree(ARM3_URDF, mimic="couple").coupling is None


def test_bad_options_are_refused():
    with pytest.raises(OptionError, match="--mimic.*choose independent or couple"):
        DeriveOptions(mimic="yes")
    with pytest.raises(OptionError, match="--mimic.*free-flyer"):
        DeriveOptions(mimic="couple", root="free-flyer")
    with pytest.raises(OptionError, match="--mimic"):
        load_tree(ARM3_URDF, mimic="coupled")
    with pytest.raises(OptionError, match="fd_method"):
        build_model(load_tree(example_robot_urdf("panda.urdf"), mimic="couple"), fd_method="aba")


def test_a_coupling_that_cannot_be_expressed_is_one_line(tmp_path):
    """A movable joint that mimics a fixed one has nothing to follow: refused, naming both."""
    text = _arm(j3_mimic=None, j4_mimic=("j3", 1, 0)).replace(
        '"j3" type="revolute"', '"j3" type="fixed"'
    )
    urdf = tmp_path / "bad.urdf"
    urdf.write_text(text)
    with pytest.raises(URDFError, match="joint 'j4' <mimic>: mimics 'j3', a fixed joint"):
        load_tree(urdf, mimic="couple")
    load_tree(urdf)  # independent: as before (the mimic is kept, with a warning)
    proc = run_armdyn("derive", str(urdf), "--mimic", "couple", "--out", str(tmp_path / "gen"))
    assert proc.returncode != 0 and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "bad.urdf" in lines[0] and "--mimic independent" in lines[0]
    assert not (tmp_path / "gen").exists()


def test_a_chain_that_multiplies_beyond_the_bound_is_refused(tmp_path):
    urdf = tmp_path / "huge.urdf"
    urdf.write_text(_arm(j3_mimic=("j2", 1e8, 0), j4_mimic=("j3", 1e8, 0)))
    with pytest.raises(URDFError, match=r"joint 'j4' <mimic>: resolves to q = 1e\+16 q_j2"):
        load_tree(urdf, mimic="couple")
    load_tree(urdf)  # each multiplier alone is within the bound


def test_a_mimic_on_a_fixed_joint_is_ignored_with_a_warning(urdfs, tmp_path, rng):
    """Talos' grippers have fixed joints with <mimic>: nothing to couple, so ignored (one
    warning line), as Pinocchio's mimic model ignores it; the rest is coupled."""
    urdf = tmp_path / "fixed_follower.urdf"
    urdf.write_text(_arm(j4_type="fixed", j4_mimic=("j1", 1, 0)))
    tree = load_tree(urdf, mimic="couple")
    assert (
        len(tree.warnings) == 1
        and "'j4' is fixed; its <mimic> of 'j1' is ignored" in tree.warnings[0]
    )
    sym = build_model(tree)
    model = pin.buildModelFromUrdf(str(urdf), mimic=True)
    assert sym.nv == model.nv == 3
    for q, dq, _v, a in _states(rng, 3, 3):
        tau = pin.rnea(model, model.createData(), q, dq, a)
        assert _rel(np.asarray(sym.regressor(q, dq, dq, a)) @ sym.theta, tau) < TOL


def test_cli_derive_and_verify_panda_coupled(tmp_path):
    urdf = example_robot_urdf("panda.urdf")
    out = tmp_path / "gen"
    proc = run_armdyn("derive", str(urdf), "--mimic", "couple", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "8 joints (1 mimic joint(s) coupled" in proc.stdout
    assert "mimics" not in proc.stderr  # no "kept independent" warning
    proc = run_armdyn("verify", str(out / "panda"), "--states", "3")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "pin.crba of Pinocchio's mimic model" in proc.stdout
    for bad in (["--mimic", "yes"], ["--mimic", "couple", "--root", "free-flyer"]):
        proc = run_armdyn("derive", str(urdf), *bad, "--out", str(out))
        assert proc.returncode != 0 and "Traceback" not in proc.stderr
        assert "--mimic" in proc.stderr


def test_casadi_functions_take_the_reduced_sizes(urdfs):
    sym = build_model(load_tree(urdfs["panda"], mimic="couple"))
    assert sym.regressor.size_in(0) == (8, 1) and sym.regressor.size_out(0) == (8, 90)
    assert sym.mass_matrix.size_out(0) == (8, 8)
    d = sym.torque_derivatives(*(ca.DM.zeros(8) for _ in range(4)), sym.theta)
    assert all(x.shape == (8, 8) for x in d)


def test_simulate_and_identify_refuse_a_coupled_folder(urdfs, tmp_path):
    """They map one body per joint: a coupled folder gets one clear line."""
    from armdyn.identify.errors import ModelError
    from armdyn.identify.source import load_model

    folder = derive(urdfs["offset"], out=tmp_path, options=DeriveOptions(mimic="couple")).folder
    with pytest.raises(ModelError, match="couples mimic joints.*without --mimic"):
        load_model(folder)
    from armdyn.sim.errors import ScenarioError
    from armdyn.sim.scenario import load_scenario, runs

    with pytest.raises(ScenarioError, match="couples mimic joints.*without --mimic"):
        runs(load_scenario("paper-cos"), load(folder))


def test_the_cache_key_tells_the_modes_apart(urdfs):
    from armdyn.derive.cached import derive_in_cache

    coupled = derive_in_cache(urdfs["offset"], DeriveOptions(mimic="couple"))
    independent = derive_in_cache(urdfs["offset"])
    assert coupled != independent
    assert (load(coupled).nv, load(independent).nv) == (4, 5)


def test_a_coupled_manifest_reads_back(urdfs, tmp_path):
    from armdyn.derive.manifest import Manifest

    folder = derive(urdfs["offset"], out=tmp_path, options=DeriveOptions(mimic="couple")).folder
    manifest = Manifest.read(folder)
    assert manifest.mimic.couplings[0].follower == "j3"
    assert Manifest.from_dict(json.loads(manifest.to_json())) == manifest


def test_derivatives_of_a_coupled_model_are_the_chain_rule(urdfs):
    """--derivatives: the compiled ∂τ/∂(q, q̇, v, a) and ∂q̈/∂(q, q̇, τ) on the reduced
    coordinates against Gᵀ computeRNEADerivatives G (verify's derivative rows)."""
    report = run_checks(
        urdfs["offset"],
        n_states=3,
        options=DeriveOptions(mimic="couple", derivatives=True, friction=("viscous",)),
    )
    assert report.check("dtau_vs_pinocchio").passed and report.check("dddq_vs_pinocchio").passed
    assert report.passed
