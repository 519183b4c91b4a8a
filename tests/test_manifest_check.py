"""load and verify check a generated folder's files against the sha256 in its manifest.

Each generated file is edited in turn in a copy of generated/arm3: ``load`` refuses it with
one line naming the file (before compiling anything), ``verify`` fails its ``files`` check.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from armdyn.derive.errors import GeneratedCodeError
from armdyn.derive.library import compile_library, edited_files
from armdyn.derive.loader import load
from armdyn.derive.manifest import Manifest
from armdyn.derive.reference import pinocchio_reference
from armdyn.derive.verify import run_checks
from helpers import ARM3_GENERATED, ARM3_URDF


@pytest.fixture(scope="module")
def module_cache(tmp_path_factory) -> Path:
    """One compile cache for this module (the edited code compiles once per edit)."""
    return tmp_path_factory.mktemp("cache")


@pytest.fixture
def folder(tmp_path, module_cache, monkeypatch) -> Path:
    """A private copy of generated/arm3, with the module's cache."""
    monkeypatch.setenv("ARMDYN_CACHE", str(module_cache))
    copy = tmp_path / "arm3"
    shutil.copytree(ARM3_GENERATED, copy)
    return copy


def _replace(path: Path, old: str, new: str) -> None:
    text = path.read_text(encoding="utf-8")
    assert old in text
    path.write_text(text.replace(old, new), encoding="utf-8")


def _double_gravity(folder):  # the edit: g = 9.81 -> 19.81 in the C
    _replace(folder / "arm3.c", " = 9.81;", " = 19.81;")


def _header_comment(folder):
    (folder / "arm3.h").write_text((folder / "arm3.h").read_text() + "/* note */\n")


def _heavier_urdf(folder):
    _replace(folder / "source.urdf", '<mass value="15.0"/>', '<mass value="16.0"/>')


def _manifest_urdf_hash(folder):
    doc = json.loads((folder / "manifest.json").read_text())
    doc["urdf"]["sha256"] = "0" * 64
    (folder / "manifest.json").write_text(json.dumps(doc, indent=2))


def _manifest_file_list(folder):  # the manifest lies about the C: the C is named
    doc = json.loads((folder / "manifest.json").read_text())
    doc["armdyn_output"]["files"]["arm3.c"] = "0" * 64
    (folder / "manifest.json").write_text(json.dumps(doc, indent=2))


EDITS = {  # edit -> the file the error names
    "double_gravity": (_double_gravity, "arm3.c"),
    "header_comment": (_header_comment, "arm3.h"),
    "heavier_urdf": (_heavier_urdf, "source.urdf"),
    "manifest_urdf_hash": (_manifest_urdf_hash, "manifest.json"),
    "manifest_file_list": (_manifest_file_list, "arm3.c"),
}


def _cache_files(cache: Path) -> list[str]:
    return sorted(str(p.relative_to(cache)) for p in cache.rglob("*"))


@pytest.mark.parametrize("edit", sorted(EDITS))
def test_load_refuses_an_edited_file_and_verify_fails_its_check(edit, folder, module_cache, capsys):
    apply, named = EDITS[edit]
    apply(folder)
    before = _cache_files(module_cache)
    with pytest.raises(GeneratedCodeError) as err:
        load(folder)
    message = str(err.value)
    assert "\n" not in message and message.startswith(str(folder / named))
    assert "re-derive" in message and "armdyn derive" in message and "restore" in message
    with pytest.raises(GeneratedCodeError, match=named):
        compile_library(folder)
    assert _cache_files(module_cache) == before  # refused before compiling anything
    assert list(edited_files(Manifest.read(folder))) == [named]

    report = run_checks(folder, n_states=2)
    assert not report.check("files").passed and report.check("files").error == 1.0
    assert not report.passed
    warning = capsys.readouterr().err.splitlines()
    assert len(warning) == 1 and named in warning[0] and "allow_edited" in warning[0]


def test_doubled_gravity_is_what_an_explicit_override_computes(folder, capsys):
    """The escape hatch compiles the edited C, warns on every load, and verify's numeric
    checks show the damage the files check names."""
    _double_gravity(folder)
    ref = pinocchio_reference(ARM3_URDF)
    q = np.array([0.3, -0.8, 1.1])
    for _ in range(2):
        model = load(folder, allow_edited=True)
        np.testing.assert_allclose(
            model.gravity(q), ref.gravity(q) * 19.81 / 9.81, rtol=0, atol=1e-12
        )
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2 and all("arm3.c" in line for line in lines)
    report = run_checks(folder, n_states=2)
    assert not report.check("yt_vs_pinocchio").passed and not report.check("stale").passed


def test_a_missing_file_is_named(folder):
    (folder / "arm3.h").unlink()
    with pytest.raises(GeneratedCodeError, match=r"arm3\.h: is missing"):
        load(folder)


def test_an_unreadable_manifest_is_named(folder):
    (folder / "manifest.json").write_text('{"format": 2, ')
    for call in (load, run_checks):
        with pytest.raises(GeneratedCodeError, match="manifest.json"):
            call(folder)


def test_a_consistent_manifest_edit_is_metadata_that_verify_calls_stale(folder):
    """The manifest cannot hash itself: an edit that keeps it consistent (here a joint
    limit) loads, and verify's staleness check, which re-derives, reports it."""
    doc = json.loads((folder / "manifest.json").read_text())
    doc["joints"][0]["effort"] = 1.0 + float(doc["joints"][0].get("effort") or 0.0)
    (folder / "manifest.json").write_text(json.dumps(doc, indent=2))
    assert edited_files(Manifest.read(folder)) == {}
    load(folder)
    report = run_checks(folder, n_states=2)
    assert report.check("files").passed and not report.check("stale").passed


def test_a_hand_made_folder_with_its_own_hashes_loads(folder):
    """Code edited on purpose is accepted once the manifest lists it (what derive does)."""
    _double_gravity(folder)
    manifest = Manifest.read(folder)
    sha = hashlib.sha256((folder / "arm3.c").read_bytes()).hexdigest()
    dataclasses.replace(manifest, files={**manifest.files, "arm3.c": sha}).write(folder)
    q = np.array([0.3, -0.8, 1.1])
    G = load(folder).gravity(q)
    np.testing.assert_allclose(
        G, pinocchio_reference(ARM3_URDF).gravity(q) * 19.81 / 9.81, rtol=0, atol=1e-12
    )


def test_the_command_line_names_the_edited_file(folder, module_cache):
    _double_gravity(folder)
    env = {**os.environ, "ARMDYN_CACHE": str(module_cache)}
    proc = subprocess.run(
        [sys.executable, "-m", "armdyn", "verify", str(folder), "--states", "2"],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 1, proc.stderr
    rows = [
        line
        for line in proc.stdout.splitlines()
        if line.startswith("generated files match the manifest")
    ]
    assert len(rows) == 1 and rows[0].split()[-1] == "NO"
    errs = proc.stderr.splitlines()
    assert len(errs) == 1 and "arm3.c" in errs[0] and "Traceback" not in proc.stderr
