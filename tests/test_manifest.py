"""derive.manifest: the one manifest contract, its file list and its errors."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil

import pytest

from armdyn import outputs
from armdyn.derive.errors import GeneratedCodeError
from armdyn.derive.loader import load
from armdyn.derive.manifest import FORMAT, MANIFEST_FILE, Manifest, legacy_files
from armdyn.derive.pipeline import generate_code
from helpers import ARM3_GENERATED, ARM3_URDF, ROOT


def test_committed_manifest_reads_and_writes_back_byte_identical():
    manifest = Manifest.read(ARM3_GENERATED)
    assert manifest.folder == ARM3_GENERATED
    assert manifest.to_json() == (ARM3_GENERATED / MANIFEST_FILE).read_text(encoding="utf-8")
    assert manifest == generate_code(ARM3_URDF.relative_to(ROOT), "arm3").manifest


def test_file_list_is_the_sha256_of_every_other_file():
    doc = json.loads((ARM3_GENERATED / MANIFEST_FILE).read_text())
    assert doc["format"] == FORMAT == 2
    block = doc[outputs.MARKER_KEY]
    assert {k: block[k] for k in ("signature", "kind", "format")} == {
        "signature": "armdyn",
        "kind": "generated",
        "format": 1,
    }
    others = sorted(p.name for p in ARM3_GENERATED.iterdir() if p.name != MANIFEST_FILE)
    assert sorted(block["files"]) == others
    for name in others:
        assert (
            block["files"][name] == hashlib.sha256((ARM3_GENERATED / name).read_bytes()).hexdigest()
        )


def test_every_field_is_a_key_and_back():
    manifest = Manifest.read(ARM3_GENERATED)
    doc = manifest.to_dict()
    fields = {f.name for f in dataclasses.fields(Manifest)} - {"files", "folder"}
    # mimic: a key only with coupled mimic joints (so a default folder's bytes are unchanged)
    assert set(doc) == fields - {"mimic"} | {"format", outputs.MARKER_KEY}
    again = Manifest.from_dict(json.loads(json.dumps(doc)))
    assert again == manifest and again.folder is None


def test_loader_exposes_the_manifest():
    model = load(ARM3_GENERATED)
    assert model.manifest == Manifest.read(ARM3_GENERATED)
    assert model.joint_names == model.manifest.joint_names == ["joint1", "joint2", "joint3"]
    assert (model.nv, model.n_params) == (3, 30)


def _broken(tmp_path, edit):
    folder = tmp_path / "arm3"
    shutil.copytree(ARM3_GENERATED, folder)
    doc = json.loads((folder / MANIFEST_FILE).read_text())
    text = edit(doc)
    (folder / MANIFEST_FILE).write_text(text if isinstance(text, str) else json.dumps(doc))
    return folder


def _drop(key):
    def edit(doc):
        del doc[key]

    return edit


def _set(key, value):
    def edit(doc):
        doc[key] = value

    return edit


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda doc: "{not json", "is not a readable JSON manifest"),
        (lambda doc: "[1, 2]", "is not a JSON object"),
        (_set("format", 1), "has manifest format 1, this armdyn reads format 2"),
        (_drop("format"), "has manifest format None"),
        (_drop(outputs.MARKER_KEY), "lacks a valid armdyn_output block"),
        (
            _set(
                outputs.MARKER_KEY,
                {"signature": "someone", "kind": "generated", "format": 1, "files": {}},
            ),
            "lacks a valid armdyn_output block",
        ),
        (
            _set(
                outputs.MARKER_KEY,
                {"signature": "armdyn", "kind": "simulation", "format": 1, "files": {}},
            ),
            "lacks a valid armdyn_output block",
        ),
        (_drop("options"), "lacks options"),
        (_drop("theta"), "lacks theta"),
        (_set("nv", "3"), "has nv of the wrong type"),
        (_set("nv", True), "has nv of the wrong type"),
        (_set("joints", {}), "has joints of the wrong type"),
    ],
)
def test_bad_manifests_are_one_clear_error(tmp_path, edit, match):
    folder = _broken(tmp_path, edit)
    with pytest.raises(GeneratedCodeError, match=match) as info:
        Manifest.read(folder)
    message = str(info.value)
    assert "\n" not in message and "armdyn derive" in message
    assert str(folder / MANIFEST_FILE) in message


def test_missing_and_unreadable_manifest(tmp_path):
    with pytest.raises(GeneratedCodeError, match="has no manifest.json; run `armdyn derive"):
        Manifest.read(tmp_path)
    (tmp_path / MANIFEST_FILE).mkdir()
    with pytest.raises(GeneratedCodeError, match="is not a readable JSON manifest"):
        Manifest.read(tmp_path)
    (tmp_path / MANIFEST_FILE).rmdir()
    (tmp_path / MANIFEST_FILE).write_bytes(b"\xff\xfe{")
    with pytest.raises(GeneratedCodeError, match="is not a readable JSON manifest"):
        Manifest.read(tmp_path)


def test_legacy_rule_accepts_exactly_the_four_files():
    doc = {"format": 1, "name": "arm3"}
    four = ["arm3.c", "arm3.h", "manifest.json", "source.urdf"]
    assert legacy_files(doc, four) == {"arm3.c", "arm3.h", "source.urdf"}
    assert legacy_files(doc, [*four, "my_controller.c"]) is None
    assert legacy_files(doc, four[:3]) is None
    assert legacy_files({"format": 1, "name": "other"}, four) is None
    assert legacy_files({"format": 2, "name": "arm3"}, four) is None
    assert legacy_files({"format": 1}, four) is None
    assert legacy_files([], four) is None
