"""armdyn study: the main job end to end (derive if stale, verify, simulate all, report)."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from armdyn import packaged, study
from armdyn.cli import main
from helpers import ROOT


def _fresh(root) -> bool:
    from armdyn.derive.pipeline import generate_code, stale_files

    code = generate_code(root / "urdf" / "arm3.urdf", "arm3", label="urdf/arm3.urdf")
    return not stale_files(root / "generated" / "arm3", code)


def _snapshot(root: Path) -> dict[str, tuple[bytes, int]]:
    return {
        str(p.relative_to(root)): (p.read_bytes(), p.stat().st_mtime_ns)
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def _data_root(tmp_path: Path, state: str) -> Path:
    """A copy of the packaged data: ``fresh``, ``missing``, ``edited``, ``old manifest`` or
    ``wrong`` (gravity 9.80 in the C: stale, and simulations on it would differ)."""
    root = tmp_path / "data"
    (root / "urdf").mkdir(parents=True)
    shutil.copy(ROOT / "urdf" / "arm3.urdf", root / "urdf" / "arm3.urdf")
    folder = root / "generated" / "arm3"
    if state == "missing":
        return root
    shutil.copytree(ROOT / "generated" / "arm3", folder)
    c = folder / "arm3.c"
    if state == "edited":
        c.write_text(c.read_text() + "/* edited */\n")
    if state == "wrong":
        c.write_text(c.read_text().replace(" = 9.81", " = 9.80"))
    if state == "old manifest":
        manifest = json.loads((folder / "manifest.json").read_text())
        del manifest["options"]
        (folder / "manifest.json").write_text(json.dumps(manifest))
    return root


def _one_scenario(monkeypatch, name: str = "paper-cos") -> None:
    """The study runs one scenario instead of all: the tests of its derive logic stay quick."""
    import armdyn.sim.scenario

    monkeypatch.setattr(armdyn.sim.scenario, "resolve", lambda _: [name])


def _derived(out: Path) -> Path:
    """arm3 derived like the packaged folder, into ``out/arm3``."""
    from armdyn.derive.pipeline import derive

    return derive(ROOT / "urdf" / "arm3.urdf", out=out, name="arm3", label="urdf/arm3.urdf").folder


def _links(report: str) -> list[str]:
    return re.findall(r"\]\(([^)]+)\)", report)


@pytest.mark.slow
def test_study_writes_metrics_figures_and_report(tmp_path, capsys, monkeypatch):
    # A stale generated/arm3 would be re-derived inside the repository: fail before that
    # (test_codegen.py::test_committed_arm3_is_not_stale says what to run).
    assert _fresh(ROOT)
    monkeypatch.chdir(tmp_path)
    assert main(["study", "--out", "out"]) == 0
    out = tmp_path / "out"
    report = (out / "report.md").read_text()
    assert "all checks passed" in report and "| paper-sin | fuzzy | - | fuzzy |" in report
    doc = json.loads((out / "metrics.json").read_text())
    assert "report.md" in doc["armdyn_output"]["files"]  # one signed, all-or-nothing folder
    assert doc["armdyn_output"]["kind"] == "study"
    assert {(r["scenario"], r["controller"]) for r in doc["runs"]} >= {
        ("paper-cos", "fixed"),
        ("paper-cos", "fuzzy"),
        ("paper-sin", "fixed"),
        ("paper-sin", "fuzzy"),
    }
    assert len(list(out.glob("*.png"))) == 9
    assert "generated/arm3 is up to date" in capsys.readouterr().out
    # every link points into the output folder, at a file that is there
    links = _links(report)
    assert len(links) == len(doc["runs"]) + 9
    for link in links:
        assert "/" not in link and (out / link).is_file(), link
    # rows of a sweep can be told apart: (scenario, controller, swept value) is unique
    rows = [line.split(" | ")[:3] for line in report.splitlines() if line.startswith("| sweep")]
    assert len(rows) == sum(r["sweep"] is not None for r in doc["runs"])
    assert len({tuple(r) for r in rows}) == len(rows)
    assert ["| sweep-payload", "fuzzy", "payload = 2.5 kg"] in rows
    assert ["| sweep-eps", "fixed", "eps_min = 0 W"] in rows
    assert ["| sweep-L", "fuzzy", "L: fuzzy reference"] in rows


@pytest.mark.parametrize("state", ["missing", "edited", "old manifest"])
def test_checkout_study_derives_a_stale_folder_in_place(tmp_path, monkeypatch, capsys, state):
    root = _data_root(tmp_path, state)
    monkeypatch.setattr(packaged, "data_root", lambda: root)
    monkeypatch.setattr(packaged, "is_checkout", lambda: True)
    _one_scenario(monkeypatch)
    monkeypatch.chdir(tmp_path)
    argv = ["study", "--out", str(tmp_path / "out")]
    if state == "edited":  # a file edited by hand is the user's: replaced only with --force
        before = _snapshot(root)
        assert main(argv) == 2
        err = capsys.readouterr().err.splitlines()
        assert err[-1].startswith("armdyn study: error: ") and "arm3.c changed" in err[-1]
        assert _snapshot(root) == before and not (tmp_path / "out").exists()
        argv.append("--force")
    assert main(argv) == 0
    assert "[1/4] derived generated/arm3" in capsys.readouterr().out
    for f in (ROOT / "generated" / "arm3").iterdir():
        assert (root / "generated" / "arm3" / f.name).read_bytes() == f.read_bytes()
    assert _fresh(root)


def test_installed_study_never_writes_into_the_package(tmp_path, monkeypatch, capsys):
    """An installed armdyn (not a checkout) with a stale packaged folder: derive elsewhere,
    simulate on that, say so, and leave the package folder byte for byte as it was."""
    from armdyn.derive.loader import load
    from armdyn.sim.study import run_study

    root = _data_root(tmp_path, "wrong")
    before = _snapshot(root)
    monkeypatch.setattr(packaged, "data_root", lambda: root)
    monkeypatch.setattr(packaged, "is_checkout", lambda: False)
    _one_scenario(monkeypatch)
    monkeypatch.chdir(tmp_path)
    assert main(["study", "--out", str(tmp_path / "out")]) == 0
    said = capsys.readouterr().out
    line = next(x for x in said.splitlines() if x.startswith("[1/4]"))
    assert "installed generated/arm3 is stale" in line and "left as it is" in line
    assert _snapshot(root) == before
    temp = Path(re.search(r"into (\S+) for this run", line).group(1))
    assert not temp.exists()  # the private copy is gone after the run
    assert "installed generated/arm3 is stale" in (tmp_path / "out" / "report.md").read_text()
    # the runs used a fresh derivation, not the wrong packaged C (gravity 9.80)
    runs = json.loads((tmp_path / "out" / "metrics.json").read_text())["runs"]
    key = str(packaged.packaged_generated())
    fresh = _derived(tmp_path / "ref")
    _, ref = run_study(["paper-cos"], progress=None, figures=False, models={key: load(fresh)})
    _, bad = run_study(
        ["paper-cos"],
        progress=None,
        figures=False,
        models={key: load(root / "generated" / "arm3", allow_edited=True)},
    )
    for got, want, wrong in zip(runs, ref["runs"], bad["runs"], strict=True):
        np.testing.assert_allclose(got["rms"], want["rms"], rtol=0, atol=0)
        assert np.abs(np.subtract(got["rms"], wrong["rms"])).max() > 1e-9


def test_staleness_is_decided_by_the_check_id_not_its_label(tmp_path, monkeypatch):
    from armdyn.derive import verify_report

    root = _data_root(tmp_path, "edited")
    monkeypatch.setitem(verify_report.CHECKS, "stale", "a reworded label")
    assert study._verify_or_none(root / "generated" / "arm3") is None
    fresh = study._verify_or_none(_derived(tmp_path / "fresh"))
    assert fresh is not None and fresh.check("stale").label == "a reworded label"


def test_foreign_output_is_refused_before_any_work(tmp_path, monkeypatch, capsys):
    from armdyn.derive import verify

    def no_work(*args, **kwargs):
        raise AssertionError("study started working on a refused output")

    monkeypatch.setattr(verify, "run_checks", no_work)
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me\n")
    assert main(["study", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("armdyn study: error:") and str(out) in err
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


def test_study_help_is_plain_text(capsys):
    with pytest.raises(SystemExit) as info:
        main(["study", "--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    assert "derive it again if it is stale" in text and "report.md" in text
    for markup in ("``", ":func:", ":data:", "**"):
        assert markup not in text


def _entry(controller: str, **kw) -> dict:
    """A metrics entry as metrics.json holds it (the keys report.md reads)."""
    e = {
        "scenario": "s",
        "controller": controller,
        "L": 1.0 if controller == "fixed" else None,
        "sweep": None,
        "file": f"s__{controller}.npz",
        "status": "finished",
        "diverged_at": None,
        "cause": None,
        "rms_tail": [1e-4, 2e-2],
        "max_abs": [1e-3, 5e-2],
        "peak_torque": [10.0, 20.0],
        "rho_hat_final": 1.5,
        "tracking": {"fraction": 0.1, "amplitude": [0.1, 0.1], "not_tracking": ["joint2"]},
    }
    e.update(kw)
    return e


def test_report_says_which_runs_do_not_track():
    """report.md's run table has a "tracks" column: yes, no with the joints, or empty for
    a diverged run; every row has the header's cells."""
    doc = {
        "runs": [
            _entry("fixed"),
            _entry(
                "fuzzy",
                tracking={"fraction": 0.1, "amplitude": [0.1, 0.1], "not_tracking": []},
            ),
            _entry(
                "slotine-li",
                status="diverged",
                diverged_at=0.25,
                cause={"cause": "robust-gain", "message": "m"},
                rms_tail=None,
                max_abs=None,
                peak_torque=None,
                rho_hat_final=None,
                tracking=None,
            ),
        ]
    }
    report = study.report_markdown("table", doc, {}, "note")
    table = [line for line in report.splitlines() if line.startswith("| ")]
    header, *rows = table
    cells = [c.strip() for c in header.strip("|").split("|")]
    assert cells[-2:] == ["tracks", "file"]
    assert "exceeds 10 % of their reference amplitude" in report
    got = [[c.strip() for c in row.strip("|").split("|")] for row in rows]
    assert all(len(c) == len(cells) for c in got), got
    assert [c[-2] for c in got] == ["no: joint2", "yes", ""]
    assert got[2][4].startswith("diverged at t = 0.250 s (robust-gain)")
