"""The figures (``sim/plots.py``): units a control engineer reads, and every law visible.

The figures are built from short real runs of the paper's scenarios on arm3 and checked as
drawn, before they become PNG bytes: paper-sin cut to 4 s (both laws chatter from 2.5 s on),
paper-cos cut to 3 s with the fuzzy law first (the fixed law chatters from 1.4 s on, and is
drawn over it), and two-value L and eps_min sweeps of 0.3 s.
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from armdyn.sim.scenario import load_scenario

UNITS = {
    "s",
    "rad",
    "N m",
    "kg",
    "N m·rad/s",
    "[θ]: kg, kg m, kg m²",
    "[θ]²/(N m·rad)",
    "[θ]²/(N m·rad); [θ]: kg, kg m, kg m²",
}
"""The units an axis of arm3's figures may name (all its joints are revolute)."""
UNREADABLE = ("θ units", "(W)", "/J")
"""What the old labels said: "(θ units)²/J" for L, a bare "(W)" for ε."""


def _scenario(tmp_path, name, base, **patch):
    data = json.loads(json.dumps(load_scenario(base).settings))
    data.update(patch)
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(data))
    return str(path)


def draw_figures(tmp_path, plots) -> dict[str, object]:
    """The open figures (file name -> matplotlib figure) that ``plots`` draws for the short
    runs; ``plots`` is :mod:`armdyn.sim.plots` or a module with its functions."""
    import armdyn.sim.plots
    from armdyn.sim.study import run_study

    figs: list[object] = []

    def keep(fig):
        figs.append(fig)
        return str(len(figs) - 1).encode()

    cos = load_scenario("paper-cos").settings["controllers"]
    names = [
        _scenario(tmp_path, "sin4", "paper-sin", t_end=4.0),
        _scenario(tmp_path, "cos3", "paper-cos", t_end=3.0, controllers=cos[::-1]),
        _scenario(
            tmp_path, "sweepL", "paper-sin", t_end=0.3, sweep={"key": "L", "values": [0.3, 1.0]}
        ),
        _scenario(
            tmp_path,
            "sweepeps",
            "paper-sin",
            t_end=0.3,
            sweep={"key": "eps_min", "values": [0.0, 3.0]},
        ),
    ]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(plots, "_png", keep)
        mp.setattr(armdyn.sim.plots, "scenario_figures", plots.scenario_figures)
        files, _ = run_study(names, progress=None)
    return {name: figs[int(data)] for name, data in files.items() if name.endswith(".png")}


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    import matplotlib.pyplot as plt

    from armdyn.sim import plots

    figs = draw_figures(tmp_path_factory.mktemp("figs"), plots)
    yield figs
    for fig in figs.values():
        plt.close(fig)


def unit_of(label: str) -> str | None:
    """The unit a label ends with: the text of its last, outermost parentheses."""
    if not label.endswith(")"):
        return None
    depth = 0
    for i in range(len(label) - 1, -1, -1):
        depth += {")": 1, "(": -1}.get(label[i], 0)
        if depth == 0:
            return label[i + 1 : -1]
    return None


def unreadable_labels(figs) -> list[str]:
    """Every axis label of ``figs`` that names no unit of :data:`UNITS` or reads as the
    old ones did (x labels where there are any: a shared time axis has one, at the
    bottom)."""
    bad = []
    for name, fig in sorted(figs.items()):
        for ax in fig.get_axes():
            for label in [ax.get_ylabel(), *([ax.get_xlabel()] if ax.get_xlabel() else [])]:
                if unit_of(label) not in UNITS or any(s in label for s in UNREADABLE):
                    bad.append(f"{name}: {label!r}")
    return bad


def _colour_groups(fig, laws) -> dict[str, list]:
    """The artists of each law (lines and bands, by the law's colour) in ``fig``."""
    from matplotlib.colors import to_rgb

    from armdyn.sim.plots import LAWS

    groups: dict[str, list] = {law: [] for law in laws}
    for ax in fig.get_axes():
        for artist in [*ax.lines, *ax.collections]:
            if hasattr(artist, "get_facecolor") and not hasattr(artist, "get_xdata"):
                colour = tuple(artist.get_facecolor()[0][:3])
            else:
                colour = to_rgb(artist.get_color())
            for law in laws:
                if np.allclose(colour, to_rgb(LAWS[law][1]["color"])):
                    groups[law].append(artist)
    return groups


def hidden_stretches(fig, laws, block: int = 16, share: float = 0.1) -> dict[str, int]:
    """Per law, how many stretches of ``block`` pixel columns of an axes show less than
    ``share`` of the pixels the law draws there.

    The figure is rendered as saved (all laws), with the law left out, with the law alone
    and with no law: the law "draws" a pixel where alone differs from none, and "shows"
    one where all differs from all-but-the-law (so a pixel the later laws paint over
    opaquely does not count, and a translucent band over it does).
    """
    fig.canvas.draw()
    for ax in fig.get_axes():
        ax.set_xlim(ax.get_xlim())
        ax.set_ylim(ax.get_ylim())
    fig.set_layout_engine("none")
    groups = _colour_groups(fig, laws)
    every = [a for arts in groups.values() for a in arts]

    def render(shown) -> np.ndarray:
        for artist in every:
            artist.set_visible(artist in shown)
        fig.canvas.draw()
        return np.array(fig.canvas.buffer_rgba())[..., :3].astype(int)

    def differs(a, b) -> np.ndarray:
        return np.abs(a - b).max(axis=-1) > 24

    full, none = render(every), render([])
    height = full.shape[0]
    hidden = {}
    for law, arts in groups.items():
        drawn = differs(render(arts), none)
        shown = differs(full, render([a for a in every if a not in arts]))
        hidden[law] = 0
        for ax in fig.get_axes():
            box = ax.get_window_extent()
            rows = slice(int(height - box.y1) + 2, int(height - box.y0) - 2)
            for x in range(int(box.x0) + 2, int(box.x1) - 2 - block, block):
                cols = slice(x, x + block)
                n_drawn = drawn[rows, cols].sum()
                if n_drawn >= 4 and shown[rows, cols].sum() < share * n_drawn:
                    hidden[law] += 1
    render(every)
    return hidden


def test_every_axis_names_a_unit_a_control_engineer_reads(figures):
    assert sorted(figures) == [
        "fig-cos3-adaptation.png",
        "fig-cos3-errors.png",
        "fig-cos3-torques.png",
        "fig-sin4-adaptation.png",
        "fig-sin4-errors.png",
        "fig-sin4-torques.png",
        "fig-sweepL.png",
        "fig-sweepeps.png",
    ]
    assert unreadable_labels(figures) == []
    assert all(fig.get_axes()[-1].get_xlabel() for fig in figures.values())
    ylabels = [ax.get_ylabel() for ax in figures["fig-sin4-adaptation.png"].get_axes()]
    assert ylabels == [
        "gain L ([θ]²/(N m·rad))",
        "bound estimate ρ̂\n([θ]: kg, kg m, kg m²)",
        "boundary layer ε (N m·rad/s)",
    ]
    assert figures["fig-sweepeps.png"].get_axes()[0].get_xlabel().endswith("ε_min (N m·rad/s)")


@pytest.mark.parametrize("kind", ["torques", "errors", "adaptation"])
@pytest.mark.parametrize("run", ["sin4", "cos3"])
def test_no_law_is_hidden_by_another(figures, run, kind):
    """Drawn sample by sample, a chattering torque was an opaque band over the laws drawn
    before it: in sin4 the fuzzy law's (drawn last) over the fixed law's, in cos3 the fixed
    law's over the fuzzy law's smooth curve (the defect users reported, in paper-cos the
    other way round: a thin dashed line on the solid band)."""
    hidden = hidden_stretches(figures[f"fig-{run}-{kind}.png"], ["fixed", "fuzzy"])
    assert hidden == {"fixed": 0, "fuzzy": 0}


def test_chattering_torque_is_an_envelope_under_every_line(figures):
    """The torque figure: per law and joint one translucent band below every line; the
    solid line (fixed L) below the dashed one whichever law the scenario lists first."""
    for run in ("sin4", "cos3"):
        for ax in figures[f"fig-{run}-torques.png"].get_axes():
            assert len(ax.collections) == 2 and len(ax.lines) == 2
            assert all(c.get_alpha() < 0.5 for c in ax.collections)
            assert max(c.get_zorder() for c in ax.collections) < min(
                line.get_zorder() for line in ax.lines
            )
            solid, dashed = sorted(ax.lines, key=lambda line: line.get_zorder())
            assert (solid.get_linestyle(), dashed.get_linestyle()) == ("-", "--")


def test_envelope_of_chatter_and_of_few_samples():
    from armdyn.sim.plot_envelope import envelope

    t = np.arange(10001) * 1e-3
    flip = np.where(np.arange(10001) % 4 < 2, 70.0, -70.0) * (t > 1.0)  # period 4 from 1 s
    tm, lo, mean, hi = envelope(t, 100.0 + flip, (0.0, 10.0))
    assert len(tm) <= 601 and tm[0] == 0.0 and mean[0] == 100.0
    late = (tm > 1.1) & (tm < 9.99)  # the last slice is the final sample alone
    assert np.all(lo[late] == 30.0) and np.all(hi[late] == 170.0)
    assert np.allclose(mean[late], 100.0) and np.isnan(mean[-1]) and hi[-1] == 170.0
    assert envelope(t[:500], flip[:500], (0.0, 10.0)) is None  # a plain line shows them all


def _results(types, friction=None):
    from armdyn.sim.config import Result

    joints = [SimpleNamespace(type=t) for t in types]
    manifest = SimpleNamespace(joints=joints, friction=friction)
    spec = SimpleNamespace(config=SimpleNamespace(model=SimpleNamespace(manifest=manifest)))
    z = np.zeros((2, len(types)))
    res = Result(t=z[:, 0], q=z, dq=z, qd=z, dqd=z, tau=z, L=z[:, 0], rho_hat=z[:, 0], eps=z[:, 0])
    return [(spec, res, {})]


def test_units_of_prismatic_joints_and_friction():
    from armdyn.sim.plots import _units

    u = _units(_results(["revolute", "prismatic"]))
    assert (u.position, u.effort) == (("rad", "m"), ("N m", "N"))
    assert u.power == "N m·rad/s or N·m/s" and u.gain == "[θ]²/(N m·rad or N·m)"
    u = _units(_results(["revolute"], SimpleNamespace(kinds=("viscous", "coulomb"))))
    assert u.theta == "kg, kg m, kg m², N m s/rad, N m" and u.power == "N m·rad/s"


@pytest.mark.parametrize("label", ["gain L ((θ units)²/J)", "boundary layer ε (W)", "tau1"])
def test_old_labels_are_refused(label):
    fig = SimpleNamespace(
        get_axes=lambda: [SimpleNamespace(get_xlabel=str, get_ylabel=lambda: label)]
    )
    assert unreadable_labels({"f": fig}) == [f"f: {label!r}"]


def test_unit_of():
    assert unit_of("gain L ([θ]²/(N m·rad))") == "[θ]²/(N m·rad)"
    assert unit_of("τ1 (N m)") == "N m" and unit_of("tau1") is None
