"""``armdyn simulate``: outputs, reproducibility, one-line errors without output."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armdyn.cli import main
from armdyn.sim.cli import summary_line
from armdyn.sim.config import SAVE_SAMPLES, kept_rows
from armdyn.sim.scenario import load_scenario

KEYS = {
    "scenario",
    "controller",
    "L",
    "rms",
    "rms_tail",
    "max_abs",
    "peak_torque",
    "rho_hat_final",
    "status",
    "diverged_at",
    "cause",
    "tracking",
    "save_every",
    "save_samples",
    "save_dtype",
}


@pytest.fixture(scope="module")
def paper_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "out"
    assert main(["simulate", "--scenario", "paper", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def paper_cos_full(tmp_path_factory):
    """paper-cos with ``--full-resolution``: every sample of its runs in float64."""
    out = tmp_path_factory.mktemp("sim") / "full"
    argv = ["simulate", "--scenario", "paper-cos", "--out", str(out), "--full-resolution"]
    assert main(argv) == 0
    return out


def _entries(out) -> dict[str, dict]:
    return {r["file"]: r for r in json.loads((out / "metrics.json").read_text())["runs"]}


def test_paper_outputs(paper_out):
    doc = json.loads((paper_out / "metrics.json").read_text())
    runs = doc["runs"]
    assert [(r["scenario"], r["controller"]) for r in runs] == [
        ("paper-cos", "fixed"),
        ("paper-cos", "fuzzy"),
        ("paper-sin", "fixed"),
        ("paper-sin", "fuzzy"),
    ]
    for r in runs:
        assert set(r) >= KEYS and r["status"] == "finished" and r["cause"] is None
        assert (r["L"] is None) == (r["controller"] == "fuzzy")
        assert len(r["rms_tail"]) == 3 and max(r["rms_tail"]) <= 1e-3
        amplitude = 0.1 if r["scenario"] == "paper-cos" else 0.5
        assert r["tracking"] == {
            "fraction": 0.1,
            "amplitude": [amplitude] * 3,
            "not_tracking": [],
        }
        assert "NOT TRACKING" not in summary_line(r)
        # by default at most SAVE_SAMPLES samples (10000 steps: every 6th and the last), float32
        assert (r["save_every"], r["save_samples"], r["save_dtype"]) == (6, 1668, "float32")
        with np.load(paper_out / r["file"]) as z:
            assert z["q"].shape == (1668, 3) and np.all(np.isfinite(z["tau"]))
            assert z["t"].dtype == np.float64 and z["t"][0] == 0.0 and z["t"][-1] == 10.0
            assert {z[k].dtype for k in z.files if k != "t"} == {np.dtype(np.float32)}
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
    _one_line_error(
        capsys, ["simulate", "--scenario", "nope", "--out", str(out)], out, "unknown scenario"
    )


def test_bad_gain_in_file(capsys, tmp_path):
    data = json.loads(json.dumps(load_scenario("paper-cos").settings))
    data["Kd"] = [30, -30, 30]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    out = tmp_path / "out"
    _one_line_error(
        capsys, ["simulate", "--scenario", str(path), "--out", str(out)], out, f"{path}: Kd[1]:"
    )


def _scenario(tmp_path, name, **patch):
    data = json.loads(json.dumps(load_scenario("paper-cos").settings))
    data.update(patch)
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(data))
    return path


def test_diverged_single_run_is_kept_and_exits_0(capsys, tmp_path):
    """A run that diverges writes its .npz up to the divergence, its metrics entry (status,
    time, cause) and its figures; the exit code is 0 and stdout counts the diverged run."""
    path = _scenario(tmp_path, "wild", controllers=[{"name": "fixed", "L": 30.0}])
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", str(path), "--out", str(out), "--jobs", "1"]) == 0
    stdout = capsys.readouterr().out
    assert "1 of 1 runs diverged" in stdout and "wild__fixed: robust-gain: " in stdout, stdout
    assert "(1 runs, 1 diverged," in stdout
    (entry,) = json.loads((out / "metrics.json").read_text())["runs"]
    assert entry["status"] == "diverged" and entry["cause"]["cause"] == "robust-gain"
    assert 0.0 < entry["diverged_at"] < 10.0 and entry["rms_tail"] is None
    assert entry["tracking"] is None  # no rms_tail, no verdict: it diverged
    assert entry["cause"]["fix"] == {"layer_guard": True}
    assert 'apply "layer_guard": true' in entry["cause"]["message"]
    with np.load(out / entry["file"]) as z:  # the first and the divergence's sample are kept
        assert z["t"][0] == 0.0 and z["t"][-1] == entry["diverged_at"]
        assert z["q"].shape == (len(z["t"]), 3) == (entry["save_samples"], 3)
        assert len(z["t"]) <= SAVE_SAMPLES and z["q"].dtype == np.float32
    for kind in ("errors", "adaptation", "torques"):
        assert (out / f"fig-wild-{kind}.png").read_bytes()[:4] == b"\x89PNG"


def test_the_printed_fix_applied_to_the_file_finishes(capsys, tmp_path):
    """The user's loop: a run diverges, the printed fix goes into the scenario file, and
    the rerun finishes."""
    path = _scenario(tmp_path, "wild", controllers=[{"name": "fixed", "L": 30.0}])
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", str(path), "--out", str(out)]) == 0
    (entry,) = json.loads((out / "metrics.json").read_text())["runs"]
    data = json.loads(path.read_text())
    data.update(entry["cause"]["fix"])
    path.write_text(json.dumps(data))
    capsys.readouterr()
    assert main(["simulate", "--scenario", str(path), "--out", str(out)]) == 0
    (entry,) = json.loads((out / "metrics.json").read_text())["runs"]
    assert entry["status"] == "finished", entry["cause"]
    assert "0 diverged" in capsys.readouterr().out


def test_fail_on_diverge_exits_3_after_writing(capsys, tmp_path):
    """A sweep whose every run diverges: 0 and the count by default, 3 with the flag; the
    output is written either way."""
    path = _scenario(
        tmp_path,
        "allbad",
        controllers=[{"name": "fixed", "L": 1.0}],
        sweep={"key": "L", "values": [30.0, 100.0]},
    )
    out = tmp_path / "out"
    argv = ["simulate", "--scenario", str(path), "--out", str(out), "--no-figures"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "2 of 2 runs diverged" in captured.out and "(2 runs, 2 diverged," in captured.out
    assert captured.out.count("robust-gain: robust gain over its sampled limit") == 2
    assert main([*argv, "--fail-on-diverge"]) == 3
    captured = capsys.readouterr()
    assert "--fail-on-diverge" in captured.err and (out / "metrics.json").is_file()
    entries = json.loads((out / "metrics.json").read_text())["runs"]
    assert [e["status"] for e in entries] == ["diverged", "diverged"]
    assert (
        main(
            [
                "simulate",
                "--scenario",
                "paper-cos",
                "--out",
                str(out),
                "--no-figures",
                "--fail-on-diverge",
            ]
        )
        == 0
    )  # nothing diverged: 0 with the flag too


def test_diverged_runs_are_marked_in_the_figures(monkeypatch, tmp_path):
    from armdyn.sim import plots
    from armdyn.sim.study import run_study

    legends: list[list[str]] = []
    marks: list[int] = []

    def grab(fig):
        legends.append([t.get_text() for t in fig.legends[0].get_texts()])
        marks.append(
            sum(line.get_marker() == "x" for ax in fig.get_axes() for line in ax.get_lines())
        )
        return b""

    monkeypatch.setattr(plots, "_png", grab)
    path = _scenario(
        tmp_path,
        "half",
        controllers=[
            {"name": "fixed", "L": 30.0},
            {
                "name": "fuzzy",
                "fuzzy": {
                    "axes": "error-rate",
                    "e_max": 0.02,
                    "de_max": 0.6,
                    "L_min": 0.1,
                    "L_max": 1.9,
                },
            },
        ],
    )
    run_study([str(path)], progress=None)
    assert len(legends) == 3  # errors, adaptation, torques
    for labels, n_marks in zip(legends, marks, strict=True):
        assert labels[0].startswith("fixed L = 30 (diverged at t = ")
        assert labels[0].endswith(": robust-gain)") and labels[1] == "fuzzy L"
        assert n_marks == 3  # the diverged run's last sample, on each of the three axes


def test_jobs_2_gives_the_bytes_of_jobs_1(tmp_path, capsys):
    """The pool changes only the wall time: every file is byte-identical (a sweep with
    diverged runs and figures)."""
    outs = {}
    for jobs in ("1", "2"):
        outs[jobs] = tmp_path / f"out{jobs}"
        assert (
            main(["simulate", "--scenario", "sweep-L", "--out", str(outs[jobs]), "--jobs", jobs])
            == 0
        )
    names = sorted(p.name for p in outs["1"].iterdir())
    assert names == sorted(p.name for p in outs["2"].iterdir()) and len(names) == 13
    for name in names:
        assert (outs["1"] / name).read_bytes() == (outs["2"] / name).read_bytes(), name
    capsys.readouterr()


@pytest.mark.parametrize("value", ["0", "-2", "two"])
def test_bad_jobs_is_refused(value, tmp_path, capsys):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--scenario", "paper-cos", "--out", str(out), "--jobs", value])
    assert info.value.code == 2 and "--jobs" in capsys.readouterr().err and not out.exists()


def test_worker_errors_come_back_as_one_line(arm3):
    """A run a worker refuses raises the worker's message and exit code in the parent."""
    import dataclasses
    import pickle

    from armdyn.derive.errors import ArmdynError
    from armdyn.sim.errors import WorkerError
    from armdyn.sim.pool import run_many
    from armdyn.sim.scenario import runs

    err = pickle.loads(pickle.dumps(WorkerError("x: y", 4)))
    assert (str(err), err.exit_code) == ("x: y", 4)
    spec = runs(load_scenario("paper-cos"), arm3)[0]
    bad = dataclasses.replace(spec, config=dataclasses.replace(spec.config, controller="pid"))
    for jobs in (1, 2):
        with pytest.raises(ArmdynError, match="controller") as info:
            run_many([spec, bad], jobs=jobs)
        assert info.value.exit_code == 2


def test_summary_lists_only_main_runs(capsys, tmp_path):
    """An L sweep's fuzzy reference is a sweep run: metrics.json says so, stdout skips it
    (and lists only the two runs that diverge by design, L = 10 and 30, with their cause)."""
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", "sweep-L", "--out", str(out), "--no-figures"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == "2 of 11 runs diverged (kept in the output):", lines
    assert [x.split(":")[0] for x in lines[1:3]] == [
        "  sweep-L__fixed__L=10",
        "  sweep-L__fixed__L=30",
    ]
    assert len(lines) == 4 and lines[3].startswith(f"wrote {out} (11 runs, 2 diverged"), lines
    doc = json.loads((out / "metrics.json").read_text())
    ref = [r for r in doc["runs"] if r["controller"] == "fuzzy"]
    assert len(ref) == 1 and ref[0]["sweep"] == {"key": "L", "value": None}
    assert set(ref[0]) >= KEYS and ref[0]["L"] is None


def _check_figure(fig) -> list[str]:
    """Asserts a figure's axes name their units, its text is >= 8 pt, nothing is cut and
    its one legend covers no axes; returns the legend's labels."""
    import re

    from matplotlib.text import Text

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
    return [t.get_text() for t in legends[0].get_texts()]


def test_figures_have_units_readable_text_and_nothing_cut(monkeypatch):
    """Every figure kind: axes labelled with a unit, text >= 8 pt at the saved size, every
    text inside the image, and the legend off the axes (it hides no data)."""
    from armdyn.sim import plots
    from armdyn.sim.study import run_study

    seen: dict[str, int] = {}

    def check(fig):
        _check_figure(fig)
        title = fig.get_suptitle()
        seen[title.split(":")[0]] = seen.get(title.split(":")[0], 0) + 1
        return b""  # checked, not saved: the saved PNGs are tested above

    monkeypatch.setattr(plots, "_png", check)
    files, _ = run_study(["paper-sin", "sweep-L", "sweep-payload", "sweep-eps"], progress=None)
    assert seen == {"paper-sin": 3, "sweep-L": 1, "sweep-payload": 1, "sweep-eps": 1}
    assert sum(f.endswith(".png") for f in files) == 6


EVERY_LAW = [
    {"name": "fixed", "L": 1.0},
    {
        "name": "fuzzy",
        "fuzzy": {"axes": "error-rate", "e_max": 0.02, "de_max": 0.6, "L_min": 0.1, "L_max": 1.9},
    },
    {"name": "slotine-li", "gamma": 10.0},
    {"name": "computed-torque"},
    {"name": "pd-gravity"},
]
LABELS = {
    "slotine-li": "Slotine-Li",
    "computed-torque": "computed torque",
    "pd-gravity": "PD + gravity",
}


@pytest.mark.parametrize(
    "sweep",
    [
        None,
        "diverged",
        {"key": "L", "values": [0.3, 100.0]},
        {"key": "payload", "values": [0.0, 5.0]},
        {"key": "eps_min", "values": [1.0, 3.0]},
    ],
)
def test_every_law_has_a_style_and_a_label(monkeypatch, tmp_path, sweep):
    """A scenario listing the baselines beside Spong's laws draws every figure (was a
    KeyError): each law's own label in the legend, the checks above on each figure (a long
    "diverged" label too); the adaptation figure shows Spong's laws only (the baselines have
    no L, rho_hat or eps)."""
    from armdyn.sim import plots
    from armdyn.sim.study import run_study

    legends: list[list[str]] = []

    def check(fig):
        legends.append(_check_figure(fig))
        return b""

    monkeypatch.setattr(plots, "_png", check)
    laws = [dict(c) for c in EVERY_LAW]
    if sweep == "diverged":
        laws[2]["gamma"] = 1e6  # Slotine-Li far over its sampled limit
    patch = {"controllers": laws, "t_end": 2.0}
    if isinstance(sweep, dict):
        patch["sweep"] = sweep
    path = _scenario(tmp_path, "every", **patch)
    files, doc = run_study([str(path)], progress=None)
    if not isinstance(sweep, dict):
        assert sorted(f for f in files if f.endswith(".png")) == [
            "fig-every-adaptation.png",
            "fig-every-errors.png",
            "fig-every-torques.png",
        ]
        want = ["fixed L = 1", "fuzzy L", *LABELS.values()]
        if sweep == "diverged":
            e = doc["runs"][2]
            assert e["status"] == "diverged"
            want[2] += f" (diverged at t = {e['diverged_at']:.3g} s: {e['cause']['cause']})"
        assert legends == [want, want[:2], want]  # errors, adaptation, torques
        return
    (labels,) = legends
    for name in ("fixed L", "fuzzy L", *LABELS.values()):
        hits = [
            x
            for x in labels
            if x.startswith(f"{name}, joint ") or x.startswith(f"{name}: diverged (")
        ]
        assert hits, (name, labels)
    if sweep["key"] == "L":  # L = 100 diverges: marked with its cause
        assert "fixed L: diverged (robust-gain)" in labels


def test_summary_names_each_law(capsys, tmp_path):
    """stdout names each run's own law (a baseline was printed as "fuzzy"); rho_hat only
    for Spong's laws."""
    path = _scenario(tmp_path, "every", controllers=EVERY_LAW, t_end=2.0)
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", str(path), "--out", str(out), "--no-figures"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()[:-1]
    laws = [line.split()[1:3] for line in lines]
    assert laws == [
        ["fixed", "L=1"],
        ["fuzzy", "rms_tail"],
        ["slotine-li", "rms_tail"],
        ["computed-torque", "rms_tail"],
        ["pd-gravity", "rms_tail"],
    ], lines
    assert [("rho_hat_final" in line) for line in lines] == [True, True, False, False, False]
    doc = json.loads((out / "metrics.json").read_text())
    for line, e in zip(lines, doc["runs"], strict=True):
        assert f"peak |tau| {max(e['peak_torque']):.3g} N m" in line


def test_save_every_thins_the_npz_and_keeps_the_last_sample(tmp_path, paper_cos_full):
    """``save_every: k`` keeps samples 0, k, 2k, ... and the last one (here the first bad
    sample of a diverged run); metrics are those of the full-rate run."""
    entries = {}
    for L in (1.0, 30.0):
        path = _scenario(
            tmp_path, f"thin-{L:g}", save_every=7, controllers=[{"name": "fixed", "L": L}]
        )
        out = tmp_path / f"out-{L:g}"
        assert main(["simulate", "--scenario", str(path), "--out", str(out), "--jobs", "1"]) == 0
        (entries[L],) = json.loads((out / "metrics.json").read_text())["runs"]
        entries[L]["path"] = out / entries[L]["file"]
    ok, wild = entries[1.0], entries[30.0]
    assert ok["save_every"] == wild["save_every"] == 7  # coarser than the cap's 6: kept
    full = _entries(paper_cos_full)["paper-cos__fixed.npz"]
    assert ok["rms_tail"] == full["rms_tail"]  # the same run at full rate, L = 1
    with np.load(ok["path"]) as z, np.load(paper_cos_full / full["file"]) as f:
        rows = np.r_[np.arange(0, 10001, 7), 10000]
        np.testing.assert_array_equal(z["q"], f["q"][rows].astype(np.float32))
        np.testing.assert_array_equal(z["t"], f["t"][rows])
    with np.load(wild["path"]) as z:
        assert wild["status"] == "diverged" and z["t"][-1] == wild["diverged_at"]
        assert len(z["t"]) - 1 == int(np.ceil(round(wild["diverged_at"] / 1e-3) / 7))


def test_full_resolution_keeps_every_sample_in_float64(paper_out, paper_cos_full):
    """``--full-resolution``: every sample in float64; the default .npz holds exactly its
    rows (kept_rows) cast to float32, the first and the last among them; the metrics and
    the figures are the same bytes either way (both from the runs in memory)."""
    thin, full = _entries(paper_out), _entries(paper_cos_full)
    assert sorted(full) == ["paper-cos__fixed.npz", "paper-cos__fuzzy.npz"]
    for name, f in full.items():
        t = thin[name]
        assert (f["save_every"], f["save_samples"], f["save_dtype"]) == (1, 10001, "float64")
        assert {k: v for k, v in f.items() if not k.startswith("save_")} == {
            k: v for k, v in t.items() if not k.startswith("save_")
        }
        rows = kept_rows(10001, t["save_every"])
        assert rows[0] == 0 and rows[-1] == 10000 and len(rows) == t["save_samples"]
        with np.load(paper_cos_full / name) as zf, np.load(paper_out / name) as zt:
            assert zf.files == zt.files
            for k in zf.files:
                assert zf[k].dtype == np.float64 and len(zf[k]) == 10001, k
                want = zf[k][rows] if k == "t" else zf[k][rows].astype(np.float32)
                np.testing.assert_array_equal(zt[k], want, err_msg=k)
    for kind in ("errors", "adaptation", "torques"):
        png = f"fig-paper-cos-{kind}.png"
        assert (paper_cos_full / png).read_bytes() == (paper_out / png).read_bytes(), png


def test_not_tracking_is_flagged_in_the_summary_and_metrics(capsys, tmp_path):
    """PD + gravity with K_D = Lambda = 0.3: rms_tail 0.09-1.9 rad on a 0.1 rad reference,
    over 10 % of it on every joint; stdout and metrics.json name the joints."""
    path = _scenario(
        tmp_path,
        "slack",
        t_end=2.0,
        Kd=[0.3] * 3,
        Lambda=[0.3] * 3,
        controllers=[{"name": "pd-gravity"}],
    )
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", str(path), "--out", str(out), "--no-figures"]) == 0
    (line,) = capsys.readouterr().out.strip().splitlines()[:-1]
    (entry,) = json.loads((out / "metrics.json").read_text())["runs"]
    assert entry["status"] == "finished" and min(entry["rms_tail"]) > 0.05
    assert entry["tracking"] == {
        "fraction": 0.1,
        "amplitude": [0.1, 0.1, 0.1],
        "not_tracking": ["joint1", "joint2", "joint3"],
    }
    assert line.endswith(
        "NOT TRACKING: joint1, joint2, joint3 (rms_tail > 10 % of the reference amplitude)"
    ), line
    assert line == summary_line(entry)


@pytest.mark.parametrize("command", ["simulate", "study"])
def test_full_resolution_option_is_documented(command, capsys):
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "--full-resolution" in text and f"at most {SAVE_SAMPLES} samples a run" in text
