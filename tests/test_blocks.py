"""Large functions emitted as blocks (derive.cemit.emit_blocks) and the large-tree pipeline."""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest

from armdyn.derive import cemit, codegen
from armdyn.derive.errors import GeneratedCodeError
from armdyn.derive.loader import load
from armdyn.derive.pipeline import derive
from armdyn.derive.reader import load_tree
from armdyn.derive.reference import pinocchio_reference
from armdyn.derive.verify import random_states
from helpers import example_robot_urdf

STRICT = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")


@pytest.fixture(scope="module")
def ur5_split(tmp_path_factory):
    """UR5 derived twice: as shipped (no function split) and with every function above 300
    instructions split into blocks of 97 (the path of humanoid-size trees, on a small robot)."""
    root = tmp_path_factory.mktemp("blocks")
    urdf = example_robot_urdf("ur5_robot.urdf")
    plain = derive(urdf, out=root / "plain").folder
    mp = pytest.MonkeyPatch()
    mp.setattr(cemit, "SPLIT_INSTRUCTIONS", 300)
    mp.setattr(cemit, "BLOCK_INSTRUCTIONS", 97)
    mp.setattr(codegen, "PART_INSTRUCTIONS", 1000)
    try:
        split = derive(urdf, out=root / "split").folder
    finally:
        mp.undo()
    return urdf, plain, split


def test_split_file_has_blocks_parts_and_opt(ur5_split):
    _, plain, split = ur5_split
    m_plain = json.loads((plain / "manifest.json").read_text())
    m_split = json.loads((split / "manifest.json").read_text())
    assert m_plain["c_files"]["parts"] == 2 and "opt" not in m_plain["c_files"]
    assert m_split["c_files"]["parts"] > 4 and m_split["c_files"]["opt"] == "-O1"
    text = (split / "ur5.c").read_text()
    assert "void ur5_regressor__0(" in text and "void ur5_coriolis__3(" in text


def test_split_code_gives_the_same_numbers(ur5_split, rng):
    """Every entry point of the split file equals the unsplit one to the last bit: the same
    operations in the same order, the work values crossing blocks through memory."""
    urdf, plain, split = ur5_split
    a, b = load(plain), load(split)
    for q, dq, v, acc in random_states(load_tree(urdf), 5, seed=12):
        tau = rng.uniform(-5, 5, 6)
        for key, args in (
            ("regressor", (q, dq, v, acc)),
            ("mass_matrix", (q,)),
            ("coriolis", (q, dq)),
            ("gravity", (q,)),
            ("torque", (q, dq, v, acc)),
            ("forward_dynamics", (q, dq, tau)),
        ):
            np.testing.assert_array_equal(
                getattr(b, key)(*args), getattr(a, key)(*args), err_msg=key
            )


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")
def test_split_code_is_warning_free(ur5_split, tmp_path):
    """The whole file (as a user compiles it) and each part, under -Werror -pedantic."""
    _, _, split = ur5_split
    parts = json.loads((split / "manifest.json").read_text())["c_files"]["parts"]
    for defs in ([], *([f"-DARMDYN_PART={k}"] for k in range(1, parts + 1))):
        subprocess.run(
            ["gcc", *STRICT, "-O1", *defs, "-c", str(split / "ur5.c"), "-o", str(tmp_path / "x.o")],
            check=True,
            capture_output=True,
        )


@pytest.mark.parametrize("opt", ["-O3 -fplugin=/tmp/x.so", "-o/tmp/evil", 1])
def test_manifest_opt_is_a_closed_choice(ur5_split, tmp_path, opt):
    """The manifest is not hashed: its opt level must not pass arbitrary compiler flags."""
    _, _, split = ur5_split
    folder = tmp_path / "ur5"
    shutil.copytree(split, folder)
    doc = json.loads((folder / "manifest.json").read_text())
    doc["c_files"]["opt"] = opt
    (folder / "manifest.json").write_text(json.dumps(doc))
    with pytest.raises(GeneratedCodeError, match="manifest.json.*opt"):
        load(folder)


@pytest.mark.slow
def test_talos_full_end_to_end(tmp_path):
    """Talos full (44 joints): derived with the defaults, loaded, against Pinocchio."""
    urdf = example_robot_urdf("talos_full_v2.urdf")
    manifest = derive(urdf, out=tmp_path, name="talos")
    assert manifest.nv == 44 and manifest.c_files.opt == "-O1"
    model = load(manifest)
    ref = pinocchio_reference(urdf)
    for q, dq, _, a in random_states(load_tree(urdf), 3, seed=3):
        tau = ref.rnea(q, dq, a)
        scale = max(1.0, np.abs(tau).max())
        np.testing.assert_allclose(
            model.regressor(q, dq, dq, a) @ model.theta, tau, rtol=0, atol=1e-9 * scale
        )
        M_ref = ref.mass_matrix(q)
        np.testing.assert_allclose(
            model.mass_matrix(q), M_ref, rtol=0, atol=1e-9 * np.abs(M_ref).max()
        )
