"""armdyn study: the main job end to end (derive if stale, verify, simulate all, report)."""

from __future__ import annotations

import json
import shutil

import pytest
from conftest import ROOT

from armdyn import study
from armdyn.cli import main


def _fresh(root) -> bool:
    from armdyn.derive.pipeline import generate_code, stale_files

    code = generate_code(root / "urdf" / "arm3.urdf", "arm3", label="urdf/arm3.urdf")
    return not stale_files(root / "generated" / "arm3", code)


def test_study_writes_metrics_figures_and_report(tmp_path, capsys, monkeypatch):
    # A stale generated/arm3 would be re-derived inside the repository: fail before that
    # (test_codegen.py::test_committed_arm3_is_not_stale says what to run).
    assert _fresh(ROOT)
    monkeypatch.chdir(ROOT)
    assert main(["study", "--out", str(tmp_path / "out")]) == 0
    out = tmp_path / "out"
    report = (out / "report.md").read_text()
    assert "all checks passed" in report and "| paper-sin | fuzzy |" in report
    runs = json.loads((out / "metrics.json").read_text())["runs"]
    assert {(r["scenario"], r["controller"]) for r in runs} >= {
        ("paper-cos", "fixed"), ("paper-cos", "fuzzy"), ("paper-sin", "fixed"),
        ("paper-sin", "fuzzy")}
    assert len(list(out.glob("*.png"))) >= 6
    assert "generated/arm3 is up to date" in capsys.readouterr().out


@pytest.mark.parametrize("state", ["missing", "edited", "old manifest"])
def test_study_derives_a_stale_folder_like_the_committed_one(tmp_path, monkeypatch, capsys,
                                                            state):
    (tmp_path / "urdf").mkdir()
    shutil.copy(ROOT / "urdf" / "arm3.urdf", tmp_path / "urdf" / "arm3.urdf")
    folder = tmp_path / "generated" / "arm3"
    if state != "missing":
        shutil.copytree(ROOT / "generated" / "arm3", folder)
    if state == "edited":
        (folder / "arm3.c").write_text((folder / "arm3.c").read_text() + "/* edited */\n")
    if state == "old manifest":
        manifest = json.loads((folder / "manifest.json").read_text())
        del manifest["options"]
        (folder / "manifest.json").write_text(json.dumps(manifest))
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(study, "_checkout", lambda: tmp_path)
    assert main(["study", "--out", str(tmp_path / "out")]) == 0
    assert "[1/4] derived generated/arm3" in capsys.readouterr().out
    for f in (ROOT / "generated" / "arm3").iterdir():
        assert (tmp_path / "generated" / "arm3" / f.name).read_bytes() == f.read_bytes()
    assert _fresh(tmp_path)
