"""armdyn verify: passes on good robots, fails when the generated code is wrong."""

from __future__ import annotations

import json
import re
import shutil

import pytest

from armdyn.derive.pipeline import DeriveOptions
from armdyn.derive.verify import run_checks
from armdyn.derive.verify_report import CHECKS, format_report
from helpers import ARM3_GENERATED, ARM3_URDF, run_armdyn

STABLE_IDS = (  # the ids callers and docs/derive.md rely on: renaming one breaks them
    # (in report order: the compiled.* rows in the entry-point registry's order)
    "parsers.joints",
    "parsers.theta",
    "parsers.placements",
    "files",
    "stale",
    "m_symmetric",
    "m_positive_definite",
    "m_vs_crba",
    "skew",
    "christoffel",
    "yt_vs_pinocchio",
    "yt_vs_rnea",
    "mimic.rnea",
    "mimic.crba",
    "compiled.regressor",
    "compiled.mass_matrix",
    "compiled.coriolis",
    "compiled.gravity",
    "compiled.torque",
    "compiled.regressor_transpose",
    "compiled.forward_dynamics",
    "fd_vs_aba",
    "dtau_vs_pinocchio",
    "rnea_derivatives_vs_pinocchio",
    "dddq_vs_pinocchio",
)


def test_verify_passes_on_every_robot(derived):
    report = run_checks(derived, n_states=10)
    assert tuple(c.id for c in report.checks) == tuple(  # the mimic rows: --mimic couple only
        i for i in STABLE_IDS if not i.startswith("mimic.")
    )
    assert report.passed, format_report(report)
    for key in ("yt_vs_pinocchio", "yt_vs_rnea"):
        assert report.check(key).error <= 1e-9


def test_check_ids_are_stable_unique_and_snake_case():
    assert tuple(CHECKS) == STABLE_IDS
    assert len(set(CHECKS.values())) == len(CHECKS)  # labels tell rows apart too
    for key in CHECKS:
        assert re.fullmatch(r"[a-z][a-z_]*(\.[a-z][a-z_]*)?", key), key


def test_check_ids_are_listed_in_the_docs():
    from helpers import ROOT

    doc = (ROOT / "docs" / "derive.md").read_text()
    for key in CHECKS:
        assert f"`{key}`" in doc, key


def test_verify_accepts_a_urdf():
    report = run_checks(ARM3_URDF, n_states=5)
    assert report.passed
    assert "stale" not in {c.id for c in report.checks}  # a URDF has no folder to be stale
    with pytest.raises(KeyError, match="no check 'stale'"):
        report.check("stale")


def test_json_rows_carry_ids_and_labels():
    proc = run_armdyn("verify", str(ARM3_GENERATED), "--json", "--states", "2")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert [r["id"] for r in doc["checks"]] == [i for i in STABLE_IDS if not i.startswith("mimic.")]
    assert all(r["check"] == CHECKS[r["id"]] and r["pass"] is True for r in doc["checks"])
    assert doc["passed"] is True and doc["name"] == "arm3"


def test_verify_handles_continuous_joints(tmp_path):
    """Pinocchio stores a continuous joint as (cos q, sin q): verify must convert q."""
    path = tmp_path / "arm3_continuous.urdf"
    path.write_text(ARM3_URDF.read_text().replace('type="revolute"', 'type="continuous"'))
    report = run_checks(path, n_states=5)
    assert report.passed, format_report(report)


def _massless_finger(tmp_path):
    """arm3 with a finger link without <inertial> on a revolute joint: M singular (Romeo)."""
    text = ARM3_URDF.read_text()
    last = text.rfind("</joint>") + len("</joint>")
    child = re.findall(r'<child link="([^"]+)"', text)[-1]
    finger = (
        f'<link name="finger"/><joint name="finger_joint" type="revolute">'
        f'<parent link="{child}"/><child link="finger"/><origin xyz="0 0 0.05"/>'
        '<axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
        "</joint>"
    )
    path = tmp_path / "arm3_finger.urdf"
    path.write_text(text[:last] + finger + text[last:])
    return path


def test_massless_joint_makes_the_inverse_checks_not_applicable(tmp_path):
    """A joint moving only massless links gives M a zero row: the checks of q̈ do not apply
    (Pinocchio's aba is NaN too) and say why; every other check runs and passes, and M is
    still checked: positive definite on the other joints, exactly zero on the finger's."""
    report = run_checks(_massless_finger(tmp_path), n_states=4)
    skipped = {c.id for c in report.checks if c.skipped}
    assert skipped == {"compiled.forward_dynamics", "fd_vs_aba", "dddq_vs_pinocchio"}
    assert all(
        "'finger_joint'" in c.skipped and "singular" in c.skipped
        for c in report.checks
        if c.skipped
    )
    assert report.passed, format_report(report)
    ran = [c for c in report.checks if not c.skipped]
    assert len(ran) == len(STABLE_IDS) - 2 - 2 - 3  # a URDF: no "files", "stale"; no mimic
    assert all(c.error <= c.tol for c in ran)
    assert report.check("m_positive_definite").error < 0  # a margin, not a tie at zero
    text = format_report(report)
    assert "all applicable checks passed (3 not applicable)" in text
    assert "not applicable (compiled.forward_dynamics, fd_vs_aba, dddq_vs_pinocchio)" in text
    rows = {r["id"]: r for r in report.as_dict()["checks"]}
    assert rows["fd_vs_aba"]["skipped"] and rows["m_vs_crba"]["skipped"] is None


def test_a_robot_without_any_inertial_verifies_its_regressor(tmp_path):
    """A kinematics-only URDF (no <inertial> at all: what identification may start from):
    M = 0, checked as such; the rows of q̈ do not apply; no crash."""
    path = tmp_path / "bare.urdf"
    path.write_text(
        '<robot name="bare"><link name="l0"/><link name="l1"/><link name="l2"/>'
        '<joint name="j1" type="revolute"><parent link="l0"/><child link="l1"/>'
        '<origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        '<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>'
        '<origin xyz="0.2 0 0"/><axis xyz="0 1 0"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    report = run_checks(path, n_states=2)
    assert report.passed, format_report(report)
    assert {c.id for c in report.checks if c.skipped} == {
        "compiled.forward_dynamics",
        "fd_vs_aba",
        "dddq_vs_pinocchio",
    }
    assert report.check("m_positive_definite").error == 0.0  # M is exactly zero
    assert "2 joint(s) ('j1', 'j2')" in report.check("fd_vs_aba").skipped


def test_a_massless_joint_does_not_hide_a_singular_mass_matrix(tmp_path):
    """The zero rows are tested, not assumed: the positive-definiteness margin is the smallest
    eigenvalue off the massless joints less their largest entry in M."""
    import numpy as np

    from armdyn.derive.verify_dynamics import pd_margin

    M = np.diag([2.0, 1.0, 0.0])
    light = np.array([2])
    np.testing.assert_allclose(pd_margin(M, light), 1.0, rtol=0, atol=1e-15)
    M[2, 0] = M[0, 2] = 1e-3  # the finger's row is not zero: the margin drops by 2e-3
    np.testing.assert_allclose(pd_margin(M, light), 1.0 - 2e-3, rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        pd_margin(np.diag([2.0, -1.0, 0.0]), light), -1.0, rtol=0, atol=1e-15
    )


def test_bad_manifest_is_one_clear_error(tmp_path, capsys):
    from armdyn.cli import main

    folder = tmp_path / "arm3"
    shutil.copytree(ARM3_GENERATED, folder)
    manifest = json.loads((folder / "manifest.json").read_text())
    del manifest["options"]
    (folder / "manifest.json").write_text(json.dumps(manifest))
    assert main(["verify", str(folder)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "lacks options" in err[0]


def test_unwritable_cache_is_one_clear_error(tmp_path, capsys, monkeypatch):
    from armdyn.cli import main

    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("ARMDYN_CACHE", str(blocker / "cache"))
    assert main(["derive", str(ARM3_URDF), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "ARMDYN_CACHE" in err[0]
    assert not (tmp_path / "out" / "arm3").exists()


def test_verify_fails_on_tampered_code(tmp_path):
    folder = tmp_path / "arm3"
    shutil.copytree(ARM3_GENERATED, folder)
    c = (folder / "arm3.c").read_text()
    i = c.index("int arm3_regressor(")
    j = c.index(" = 9.81", i) if " = 9.81" in c[i:] else None
    assert j is not None, "expected gravity folded into the regressor"
    (folder / "arm3.c").write_text(c[:j] + " = 9.80" + c[j + len(" = 9.81") :])
    report = run_checks(folder, n_states=5)
    failed = {c.id for c in report.checks if not c.passed}
    assert {"compiled.regressor", "stale", "yt_vs_pinocchio"} <= failed
    assert not report.passed and not report.check("stale").passed
    proc = run_armdyn("verify", str(folder), "--json")
    assert proc.returncode == 1
    assert json.loads(proc.stdout)["passed"] is False


def test_inertia_check_warn_round_trips_through_the_folder(tmp_path):
    from armdyn.derive.pipeline import DeriveOptions, derive

    path = tmp_path / "odd.urdf"
    path.write_text(
        ARM3_URDF.read_text().replace(
            '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.02"/>',
            '<inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.02"/>',
        )
    )
    folder = derive(path, out=tmp_path / "gen", options=DeriveOptions(inertia="warn")).folder
    assert "--inertia-check warn" in (folder / "arm3.c").read_text()[:300]
    report = run_checks(folder, n_states=3)
    assert report.passed, format_report(report)


def test_verify_shows_what_reading_the_urdf_warned_about(tmp_path, capsys):
    from armdyn.cli import main

    text = ARM3_URDF.read_text()
    bad = tmp_path / "axsi.urdf"
    bad.write_text(text.replace("<axis", "<axsi", 1))
    assert "<axsi" in bad.read_text()
    code = main(["verify", str(bad), "--states", "2", "--lenient-urdf"])
    err = capsys.readouterr().err.splitlines()
    assert code == 0  # the model is consistent; the warning says it may not be the intended one
    assert [line for line in err if "<axsi>" in line and "did you mean <axis>" in line]
    report = run_checks(bad, n_states=2, options=DeriveOptions(lenient_urdf=True))
    assert any(w.startswith("axsi.urdf: joint 'joint1' <axsi>") for w in report.warnings)
    assert "warnings" in report.as_dict()


_ARM3 = ARM3_URDF.read_text()
WARNING_URDFS = {
    # id -> (old text, new text, derive flags, a phrase of the warning)
    "vendor-element": (
        '<axis xyz="0 -1 0"/>',
        '<axis xyz="0 -1 0"/><joint_properties damping="0.1" friction="0"/>',
        [],
        "<joint_properties>",
    ),
    "misplaced-element": (
        '<link name="tip"/>',
        '<link name="tip"><calibration rising="0"/></link>',
        [],
        "is not allowed in <link>",
    ),
    "gazebo-property": (
        '<link name="tip"/>',
        '<link name="tip"><mu1>0.2</mu1></link>',
        [],
        "Gazebo property",
    ),
    "repeated-element": (
        '<mass value="5.0"/>',
        '<mass value="5.0"/><mass value="6.0"/>',
        [],
        "has 2 <mass> elements",
    ),
    "near-miss-lenient": (
        '<axis xyz="0 -1 0"/>',
        '<axsi xyz="0 -1 0"/>',
        ["--lenient-urdf"],
        "did you mean <axis>",
    ),
    "unnamed-robot": ('<robot name="arm3">', "<robot>", [], "has no name"),
    "impossible-inertia-kept": (
        'iyy="1.25" iyz="0" izz="1.25"',
        'iyy="0.1" iyz="0" izz="1.25"',
        ["--inertia-check", "warn"],
        "triangle inequality",
    ),
    "massless-link": (
        '<mass value="5.0"/>\n      <inertia ixx="0" ixy="0" ixz="0" '
        'iyy="0.4166666666666667" iyz="0" izz="0.4166666666666667"/>',
        '<mass value="0"/>',
        [],
        "has no mass but carries",
    ),
    "massless-subtree": (
        '<mass value="15.0"/>\n      <inertia ixx="0" ixy="0" ixz="0" '
        'iyy="1.25" iyz="0" izz="1.25"/>',
        '<mass value="0"/>',
        [],
        "moves only massless links",
    ),
    "mimic-kept-independent": (
        '<child link="link2"/>',
        '<child link="link2"/><mimic joint="joint2"/>',
        [],
        "mimics 'joint2'",
    ),
}


@pytest.mark.parametrize("case", sorted(WARNING_URDFS))
def test_a_folder_is_not_stale_right_after_a_derive_that_warned(case, tmp_path, capsys):
    """The warnings recorded in the manifest name no file, so verify's re-derivation from
    the folder's source.urdf gives the same bytes as the derive from the user's file."""
    from armdyn.cli import main

    old, new, flags, phrase = WARNING_URDFS[case]
    assert old in _ARM3, case
    (tmp_path / "robots").mkdir()
    urdf = tmp_path / "robots" / "my_robot.urdf"
    urdf.write_text(_ARM3.replace(old, new, 1))
    assert (
        main(["derive", str(urdf), "--out", str(tmp_path / "gen"), "--name", "mine", *flags]) == 0
    )
    warned = [w for w in capsys.readouterr().err.splitlines() if phrase in w]
    assert warned and all(w.startswith("warning: my_robot.urdf: ") for w in warned), warned
    report = run_checks(tmp_path / "gen" / "mine", n_states=2)
    assert report.check("stale").passed and report.check("files").passed
    assert report.passed, format_report(report)
    assert [w for w in report.warnings if phrase in w] == [w[len("warning: ") :] for w in warned]


@pytest.mark.parametrize("drift", [False, True], ids=["same-toolchain", "other-casadi"])
def test_staleness_under_another_toolchain_passes_with_a_note(monkeypatch, drift):
    """Differing bytes make a folder stale only when the generator's versions are the ones
    recorded in its manifest; across versions (e.g. the packaged arm3 under another
    CasADi, measured: casadi 3.7.2 writes 2 files differently) the row passes and a note
    names the versions. The byte difference is simulated here; the versions are real."""
    import armdyn.derive.verify as verify

    monkeypatch.setattr(verify, "stale_files", lambda folder, code: ["arm3.c", "arm3.h"])
    if drift:
        real = verify.tool_versions()
        monkeypatch.setattr(verify, "tool_versions", lambda: {**real, "casadi": "0.0.1"})
    report = run_checks(ARM3_GENERATED, n_states=2)
    assert report.check("stale").passed is drift
    notes = [w for w in report.warnings if "differ in bytes" in w]
    assert len(notes) == int(drift)
    if drift:
        assert "casadi 3." in notes[0] and "(installed: 0.0.1)" in notes[0]


def test_a_wrong_regressor_transpose_fails_its_row(arm3):
    """The row compares NAME_regressor_transpose with Yᵀ r of the compiled Y: an error of
    1e-6 in one entry (a thousand times the tolerance) fails it; the right one passes."""
    import numpy as np

    from armdyn.derive import verify
    from armdyn.derive.reader import load_tree
    from armdyn.derive.regressor import build_model

    tree = load_tree(ARM3_URDF)
    sym, states = build_model(tree), verify.random_states(tree, 3, seed=1)

    class Off:  # the compiled model, one entry of Yᵀ r off by 1e-6
        def __getattr__(self, key):
            return getattr(arm3, key)

        def regressor_transpose(self, *args):
            out = arm3.regressor_transpose(*args)
            out[4] += 1e-6
            return out

    def row(model):
        rows = verify._compiled_vs_casadi(sym, model, states, sym.theta, 1.0)
        return next(c for c in rows if c.id == "compiled.regressor_transpose")

    assert row(arm3).passed and not row(arm3).skipped
    assert not row(Off()).passed
    assert np.isfinite(row(Off()).error)
