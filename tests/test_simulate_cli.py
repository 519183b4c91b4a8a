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


def test_figures_have_units_readable_text_and_nothing_cut(monkeypatch):
    """Every figure kind: axes labelled with a unit, text >= 8 pt at the saved size, every
    text inside the image, and the legend off the axes (it hides no data)."""
    import re

    from armdyn.sim import plots
    from armdyn.sim.study import run_study
    from matplotlib.text import Text

    seen: dict[str, int] = {}

    def check(fig):
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        frame = fig.bbox.padded(1.0)
        axes = fig.get_axes()
        assert re.search(r"\(.+\)$", axes[-1].get_xlabel()), axes[-1].get_xlabel()
        for ax in axes:
            assert re.search(r"\(.+\)$", ax.get_ylabel()), ax.get_ylabel()
            if ax.get_xlabel():
                assert re.search(r"\(.+\)$", ax.get_xlabel()), ax.get_xlabel()
        legends = fig.legends
        assert len(legends) == 1
        box = legends[0].get_window_extent(renderer)
        assert not any(box.overlaps(ax.get_window_extent(renderer)) for ax in axes)
        for t in fig.findobj(Text):
            if t.get_visible() and t.get_text().strip():
                assert t.get_fontsize() >= 8, (t.get_text(), t.get_fontsize())
        drawn = fig.get_tightbbox(renderer).transformed(fig.dpi_scale_trans)  # px
        assert frame.contains(drawn.x0, drawn.y0) and frame.contains(drawn.x1, drawn.y1)
        title = fig.get_suptitle()
        seen[title.split(":")[0]] = seen.get(title.split(":")[0], 0) + 1
        return b""  # checked, not saved: the saved PNGs are tested above

    monkeypatch.setattr(plots, "_png", check)
    files, _ = run_study(["paper-sin", "sweep-L", "sweep-payload", "sweep-eps"], progress=None)
    assert seen == {"paper-sin": 3, "sweep-L": 1, "sweep-payload": 1, "sweep-eps": 1}
    assert sum(f.endswith(".png") for f in files) == 6
