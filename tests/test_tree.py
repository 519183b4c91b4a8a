"""armdyn's URDF parser (yourdfpy) against Pinocchio's (urdfdom)."""

from __future__ import annotations

import numpy as np
import pytest

from armdyn.derive.reader import load_tree
from armdyn.derive.reference import pinocchio_reference


def test_tree_matches_pinocchio(robot_urdf):
    tree = load_tree(robot_urdf)
    ref = pinocchio_reference(robot_urdf)
    assert tree.joint_names == ref.joint_names
    assert [b.parent for b in tree.bodies] == [ref.joint_parent(i) for i in range(tree.nv)]
    np.testing.assert_allclose(tree.theta, ref.theta, rtol=0, atol=1e-12)
    for i, body in enumerate(tree.bodies):
        np.testing.assert_allclose(body.placement, ref.joint_placement(i), rtol=0, atol=1e-12)
        lim = ref.model.upperPositionLimit[i]
        if body.upper is not None:
            assert body.upper == pytest.approx(lim, abs=1e-12)


def test_arm3_matches_table2():
    tree = load_tree("urdf/arm3.urdf")
    assert tree.joint_names == ["joint1", "joint2", "joint3"]
    th = tree.theta.reshape(3, 10)
    assert th[0, 9] == 0.02  # I_1 about the vertical axis
    # link1: m1 = 5, m1 lc1 = 2.5, inertia about joint2 = I2 + m1 lc1^2 = 5/12 + 5/4
    np.testing.assert_allclose(
        th[1, [0, 1, 6, 9]], [5, 2.5, 5 / 12 + 1.25, 5 / 12 + 1.25], rtol=0, atol=1e-15
    )
    np.testing.assert_allclose(
        th[2, [0, 1, 6, 9]], [15, 7.5, 15 / 12 + 3.75, 15 / 12 + 3.75], rtol=0, atol=1e-15
    )


def test_panda_mimic_is_kept_independent_with_one_warning(tmp_path):
    from helpers import example_robot_urdf

    tree = load_tree(example_robot_urdf("panda.urdf"))
    assert tree.nv == 9
    assert len(tree.warnings) == 1
    assert "panda_finger_joint2" in tree.warnings[0] and "\n" not in tree.warnings[0]


_FIXED_CHILD = """<robot name="fx">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.3" rpy="0.1 0.2 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="a"><inertial><origin xyz="0.1 0 0" rpy="0 0.5 0"/><mass value="2"/>
    <inertia ixx="0.1" ixy="0.01" ixz="0" iyy="0.2" iyz="0" izz="0.25"/></inertial></link>
  <joint name="weld" type="fixed"><parent link="a"/><child link="tool"/>
    <origin xyz="0.5 0.1 -0.2" rpy="0.3 -0.4 1.0"/></joint>
  <link name="tool"><inertial><origin xyz="0 0.05 0.1" rpy="0.2 0 0"/><mass value="0.7"/>
    <inertia ixx="0.02" ixy="0" ixz="0.001" iyy="0.03" iyz="0" izz="0.04"/></inertial></link>
  <joint name="j2" type="prismatic"><parent link="tool"/><child link="b"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="b"><inertial><mass value="1.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
</robot>"""


def test_fixed_joints_merge_like_pinocchio(tmp_path):
    path = tmp_path / "fx.urdf"
    path.write_text(_FIXED_CHILD)
    tree = load_tree(path)
    ref = pinocchio_reference(path)
    assert tree.joint_names == ["j1", "j2"]
    np.testing.assert_allclose(tree.theta, ref.theta, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tree.bodies[1].placement, ref.joint_placement(1), rtol=0, atol=1e-12)


def _one_link(tmp_path, robot_attr: str = ' name="one"', inertia: str = "0.01 0.01 0.01"):
    ixx, iyy, izz = inertia.split()
    path = tmp_path / "one_link.urdf"
    path.write_text(
        f'<robot{robot_attr}><link name="base"/>'
        '<joint name="j" type="revolute"><parent link="base"/><child link="l"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        f'<link name="l"><inertial><mass value="1"/><inertia ixx="{ixx}" ixy="0" ixz="0" '
        f'iyy="{iyy}" iyz="0" izz="{izz}"/></inertial></link></robot>'
    )
    return path


def test_unnamed_robot_takes_the_file_name_with_a_warning(tmp_path):
    tree = load_tree(_one_link(tmp_path, robot_attr=""))
    assert tree.name == "one_link"
    assert len(tree.warnings) == 1 and "has no name" in tree.warnings[0]


def test_impossible_inertia_is_refused_or_kept_with_a_warning(tmp_path):
    from armdyn.derive.errors import URDFValueError

    path = _one_link(tmp_path, inertia="0.001 0.001 0.01")  # 0.001 + 0.001 < 0.01
    with pytest.raises(URDFValueError, match="triangle inequality.*--inertia-check warn"):
        load_tree(path)
    tree = load_tree(path, inertia="warn")
    assert len(tree.warnings) == 1 and "triangle inequality" in tree.warnings[0]
    np.testing.assert_allclose(tree.theta, pinocchio_reference(path).theta, rtol=0, atol=1e-15)


def test_rounding_noise_of_a_zero_inertia_is_no_violation(tmp_path):
    tree = load_tree(_one_link(tmp_path, inertia="-2.4e-35 0 2.4e-35"))
    assert tree.warnings == ()
