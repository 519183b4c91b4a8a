"""The loop form of NAME_regressor (derive/regressor_loops.py) against the unrolled form and
Pinocchio: the test robots, friction and armature, prismatic joints, base parameters, a
free-flyer root."""

from __future__ import annotations

import ctypes
import dataclasses
import json

import numpy as np
import pytest

from armdyn.derive import derive
from armdyn.derive.codegen import generate
from armdyn.derive.composed_c import regressor_loops_chosen
from armdyn.derive.errors import GeneratedCodeError, OptionError
from armdyn.derive.floating import QUAT_STATUS, QUAT_TOL
from armdyn.derive.library import CFLAGS, compile_flags
from armdyn.derive.loader import load
from armdyn.derive.params import random_configurations
from armdyn.derive.pipeline import DeriveOptions
from armdyn.derive.reader import load_tree
from armdyn.derive.reference import pinocchio_reference
from armdyn.derive.regressor import build_model
from armdyn.derive.regressor_loops import applies, bodies_function
from helpers import example_robot_urdf

PRISMATIC_URDF = """<?xml version="1.0"?>
<robot name="slider">
  <link name="base"/>
  <link name="cart"><inertial><origin xyz="0.1 -0.05 0.02" rpy="0.3 0.1 -0.2"/>
    <mass value="2.5"/><inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.0015"
    izz="0.025"/></inertial></link>
  <link name="arm"><inertial><origin xyz="0.0 0.2 0.1" rpy="0 0 0"/>
    <mass value="1.2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.012" iyz="0"
    izz="0.008"/></inertial></link>
  <link name="lift"><inertial><origin xyz="0.05 0 0" rpy="0 0 0"/>
    <mass value="0.7"/><inertia ixx="0.004" ixy="0" ixz="0" iyy="0.005" iyz="0"
    izz="0.006"/></inertial></link>
  <link name="tip"><inertial><origin xyz="0 0 0.03" rpy="0 0 0"/>
    <mass value="0.3"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0"
    izz="0.0015"/></inertial></link>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="cart"/>
    <origin xyz="0.1 0.2 0.3" rpy="0.2 -0.4 0.6"/><axis xyz="0.6 0.0 0.8"/>
    <limit lower="-1" upper="1" effort="100" velocity="1"/></joint>
  <joint name="turn" type="revolute"><parent link="cart"/><child link="arm"/>
    <origin xyz="0 0.1 0.05" rpy="0 0.5 0"/><axis xyz="0 0.6 -0.8"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="raise" type="prismatic"><parent link="arm"/><child link="lift"/>
    <origin xyz="0 0.3 0" rpy="0.1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="50" velocity="1"/></joint>
  <joint name="side" type="continuous"><parent link="cart"/><child link="tip"/>
    <origin xyz="0.2 0 0" rpy="0 0 0.3"/><axis xyz="1 0 0"/></joint>
</robot>
"""


def _states(rng, n: int, count: int = 4):
    """Random (q, dq, v, a), v != dq, each (n,)."""
    return [tuple(rng.uniform(-1.5, 1.5, n) for _ in range(4)) for _ in range(count)]


def _derive_both(urdf, out, **options):
    """The unrolled and the loop folder of one URDF with the same options."""
    unrolled = derive(
        urdf, out=out / "unrolled", options=DeriveOptions(regressor_form="unrolled", **options)
    ).folder
    loops = derive(
        urdf, out=out / "loops", options=DeriveOptions(regressor_form="loops", **options)
    ).folder
    return load(unrolled), load(loops), loops


@pytest.mark.parametrize(
    "friction", [(), ("viscous", "coulomb", "armature")], ids=["inertial", "friction+armature"]
)
def test_loops_equal_unrolled_and_pinocchio(robot_urdf, tmp_path, rng, friction):
    unrolled, loops, folder = _derive_both(robot_urdf, tmp_path, friction=friction)
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["c_files"]["regressor"] == "loops"
    assert manifest["options"]["regressor_form"] == "loops"
    ref = pinocchio_reference(robot_urdf)
    n = unrolled.nv
    theta = unrolled.theta[: 10 * n]
    for q, dq, v, a in _states(rng, n):
        Y_loop = loops.regressor(q, dq, v, a)
        Y_ref = unrolled.regressor(q, dq, v, a)
        scale = 1 + np.abs(Y_ref).max()
        np.testing.assert_allclose(Y_loop, Y_ref, rtol=0, atol=1e-13 * scale)
        tau = ref.slotine_li(q, dq, v, a)  # M a + C v + G, Pinocchio's crba and Coriolis
        np.testing.assert_allclose(
            Y_loop[:, : 10 * n] @ theta, tau, rtol=0, atol=1e-9 * (1 + np.abs(tau).max())
        )
    if friction:  # the joint-space columns: q̇, tanh(q̇ / W), a per joint
        q, dq, v, a = _states(rng, n, 1)[0]
        F = loops.regressor(q, dq, v, a)[:, 10 * n :]
        width = manifest["friction"]["coulomb_width"]
        np.testing.assert_allclose(F[np.arange(n), 3 * np.arange(n)], dq, rtol=0, atol=1e-15)
        np.testing.assert_allclose(
            F[np.arange(n), 3 * np.arange(n) + 1], np.tanh(dq / width), rtol=0, atol=1e-15
        )
        np.testing.assert_allclose(F[np.arange(n), 3 * np.arange(n) + 2], a, rtol=0, atol=1e-15)
        assert np.count_nonzero(F) <= 3 * n


def test_loops_on_prismatic_and_branched_tree(tmp_path, rng):
    urdf = tmp_path / "slider.urdf"
    urdf.write_text(PRISMATIC_URDF)
    unrolled, loops, _ = _derive_both(urdf, tmp_path, friction=("coulomb",), coulomb_width=0.0)
    ref = pinocchio_reference(urdf)
    for q, dq, _, a in _states(rng, 4):
        Y = loops.regressor(q, dq, dq, a)
        np.testing.assert_allclose(Y, unrolled.regressor(q, dq, dq, a), rtol=0, atol=1e-13)
        # Y(q, q̇, q̇, q̈) θ is inverse dynamics, plus the exact-sign Coulomb column
        rnea = ref.rnea(q, dq, a)
        np.testing.assert_allclose(Y[:, :40] @ unrolled.theta[:40], rnea, rtol=0, atol=1e-11)
        np.testing.assert_array_equal(Y[np.arange(4), 40 + np.arange(4)], np.sign(dq))


def test_loops_batch_equals_single_calls(tmp_path, rng):
    urdf = example_robot_urdf("ur5_robot.urdf")
    folder = derive(urdf, out=tmp_path, options=DeriveOptions(regressor_form="loops")).folder
    model = load(folder)
    q, dq, v, a = (rng.uniform(-2, 2, (7, model.nv)) for _ in range(4))
    W = model.regressor_batch(q, dq, v, a)
    for k in range(7):
        np.testing.assert_array_equal(W[k], model.regressor(q[k], dq[k], v[k], a[k]))


def test_bodies_function_pose_and_body_regressor(rng):
    """B's pose and K per body: K π_j is the body force of derive.spatial.body_force."""
    tree = load_tree(example_robot_urdf("panda.urdf"))
    fn = bodies_function(tree)
    n = tree.nv
    q, dq, v, a = (rng.uniform(-1, 1, n) for _ in range(4))
    B = np.array(fn(q, dq, v, a)).ravel().reshape(n, -1)
    for j in range(n):
        R = B[j, :9].reshape(3, 3)
        np.testing.assert_allclose(R @ R.T, np.eye(3), rtol=0, atol=1e-14)
        K = B[j, 12:].reshape(6, 10)
        np.testing.assert_array_equal(K[:3, 0], 0.0)  # what the kernel skips
        np.testing.assert_array_equal(K[3:, 4:], 0.0)


def test_auto_chooses_loops_for_humanoids_only():
    panda = build_model(load_tree(example_robot_urdf("panda.urdf")))
    assert not regressor_loops_chosen(panda, "auto")
    assert regressor_loops_chosen(panda, "loops")
    talos = build_model(load_tree(example_robot_urdf("talos_reduced.urdf")))
    assert regressor_loops_chosen(talos, "auto")
    assert not regressor_loops_chosen(talos, "unrolled")
    # its blocks (the other entry points, the per-body part) at -O1, the loop's part 1 at -O2
    c_files = generate(talos, "talos", "talos_reduced.urdf").manifest.c_files
    assert c_files.regressor == "loops" and c_files.opt == "-O1"
    assert c_files.opt_from_part == 3 and c_files.parts > 3


@pytest.mark.parametrize(
    "robot,options",
    [
        ("ur5_robot.urdf", {"params": "base", "friction": ("viscous", "coulomb")}),
        ("panda.urdf", {"params": "base"}),
        ("solo12.urdf", {"root": "free-flyer", "friction": ("viscous", "armature")}),
        ("solo12.urdf", {"root": "free-flyer", "params": "base"}),
    ],
    ids=["ur5-base-friction", "panda-base", "solo12-free-flyer-friction", "solo12-free-flyer-base"],
)
def test_loops_with_base_parameters_and_free_flyer(tmp_path, rng, robot, options):
    """Y_b = Y[:, columns] stored per block; a free-flyer root is a body of six motions."""
    urdf = example_robot_urdf(robot)
    unrolled, loops, folder = _derive_both(urdf, tmp_path, **options)
    assert json.loads((folder / "manifest.json").read_text())["c_files"]["regressor"] == "loops"
    tree = load_tree(urdf, root=options.get("root", "fixed"))
    for q in random_configurations(tree, rng, 4):
        dq, v, a = (rng.uniform(-1.5, 1.5, unrolled.nv) for _ in range(3))
        Y = unrolled.regressor(q, dq, v, a)
        np.testing.assert_allclose(
            loops.regressor(q, dq, v, a), Y, rtol=0, atol=1e-13 * (1 + np.abs(Y).max())
        )


def test_loops_check_the_base_quaternion_in_c(tmp_path):
    urdf = example_robot_urdf("solo12.urdf")
    model = load(
        derive(
            urdf, out=tmp_path, options=DeriveOptions(root="free-flyer", regressor_form="loops")
        ).folder
    )
    fn = getattr(model.library, model.manifest.c_api["regressor"])
    fn.argtypes = [ctypes.c_void_p] * 5
    fn.restype = ctypes.c_int
    Y = np.full((model.nv, model.n_params), 7.0)
    q, zeros = np.zeros(model.nq), np.zeros(model.nv)
    q[6] = 1.0 + 2 * QUAT_TOL
    args = [q.ctypes.data] + [zeros.ctypes.data] * 3 + [Y.ctypes.data]
    assert fn(*args) == QUAT_STATUS
    assert np.all(Y == 7.0)  # nothing written
    q[6] = 1.0
    assert fn(*args) == 0


def test_loops_refused_for_coupled_mimic_joints():
    tree = load_tree(example_robot_urdf("panda.urdf"), mimic="couple")
    model = build_model(tree)
    assert not applies(tree, True)
    assert not regressor_loops_chosen(model, "auto")
    with pytest.raises(OptionError, match="--regressor-form.*mimic"):
        regressor_loops_chosen(model, "loops")


def test_loops_need_depth_first_order():
    tree = load_tree(example_robot_urdf("panda.urdf"))
    assert applies(tree, False)

    def with_parents(parents: dict[int, int]):
        return dataclasses.replace(
            tree,
            bodies=tuple(
                dataclasses.replace(b, parent=parents.get(k, b.parent))
                for k, b in enumerate(tree.bodies)
            ),
        )

    # 1 and 2 siblings under 0, 3 under 2: still depth-first
    assert applies(with_parents({2: 0}), False)
    # 3 under 1 after 1's sibling 2: the per-level storage would read 2's values for 1's
    assert not applies(with_parents({2: 0, 3: 1}), False)


def test_regressor_form_option_is_checked_and_recorded():
    with pytest.raises(OptionError, match="--regressor-form"):
        DeriveOptions(regressor_form="rolled")
    with pytest.raises(OptionError, match="--regressor-form.*--mimic couple"):
        DeriveOptions(regressor_form="loops", mimic="couple")  # refused before any work
    opts = DeriveOptions(regressor_form="loops")
    assert opts.command_flags() == " --regressor-form loops"
    assert DeriveOptions.from_dict(opts.as_dict()) == opts
    assert "regressor_form" not in DeriveOptions().as_dict()  # defaults leave files alone


def test_opt_from_part_is_validated(tmp_path):
    urdf = example_robot_urdf("ur5_robot.urdf")
    folder = derive(urdf, out=tmp_path).folder
    path = folder / "manifest.json"
    manifest = json.loads(path.read_text())
    manifest["c_files"]["opt_from_part"] = 7
    path.write_text(json.dumps(manifest))
    with pytest.raises(GeneratedCodeError, match="opt_from_part"):
        load(folder)


def test_compile_flags_keep_the_loop_parts_at_o2(tmp_path):
    """With opt_from_part the recorded -O1 goes to the block parts and the parts before it
    (the loop kernel) get -O2; without it (the folders of before), -O1 to every part."""
    manifest = derive(example_robot_urdf("ur5_robot.urdf"), out=tmp_path)
    split = dataclasses.replace(
        manifest, c_files=dataclasses.replace(manifest.c_files, parts=5, opt="-O1", opt_from_part=3)
    )
    flags, per_part = compile_flags(split, ("-g",))
    assert flags == (*CFLAGS, "-g")
    assert per_part == {
        1: ("-O2", "-g"),
        2: ("-O2", "-g"),
        3: ("-O1", "-g"),
        4: ("-O1", "-g"),
        5: ("-O1", "-g"),
    }
    old = dataclasses.replace(
        manifest, c_files=dataclasses.replace(manifest.c_files, parts=5, opt="-O1")
    )
    assert compile_flags(old) == ((*CFLAGS, "-O1"), {})
