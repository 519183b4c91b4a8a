"""Misspelled, misplaced and repeated URDF elements: an error for a near-miss of an element
that decides the dynamics, a note for the others, every one an error under strict.

Every case is arm3.urdf with one text substitution, written into a temporary folder. Where
the misspelled element is optional the model silently takes a default (urdfdom, and so
Pinocchio, skip the element the same way): the tests show that, under ``--lenient-urdf``,
the warning is the only sign of it, which is why it is an error by default.
"""

from __future__ import annotations

import importlib.metadata
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from armdyn.cli import main as cli_main
from armdyn.derive import errors
from armdyn.derive._elements import element_findings
from armdyn.derive._xmlcheck import read_urdf_xml
from armdyn.derive.pipeline import DeriveOptions, generate_code
from armdyn.derive.reader import load_tree
from armdyn.derive.reference import pinocchio_reference
from helpers import ARM3_URDF

ARM3 = ARM3_URDF.read_text()
J2_AXIS = '<axis xyz="0 -1 0"/>'  # first occurrence: joint2
J3_ORIGIN = '<origin xyz="1.0 0 0" rpy="0 0 0"/>'  # first occurrence: joint3
L1_COM = '<origin xyz="0.5 0 0" rpy="0 0 0"/>'  # first occurrence: link1's <inertial>
L1_MASS = '<mass value="5.0"/>'
L1_INERTIA = '<inertia ixx="0" ixy="0" ixz="0" iyy="0.4166666666666667"'
J1_LIMIT = '<limit lower="-3.14159265" upper="3.14159265" effort="500" velocity="5"/>'
TIP = '<link name="tip"/>'
L1_OPEN = '<link name="link1">'
L1_INERTIAL = L1_OPEN + "\n    <inertial>"
L1_BLOCK = ARM3[ARM3.index(L1_OPEN) : ARM3.index("</link>", ARM3.index(L1_OPEN)) + 7]
L1_INERTIA_FULL = L1_INERTIA + ' iyz="0" izz="0.4166666666666667"/>'

# id -> (old text, new text, element named, suggestion or None, what the model gets instead)
CASES = {
    "joint_axsi": (
        J2_AXIS,
        '<axsi xyz="0 -1 0"/>',
        "joint 'joint2' <axsi>",
        "axis",
        "the axis defaults to (1, 0, 0)",
    ),
    "joint_Axis_case": (
        J2_AXIS,
        '<Axis xyz="0 -1 0"/>',
        "joint 'joint2' <Axis>",
        "axis",
        "the axis defaults to (1, 0, 0)",
    ),
    "joint_orgin": (
        J3_ORIGIN,
        '<orgin xyz="1.0 0 0" rpy="0 0 0"/>',
        "joint 'joint3' <orgin>",
        "origin",
        "the joint origin defaults to the identity",
    ),
    "joint_dynamcis": (
        J2_AXIS,
        J2_AXIS + '<dynamcis damping="0.5"/>',
        "joint 'joint2' <dynamcis>",
        "dynamics",
        "damping and friction default to 0",
    ),
    "joint_mimc": (
        J3_ORIGIN,
        J3_ORIGIN + '<mimc joint="joint2"/>',
        "joint 'joint3' <mimc>",
        "mimic",
        "the joint is not a mimic",
    ),
    "link_interial": (
        L1_BLOCK,
        L1_BLOCK.replace("inertial>", "interial>"),
        "link 'link1' <interial>",
        "inertial",
        "the link has no mass",
    ),
    "inertial_orgin": (
        L1_COM,
        '<orgin xyz="0.5 0 0" rpy="0 0 0"/>',
        "link 'link1' <inertial> <orgin>",
        "origin",
        "the centre of mass defaults to the link origin",
    ),
    "inertial_inertai": (
        L1_INERTIA,
        L1_INERTIA.replace("<inertia ", "<inertai "),
        "link 'link1' <inertial> <inertai>",
        "inertia",
        "the rotational inertia defaults to 0",
    ),
    "visual_origni": (
        L1_OPEN,
        L1_OPEN + '<visual><origni xyz="0 0 1"/><geometry><box size="1 1 1"/></geometry></visual>',
        "link 'link1' <visual> <origni>",
        "origin",
        None,
    ),
    "geometry_bxo": (
        L1_OPEN,
        L1_OPEN + '<collision><geometry><bxo size="1 1 1"/></geometry></collision>',
        "link 'link1' <collision> <geometry> <bxo>",
        "box",
        None,
    ),
    "robot_lnik": (TIP, TIP + '<lnik name="extra"/>', "<robot> <lnik>", "link", None),
    "link_misplaced_origin": (
        TIP,
        '<link name="tip"><origin xyz="0 0 0"/></link>',
        "link 'tip' <origin>",
        None,
        None,
    ),
    "link_gazebo_property": (
        TIP,
        '<link name="tip"><gravity>1</gravity></link>',
        "link 'tip' <gravity>",
        None,
        None,
    ),
    "origin_with_child": (
        J3_ORIGIN,
        '<origin xyz="1.0 0 0" rpy="0 0 0"><xyz/></origin>',
        "joint 'joint3' <origin> <xyz>",
        None,
        None,
    ),
}
UNCHANGED = {
    "visual_origni",
    "geometry_bxo",
    "robot_lnik",
    "link_misplaced_origin",
    "link_gazebo_property",
    "origin_with_child",
}
"""Cases whose skipped element armdyn does not use: the model is arm3's, exactly."""

# Cases whose misspelled element is required: loading fails, and the error names it.
FAILING = {
    "joint_parnet": (
        '<parent link="turntable"/>',
        '<parnet link="turntable"/>',
        "joint 'joint2' <parnet>",
        "parent",
        errors.URDFStructureError,
    ),
    "joint_chlid": (
        '<child link="link1"/>',
        '<chlid link="link1"/>',
        "joint 'joint2' <chlid>",
        "child",
        errors.URDFStructureError,
    ),
    "joint_limt": (
        J1_LIMIT,
        J1_LIMIT.replace("<limit", "<limt"),
        "joint 'joint1' <limt>",
        "limit",
        errors.URDFValueError,
    ),
    "inertial_mas": (
        L1_MASS,
        '<mas value="5.0"/>',
        "link 'link1' <inertial> <mas>",
        "mass",
        errors.URDFValueError,
    ),  # mass 0 with a non-zero inertia
}


NEAR_MISSES = set(CASES) - UNCHANGED
"""Cases refused by default: exactly those whose model would silently differ."""


def test_every_case_either_changes_the_model_or_not():
    assert {case for case, spec in CASES.items() if spec[4] is None} == UNCHANGED
    assert len(CASES) + len(FAILING) >= 10


def _line(path: Path, tag: str, old: str, nth: int = 0) -> int:
    """The 1-based line of the ``nth`` ``<tag`` (0: the first) from where ``_write`` put its
    new text for ``old``."""
    text = path.read_text()
    starts = [
        m.start() for m in re.finditer(f"<{tag}[\\s/>]", text) if m.start() >= ARM3.index(old)
    ]
    return text[: starts[nth]].count("\n") + 1


def _write(tmp_path: Path, name: str, old: str, new: str) -> Path:
    assert old in ARM3, old
    path = tmp_path / f"{name}.urdf"
    path.write_text(ARM3.replace(old, new, 1))
    return path


def _same_model(a, b) -> bool:
    return (
        a.joint_names == b.joint_names
        and np.array_equal(a.theta, b.theta)
        and all(
            np.array_equal(x.placement, y.placement)
            and np.array_equal(x.axis, y.axis)
            and x.damping == y.damping
            and x.mimic == y.mimic
            for x, y in zip(a.bodies, b.bodies, strict=True)
        )
    )


@pytest.fixture(scope="module")
def arm3_tree():
    return load_tree(ARM3_URDF)


@pytest.mark.parametrize("case", sorted(NEAR_MISSES))
def test_near_miss_of_a_dynamics_element_is_an_error(case, tmp_path):
    old, new, element, suggestion, _ = CASES[case]
    path = _write(tmp_path, case, old, new)
    tag = element.rsplit("<", 1)[1][:-1]
    with pytest.raises(errors.UnknownElementError) as info:
        load_tree(path)
    err = info.value
    where = f"{element} (line {_line(path, tag, old)})"
    assert err.element == where and err.suggestion == suggestion
    assert str(err).startswith(
        f"{path}: {where}: is not a URDF element (did you mean "
        f"<{suggestion}>?); rename it <{suggestion}>, or derive with "
        "--lenient-urdf to keep it as a warning"
    )
    assert "\n" not in str(err)


@pytest.mark.parametrize("case", sorted(CASES))
def test_misspelled_element_warns_once(case, tmp_path, arm3_tree):
    old, new, element, suggestion, default = CASES[case]
    path = _write(tmp_path, case, old, new)
    if case not in NEAR_MISSES:
        assert load_tree(path).warnings == load_tree(path, lenient_urdf=True).warnings
    tree = load_tree(path, lenient_urdf=True)
    massless = "link 'link1' has no mass but carries links with mass"  # link1 lost <inertial>
    assert [w for w in tree.warnings if w.startswith(massless)] == (
        [tree.warnings[1]] if case == "link_interial" else []
    )
    assert len(tree.warnings) == 1 + (case == "link_interial"), tree.warnings
    line = tree.warnings[0]
    tag = element.rsplit("<", 1)[1][:-1]
    assert "\n" not in line and line.startswith(f"{element} (line {_line(path, tag, old)}): ")
    if suggestion is not None:
        assert f"(did you mean <{suggestion}>?)" in line
    assert "it is ignored" in line
    if default is not None:  # the model differs from the one meant, and the line says how
        assert default in line
        tag = element.rsplit("<", 1)[1][:-1]
        meant = new.replace(f"<{tag}", f"<{suggestion}").replace(f"</{tag}>", f"</{suggestion}>")
        assert not _same_model(tree, load_tree(_write(tmp_path, "meant", old, meant)))
    if case in UNCHANGED:
        assert _same_model(tree, arm3_tree)


@pytest.mark.parametrize("case", sorted(CASES))
def test_strict_urdf_refuses_misspelled_element(case, tmp_path):
    old, new, element, suggestion, _ = CASES[case]
    path = _write(tmp_path, case, old, new)
    with pytest.raises(errors.UnknownElementError) as info:
        load_tree(path, strict_urdf=True)
    err = info.value
    assert isinstance(err, errors.URDFStructureError)
    tag = element.rsplit("<", 1)[1][:-1]
    where = f"{element} (line {_line(path, tag, old)})"
    assert err.element == where and err.suggestion == suggestion
    assert str(err).startswith(f"{path}: {where}: ") and "\n" not in str(err)
    assert err.hint.endswith(
        "--lenient-urdf instead of --strict-urdf to keep it as a warning "
        "(the model then takes the default)"
        if case in NEAR_MISSES
        else "without --strict-urdf"
    )
    if suggestion is not None:
        assert f"rename it <{suggestion}>" in err.hint


@pytest.mark.parametrize("case", sorted(FAILING))
def test_missing_required_element_error_names_the_misspelling(case, tmp_path):
    old, new, element, suggestion, cls = FAILING[case]
    path = _write(tmp_path, case, old, new)
    with pytest.raises(cls) as info:
        load_tree(path, lenient_urdf=True)
    assert isinstance(info.value, cls)  # the note keeps the error's class
    tag = element.rsplit("<", 1)[1][:-1]
    assert (
        f"(note: {element} (line {_line(path, tag, old)}) is not a URDF element (did you mean "
        f"<{suggestion}>?))"
    ) in str(info.value)
    for kwargs in ({}, {"strict_urdf": True}):  # by default, the misspelling is the error
        with pytest.raises(errors.UnknownElementError, match=f"did you mean <{suggestion}>"):
            load_tree(path, **kwargs)


def test_unrelated_error_gets_no_note(tmp_path):
    path = _write(tmp_path, "two", TIP, '<link name="tip"><gravity>1</gravity></link>')
    path.write_text(path.read_text().replace(J1_LIMIT, "", 1))
    with pytest.raises(errors.URDFValueError) as info:
        load_tree(path)
    assert info.value.element == "joint 'joint1'" and "note:" not in str(info.value)


def test_misspelled_joint_under_robot_explains_no_movable_joint(tmp_path):
    path = tmp_path / "jiont.urdf"
    path.write_text(
        '<robot name="r"><link name="a"/><link name="b"/><jiont name="j" '
        'type="continuous"><parent link="a"/><child link="b"/></jiont></robot>'
    )
    with pytest.raises(errors.URDFStructureError) as info:
        load_tree(path)
    assert str(info.value).endswith(
        "(note: <robot> <jiont> (line 1) is not a URDF element (did you mean <joint>?))"
    )


def test_axsi_is_silent_for_pinocchio_too(tmp_path, arm3_tree):
    """The warning is all that tells: Pinocchio also takes x, so verify's checks agree."""
    path = _write(tmp_path, "axsi", J2_AXIS, '<axsi xyz="0 -1 0"/>')
    tree = load_tree(path, lenient_urdf=True)
    np.testing.assert_array_equal(tree.bodies[1].axis, [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(arm3_tree.bodies[1].axis, [0.0, -1.0, 0.0])
    assert pin.buildModelFromUrdf(str(path)).joints[2].shortname() == "JointModelRX"
    without = _write(tmp_path, "no_axis", J2_AXIS, "")
    assert _same_model(tree, load_tree(without))


def test_misspelled_dynamics_drops_the_damping(tmp_path):
    good = load_tree(_write(tmp_path, "good", J2_AXIS, J2_AXIS + '<dynamics damping="0.5"/>'))
    bad = load_tree(
        _write(tmp_path, "bad", J2_AXIS, J2_AXIS + '<dynamcis damping="0.5"/>'), lenient_urdf=True
    )
    assert (good.bodies[1].damping, bad.bodies[1].damping) == (0.5, 0.0)


def test_misspelled_inertial_children_change_theta_like_pinocchio(tmp_path, arm3_tree):
    for case in ("inertial_orgin", "inertial_inertai", "link_interial"):
        old, new, *_ = CASES[case]
        path = _write(tmp_path, case, old, new)
        tree = load_tree(path, lenient_urdf=True)
        assert np.abs(tree.theta - arm3_tree.theta).max() > 0.1, case
        np.testing.assert_allclose(tree.theta, pinocchio_reference(path).theta, rtol=0, atol=1e-12)


# ---------------------------------------------------------------- zero mass, inertia 0.1

MASSLESS_LINK1 = (
    "link 'link1' has no mass but carries links with mass; give it an <inertial> "
    "if that is not meant"
)
ZERO_MASS = (
    L1_MASS + "\n      " + L1_INERTIA_FULL,
    '<mass value="0"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>',
)


def test_zero_mass_with_inertia_refused_or_kept(tmp_path):
    path = _write(tmp_path, "zero_mass", *ZERO_MASS)
    with pytest.raises(errors.URDFValueError) as info:
        load_tree(path)
    assert info.value.element == "link 'link1' <inertial> <inertia>"
    assert "non-zero on a link of mass 0" in str(info.value)
    assert "--inertia-check warn" in str(info.value)
    tree = load_tree(path, inertia="warn")
    assert tree.warnings == (
        "link 'link1': the inertia is non-zero on a link of mass 0; "
        "kept as given (--inertia-check warn)",
        MASSLESS_LINK1,
    )
    np.testing.assert_allclose(
        tree.theta[10:20], [0, 0, 0, 0, 0.1, 0, 0.1, 0, 0, 0.1], rtol=0, atol=1e-15
    )
    np.testing.assert_allclose(tree.theta, pinocchio_reference(path).theta, rtol=0, atol=1e-12)


def test_zero_mass_with_rounding_noise_inertia_is_accepted(tmp_path):
    noise = (
        '<mass value="0"/><inertia ixx="1e-13" ixy="0" ixz="0" iyy="1e-13" iyz="0" izz="1e-13"/>'
    )
    tree = load_tree(_write(tmp_path, "noise", ZERO_MASS[0], noise))
    assert tree.warnings == (MASSLESS_LINK1,)  # a massless link between two joints


# ---------------------------------------------------------------- repeated elements

# id -> (old, new, element, tag, the file whose model the first-wins rule gives)
DUPLICATES = {
    "mass": (L1_MASS, L1_MASS + '<mass value="7.0"/>', "link 'link1' <inertial>", "mass", L1_MASS),
    "mass_reversed": (
        L1_MASS,
        '<mass value="7.0"/>' + L1_MASS,
        "link 'link1' <inertial>",
        "mass",
        '<mass value="7.0"/>',
    ),
    "inertia": (
        L1_INERTIA_FULL,
        L1_INERTIA_FULL + '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>',
        "link 'link1' <inertial>",
        "inertia",
        L1_INERTIA_FULL,
    ),
    "inertial_origin": (
        L1_COM,
        L1_COM + '<origin xyz="0.2 0 0"/>',
        "link 'link1' <inertial>",
        "origin",
        L1_COM,
    ),
    "inertial": (
        L1_INERTIAL,
        L1_OPEN + '<inertial><mass value="9"/><inertia ixx="1" ixy="0" '
        'ixz="0" iyy="1" iyz="0" izz="1"/></inertial>\n    <inertial>',
        "link 'link1'",
        "inertial",
        None,
    ),
    "joint_axis": (J2_AXIS, J2_AXIS + '<axis xyz="0 0 1"/>', "joint 'joint2'", "axis", J2_AXIS),
    "joint_origin": (
        J3_ORIGIN,
        J3_ORIGIN + '<origin xyz="2 0 0"/>',
        "joint 'joint3'",
        "origin",
        J3_ORIGIN,
    ),
}


@pytest.mark.parametrize("case", sorted(DUPLICATES))
def test_repeated_element_warns_and_the_first_is_used(case, tmp_path):
    old, new, element, tag, first_only = DUPLICATES[case]
    path = _write(tmp_path, case, old, new)
    tree = load_tree(path)
    line = _line(path, tag, old, nth=1)
    assert tree.warnings == (
        f"{element} (line {line}): has 2 <{tag}> elements; armdyn uses the first, as urdfdom does",
    )
    if first_only is not None:  # the same file with the first of the two only
        single = load_tree(_write(tmp_path, case + "_single", old, first_only))
        assert _same_model(tree, single)
    np.testing.assert_allclose(tree.theta, pinocchio_reference(path).theta, rtol=0, atol=1e-12)
    with pytest.raises(errors.DuplicateElementError) as info:
        load_tree(path, strict_urdf=True)
    assert (info.value.element, info.value.tag, info.value.count) == (
        f"{element} (line {line})",
        tag,
        2,
    )


def test_first_mass_wins_by_value(tmp_path):
    first5 = load_tree(_write(tmp_path, "a", L1_MASS, L1_MASS + '<mass value="7.0"/>'))
    first7 = load_tree(_write(tmp_path, "b", L1_MASS, '<mass value="7.0"/>' + L1_MASS))
    assert (first5.theta[10], first7.theta[10]) == (5.0, 7.0)


# ---------------------------------------------------------------- legitimate files


def test_robots_load_without_element_warnings(robot_urdf):
    tree = load_tree(robot_urdf, strict_urdf=True)
    if robot_urdf.name == "panda.urdf":  # its mimic joint, noted since issue 2
        assert len(tree.warnings) == 1 and "mimics" in tree.warnings[0]
    else:
        assert tree.warnings == ()


LEGITIMATE_EXTRAS = """
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/><texture filename="t.png"/></material>
  <gazebo reference="tip"><mu1>0.2</mu1><anything><deep/></anything></gazebo>
  <transmission name="t1"><type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="m1"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>
  <ros2_control name="sys" type="system"><joint name="joint1"><command_interface
    name="effort"/></joint></ros2_control>
  <sensor name="cam" update="10"><parent link="tip"/><camera><image width="640"/></camera></sensor>
  <link name="deco"><visual><origin xyz="0 0 0"/><geometry><mesh filename="m.stl"/></geometry>
    <material name="grey"/></visual><collision><geometry><capsule radius="0.1" length="0.2"/>
    </geometry></collision><collision><geometry><cylinder radius="1" length="1"/></geometry>
    </collision><visual><geometry><sphere radius="1"/></geometry></visual>
    <contact><lateral_friction value="1"/></contact></link>
  <joint name="deco_joint" type="fixed"><parent link="tip"/><child link="deco"/>
    <calibration rising="0"/><safety_controller k_velocity="1"/></joint>
"""


def test_specification_and_extension_elements_do_not_warn(tmp_path, arm3_tree):
    path = _write(tmp_path, "extras", TIP, TIP + LEGITIMATE_EXTRAS)
    path.write_text(
        path.read_text().replace(J2_AXIS, J2_AXIS + '<dynamics damping="0" friction="0"/>', 1)
    )
    tree = load_tree(path, strict_urdf=True)
    assert tree.warnings == ()
    assert _same_model(tree, arm3_tree)


EXAMPLE_ROBOT_FINDINGS = {"so101.urdf": 1, "tiago_dual.urdf": 4, "tiago_pro.urdf": 12}
"""Files of example-robot-data with skipped elements, all real: a link-level <origin>
(so101) and Gazebo properties written into links outside <gazebo> (TIAGo)."""


def test_example_robot_data_has_no_false_findings():
    dist = importlib.metadata.distribution("example-robot-data")
    files = [
        Path(dist.locate_file(f))
        for f in dist.files or []
        if f.name.endswith(".urdf") and "robots" in f.parts
    ]
    if not files:
        pytest.skip("example-robot-data has no URDFs")
    counts, read = {}, 0
    for path in files:
        try:
            _, root = read_urdf_xml(path)
        except errors.URDFError:
            continue
        read += 1
        found = element_findings(root)
        if found:
            counts[path.name] = len(found)
            assert all(
                f.problem in ("is not allowed in <link>", "is a Gazebo property outside <gazebo>")
                for f in found
            )
    assert read >= 60
    assert counts == EXAMPLE_ROBOT_FINDINGS


# ---------------------------------------------------------------- options and command line


@pytest.mark.parametrize("flag", ["strict_urdf", "lenient_urdf"])
def test_strict_and_lenient_urdf_are_reading_options_only(flag):
    options = DeriveOptions(**{flag: True})
    assert options.as_dict() == DeriveOptions().as_dict()
    assert options.command_flags() == ""
    assert generate_code(ARM3_URDF, options=options).files == generate_code(ARM3_URDF).files


def test_strict_and_lenient_urdf_exclude_each_other(capsys):
    with pytest.raises(errors.OptionError, match="--lenient-urdf"):
        DeriveOptions(strict_urdf=True, lenient_urdf=True)
    with pytest.raises(SystemExit):
        cli_main(["derive", str(ARM3_URDF), "--strict-urdf", "--lenient-urdf"])
    assert "not allowed with argument" in capsys.readouterr().err


@pytest.mark.parametrize("case", sorted(CASES) + sorted(FAILING))
def test_cli_strict_urdf_exits_2_with_one_line(case, tmp_path, capsys):
    old, new, element, *_ = CASES[case] if case in CASES else FAILING[case]
    path = _write(tmp_path, case, old, new)
    out = tmp_path / "out"
    assert cli_main(["derive", str(path), "--out", str(out), "--strict-urdf"]) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert captured.out == "" and len(lines) == 1, captured.err
    assert lines[0].startswith(f"armdyn derive: error: {path}: {element}")
    assert not out.exists()


def test_cli_refuses_a_near_miss_and_warns_with_lenient(tmp_path, capsys):
    path = _write(tmp_path, "axsi", J2_AXIS, '<axsi xyz="0 -1 0"/>')
    out = tmp_path / "out"
    line = _line(path, "axsi", J2_AXIS)
    assert cli_main(["derive", str(path), "--out", str(out)]) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"armdyn derive: error: {path}: joint 'joint2' <axsi> (line {line}): is not a URDF "
        "element (did you mean <axis>?); rename it <axis>, or derive with --lenient-urdf to "
        "keep it as a warning (the model then takes the default)"
    ]
    assert not out.exists()
    assert cli_main(["derive", str(path), "--out", str(out), "--lenient-urdf"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err == [
        f"warning: {path.name}: joint 'joint2' <axsi> (line {line}): is not a URDF "
        "element (did you mean <axis>?); it is ignored, so the axis defaults to "
        "(1, 0, 0)"
    ]
    folder = out / "arm3"
    assert cli_main(["verify", str(folder), "--states", "1"]) == 0  # not stale, no refusal
    assert capsys.readouterr().err.splitlines() == err
    for flags in ([], ["--strict-urdf"]):
        assert cli_main(["verify", str(path), *flags, "--states", "1"]) == 2
        lines = capsys.readouterr().err.splitlines()
        assert len(lines) == 1 and lines[0].startswith("armdyn verify: error: ")


def test_cli_process_strict_urdf(tmp_path):
    path = _write(tmp_path, "inertai", *CASES["inertial_inertai"][:2])
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "armdyn.cli",
            "derive",
            str(path),
            "--out",
            str(tmp_path / "out"),
            "--strict-urdf",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.splitlines() == [
        f"armdyn derive: error: {path}: link 'link1' <inertial> <inertai> (line "
        f"{_line(path, 'inertai', L1_INERTIA)}): is not a URDF element (did you mean "
        "<inertia>?); rename it <inertia>, or derive with --lenient-urdf instead of "
        "--strict-urdf to keep it as a warning (the model then takes the default)"
    ]
    assert not (tmp_path / "out").exists()
