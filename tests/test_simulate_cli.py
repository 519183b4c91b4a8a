"""``armdyn simulate``: outputs, reproducibility, one-line errors without output."""

from __future__ import annotations

import json

import numpy as np
import pytest
from armdyn.sim.scenario import load_scenario

from armdyn.cli import main

KEYS = {"scenario", "controller", "L", "rms", "rms_tail", "max_abs", "peak_torque",
        "rho_hat_final"}


@pytest.fixture(scope="module")
def paper_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "out"
    assert main(["simulate", "--scenario", "paper", "--out", str(out)]) == 0
    return out


def test_paper_outputs(paper_out):
    doc = json.loads((paper_out / "metrics.json").read_text())
    runs = doc["runs"]
    assert [(r["scenario"], r["controller"]) for r in runs] == [
        ("paper-cos", "fixed"), ("paper-cos", "fuzzy"), ("paper-sin", "fixed"),
        ("paper-sin", "fuzzy")]
    for r in runs:
        assert set(r) >= KEYS
        assert (r["L"] is None) == (r["controller"] == "fuzzy")
        assert len(r["rms_tail"]) == 3 and max(r["rms_tail"]) <= 1e-3
        with np.load(paper_out / r["file"]) as z:
            assert z["q"].shape == (10001, 3) and np.all(np.isfinite(z["tau"]))
    for name in ("paper-cos", "paper-sin"):
        for kind in ("errors", "adaptation", "torques"):
            assert (paper_out / f"fig-{name}-{kind}.png").read_bytes()[:4] == b"\x89PNG"


def test_rerun_is_bit_identical(paper_out, tmp_path):
    again = tmp_path / "again"
    assert main(["simulate", "--scenario", "paper", "--out", str(again)]) == 0
    names = sorted(p.name for p in paper_out.iterdir())
    assert names == sorted(p.name for p in again.iterdir())
    for name in names:
        assert (paper_out / name).read_bytes() == (again / name).read_bytes(), name


def _one_line_error(capsys, argv, out, match):
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code != 0
    assert "\n" not in err and err.startswith("armdyn simulate: error:") and match in err, err
    assert not out.exists()


def test_unknown_scenario_name(capsys, tmp_path):
    out = tmp_path / "out"
    _one_line_error(capsys, ["simulate", "--scenario", "nope", "--out", str(out)], out,
                    "unknown scenario")


def test_bad_gain_in_file(capsys, tmp_path):
    data = json.loads(json.dumps(load_scenario("paper-cos").settings))
    data["Kd"] = [30, -30, 30]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    out = tmp_path / "out"
    _one_line_error(capsys, ["simulate", "--scenario", str(path), "--out", str(out)], out,
                    f"{path}: Kd[1]:")


def test_divergence_is_one_line_with_time(capsys, tmp_path):
    data = json.loads(json.dumps(load_scenario("paper-cos").settings))
    data["controllers"] = [{"name": "fixed", "L": 30.0}]
    path = tmp_path / "wild.json"
    path.write_text(json.dumps(data))
    out = tmp_path / "out"
    _one_line_error(capsys, ["simulate", "--scenario", str(path), "--out", str(out)], out,
                    "wild/fixed: diverged at t = ")


def test_summary_lists_only_main_runs(capsys, tmp_path):
    """An L sweep's fuzzy reference is a sweep run: metrics.json says so, stdout skips it."""
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", "sweep-L", "--out", str(out), "--no-figures"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"wrote {out}"), lines
    doc = json.loads((out / "metrics.json").read_text())
    ref = [r for r in doc["runs"] if r["controller"] == "fuzzy"]
    assert len(ref) == 1 and ref[0]["sweep"] == {"key": "L", "value": None}
    assert set(ref[0]) >= KEYS and ref[0]["L"] is None
