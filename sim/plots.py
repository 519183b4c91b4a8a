"""Figures like the paper's Figs. 4-9, drawn with matplotlib's Agg backend into PNG bytes.

- ``fig-NAME-errors.png``: joint tracking errors over time, all laws overlaid.
- ``fig-NAME-adaptation.png``: L(t), rho_hat(t) and eps(t) of Spong's laws (fixed and fuzzy
  L; left out when the scenario runs neither: the baselines have no L, rho_hat or eps).
- ``fig-NAME-torques.png``: joint torques.
- ``fig-NAME.png`` for a sweep: RMS error (whole run and tail) against the swept value, one
  marker and line style per law; a law the sweep does not vary (the fuzzy law in an L
  sweep, the baselines in an L or eps_min sweep) is a horizontal line per joint.

Every law of :data:`sim.law_names.CONTROLLER_NAMES` has a style and a label (:data:`LAWS`).

A diverged run is drawn up to its last logged sample, which is marked with a black x; its
legend entry says when it diverged and the diagnosed cause. In a sweep figure its value is
marked with an x at the top of the axes, labelled with the causes.

Every time series is drawn by :func:`sim.plot_envelope.draw`: per pixel column the
min/max band (translucent, below every line) and the mean as a line, so that a chattering
torque shows its range without hiding the other laws.

Every axis names its unit (:class:`_Units`): s; rad and N m (m and N on a prismatic joint);
ε in N m·rad/s, the unit of ρ̂‖w‖ (w = Yᵀr, with Yθ in N m and r in rad/s); ρ̂ in [θ], θ's
own mixed units (kg, kg m, kg m², and the friction columns' units), being a bound on ‖θ̃‖;
L = ρ̂̇/‖w‖ in [θ]²/(N m·rad). Text is 9 pt at the saved size; one legend per figure sits
below the axes, covering no data; the layout is constrained, so titles (wrapped, never cut)
and labels stay inside the image.
"""

from __future__ import annotations

import io
import textwrap
from dataclasses import dataclass
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .config import Result  # noqa: E402
from .law_names import CONTROLLER_NAMES, ROBUST_NAMES, ControllerName  # noqa: E402
from .plot_envelope import LINE_ZORDER, draw  # noqa: E402
from .scenario import RunSpec, Scenario  # noqa: E402
from .scenario_settings import SweepKey  # noqa: E402

LAWS: dict[ControllerName, tuple[str, dict[str, Any], str]] = {
    "fixed": ("fixed L", {"color": "tab:blue", "ls": "-"}, "o"),
    "fuzzy": ("fuzzy L", {"color": "tab:red", "ls": "--"}, "s"),
    "slotine-li": ("Slotine-Li", {"color": "tab:green", "ls": "-."}, "^"),
    "computed-torque": ("computed torque", {"color": "tab:purple", "ls": ":"}, "D"),
    "pd-gravity": ("PD + gravity", {"color": "tab:gray", "ls": (0, (5, 1, 1, 1))}, "v"),
}
"""Per scenario law name: (label, line style, sweep marker). Fixed and fuzzy L are Spong's
law; computed torque and PD + gravity use the nominal θ0 (without the payload)."""
_STYLE = {
    name: {**style, "layer": layer} for layer, (name, (_, style, _)) in enumerate(LAWS.items())
}
"""Per law: colour, line style and layer (:func:`sim.plot_envelope.draw`): the solid line at
the bottom, the broken ones above it, so that where two laws' curves coincide both show."""
_FONT = 9
"""Points at the saved size (7 in wide at 110 dpi): axis labels, legends and titles."""
_FRICTION_UNITS = {
    "viscous": ("N m s/rad", "N s/m"),
    "coulomb": ("N m", "N"),
    "armature": ("kg m²", "kg"),
}
"""Units of a friction column of θ, on a revolute and on a prismatic joint."""


@dataclass(frozen=True)
class _Units:
    """The axis units of one model's figures.

    Attributes:
        position, effort, work: per joint: rad, N m and N m·rad (the work of τ over q), or
            m, N and N·m on a prismatic joint.
        theta: the units of θ's entries, e.g. "kg, kg m, kg m²" ([θ] in the labels).
    """

    position: tuple[str, ...]
    effort: tuple[str, ...]
    work: tuple[str, ...]
    theta: str

    @property
    def power(self) -> str:
        """Of ε and ρ̂‖w‖: [θ] · (N m/[θ]) · rad/s = N m·rad/s."""
        return _any(tuple(f"{w}/s" for w in self.work))

    @property
    def gain(self) -> str:
        """Of L = ρ̂̇/‖w‖: ([θ]/s) / (N m·rad/(s [θ])) = [θ]²/(N m·rad)."""
        return f"[θ]²/({_any(self.work)})"


def _any(units: tuple[str, ...]) -> str:
    """One label for every joint: ``rad``, or ``rad or m`` on an arm with both."""
    return " or ".join(dict.fromkeys(units))


def _units(results: list[tuple[RunSpec, Result, dict]]) -> _Units:
    """The units of a scenario's figures, from its model's joint types and friction."""
    n = results[0][1].q.shape[1]
    manifest = getattr(results[0][0].config.model, "manifest", None)
    types = [j.type for j in getattr(manifest, "joints", ())]
    prismatic = [t == "prismatic" for t in types] if len(types) == n else [False] * n
    theta = ["kg", "kg m", "kg m²"]
    friction = getattr(manifest, "friction", None)
    for kind in friction.kinds if friction is not None else ():
        theta += [
            _FRICTION_UNITS[kind][p] for p in sorted(set(prismatic)) if kind in _FRICTION_UNITS
        ]
    return _Units(
        tuple("m" if p else "rad" for p in prismatic),
        tuple("N" if p else "N m" for p in prismatic),
        tuple("N·m" if p else "N m·rad" for p in prismatic),
        ", ".join(dict.fromkeys(theta)),
    )


def _sweep_axis(key: SweepKey, units: _Units) -> str:
    return {
        "L": f"fixed adaptation gain L ({units.gain}; [θ]: {units.theta})",
        "payload": "unknown tip payload (kg)",
        "eps_min": f"boundary-layer floor ε_min ({units.power})",
    }[key]


def _metric_axis(metric: str, units: _Units) -> str:
    return {
        "rms": f"RMS error, whole run ({_any(units.position)})",
        "rms_tail": f"RMS error, last half ({_any(units.position)})",
        "chatter": f"torque chatter, last half ({_any(units.effort)})",
    }[metric]


plt.rcParams.update(
    {
        "font.size": _FONT,
        "legend.fontsize": _FONT,
        "axes.titlesize": _FONT + 1,
        "figure.titlesize": _FONT + 1,
    }
)


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def _title(text: str, width: int = 80) -> str:
    """``text`` wrapped on word boundaries (never cut) into lines of ``width`` characters."""
    return "\n".join(textwrap.wrap(text, width)) or text


def _label(spec: RunSpec, entry: dict | None = None) -> str:
    name = f"fixed L = {spec.L:g}" if spec.controller == "fixed" else LAWS[spec.controller][0]
    if entry is not None and entry.get("status") == "diverged":
        name += f" (diverged at t = {entry['diverged_at']:.3g} s: {entry['cause']['cause']})"
    return name


def _span(results: list[tuple[RunSpec, Result, dict]]) -> tuple[float, float]:
    """The time axis of a figure: from the first logged sample to the last of any run."""
    logged = [res.t for _, res, _ in results if len(res.t)]
    if not logged:
        return (0.0, 0.0)
    return (min(float(t[0]) for t in logged), max(float(t[-1]) for t in logged))


def _curve(ax: Any, t: Any, y: Any, entry: dict, span: tuple[float, float], **style: Any) -> None:
    """One curve (:func:`sim.plot_envelope.draw`); a diverged run's last sample gets a
    black x."""
    draw(ax, t, y, span, **style)
    if entry.get("status") == "diverged" and len(t):
        ax.plot(t[-1:], y[-1:], "kx", ms=8, mew=1.5, zorder=LINE_ZORDER + 1)


def _legend_below(fig: Any, handles: list, labels: list[str], ncol: int) -> None:
    """One legend for the figure, below the axes (it covers no data), in at most ``ncol``
    columns and fewer when the labels are long (so that it fits the figure's width)."""
    widest = max((len(label) for label in labels), default=1)
    ncol = max(1, min(ncol, 110 // (widest + 6)))
    fig.legend(handles, labels, loc="outside lower center", ncol=ncol, frameon=False)


def _per_joint(
    results: list[tuple[RunSpec, Result, dict]],
    field: str,
    ylabel: str,
    units: tuple[str, ...],
    title: str,
) -> bytes:
    """One subplot per joint of ``Result.<field>`` against time, every run overlaid (PNG);
    ``ylabel`` is formatted with the joint's number ``j`` and ``unit`` (of ``units``)."""
    n = results[0][1].q.shape[1]
    fig, grid = plt.subplots(
        n, 1, figsize=(7, 2.0 * n + 1.0), sharex=True, squeeze=False, layout="constrained"
    )
    axes = grid[:, 0]
    span = _span(results)
    for spec, res, entry in results:
        for j, ax in enumerate(axes):
            _curve(
                ax,
                res.t,
                getattr(res, field)[:, j],
                entry,
                span,
                lw=0.9,
                label=_label(spec, entry),
                **_STYLE[spec.controller],
            )
    for j, ax in enumerate(axes):
        ax.set_ylabel(ylabel.format(j=j + 1, unit=units[j]))
        ax.grid(alpha=0.3)
    fig.suptitle(_title(title))
    handles, labels = axes[0].get_legend_handles_labels()
    _legend_below(fig, handles, labels, ncol=len(results))
    axes[-1].set_xlabel("t (s)")
    return _png(fig)


def _time_figures(sc: Scenario, results: list[tuple[RunSpec, Result, dict]]) -> dict[str, bytes]:
    about = sc.parsed.description
    title = (sc.name if about is None else about).split(":")[0]
    out = {}
    units = _units(results)
    out[f"fig-{sc.name}-errors.png"] = _per_joint(
        results,
        "error",
        "e{j} = q{j} - qd{j} ({unit})",
        units.position,
        f"{sc.name}: tracking errors ({title})",
    )

    robust = [x for x in results if x[0].controller in ROBUST_NAMES]
    if robust:
        out[f"fig-{sc.name}-adaptation.png"] = _adaptation(sc, robust, units)
    out[f"fig-{sc.name}-torques.png"] = _per_joint(
        results,
        "tau",
        "τ{j} ({unit})",
        units.effort,
        f"{sc.name}: joint torques (band: range per pixel column; line: mean)",
    )
    return out


def _adaptation(sc: Scenario, results: list[tuple[RunSpec, Result, dict]], units: _Units) -> bytes:
    """L, rho_hat and eps against time for Spong's laws (PNG)."""
    fig, grid = plt.subplots(
        3, 1, figsize=(7, 7.0), sharex=True, squeeze=False, layout="constrained"
    )
    axes = grid[:, 0]
    span = _span(results)
    for spec, res, entry in results:
        st = _STYLE[spec.controller]
        _curve(axes[0], res.t, res.L, entry, span, lw=0.9, label=_label(spec, entry), **st)
        _curve(axes[1], res.t, res.rho_hat, entry, span, lw=0.9, **st)
        _curve(axes[2], res.t, res.eps, entry, span, lw=0.9, **st)
    axes[2].set_yscale("log")
    names = (
        f"gain L ({units.gain})",
        f"bound estimate ρ̂\n([θ]: {units.theta})",
        f"boundary layer ε ({units.power})",
    )
    for ax, name in zip(axes, names, strict=True):
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{sc.name}: adaptation gain, bound estimate, boundary layer")
    handles, labels = axes[0].get_legend_handles_labels()
    _legend_below(fig, handles, labels, ncol=len(results))
    axes[-1].set_xlabel("t (s)")
    return _png(fig)


def _sweep_figure(
    sc: Scenario, key: SweepKey, results: list[tuple[RunSpec, Result, dict]]
) -> dict[str, bytes]:
    n = results[0][1].q.shape[1]
    metrics = ("rms", "rms_tail") if key != "eps_min" else ("rms_tail", "chatter")
    fig, grid = plt.subplots(len(metrics), 1, figsize=(7, 6.4), squeeze=False, layout="constrained")
    axes = grid[:, 0]
    units = _units(results)
    legend: dict[str, Any] = {}
    for ax, metric in zip(axes, metrics, strict=True):
        top = max((max(e[metric]) for _, _, e in results if e[metric] is not None), default=1.0)
        present = [c for c in CONTROLLER_NAMES if any(s.controller == c for s, _, _ in results)]
        for ctrl in present:
            _sweep_law(
                ax, metric, ctrl, [(s, e) for s, _, e in results if s.controller == ctrl], n, top
            )
        if key in ("L",):
            ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylabel(_metric_axis(metric, units))
        ax.set_xlabel(_sweep_axis(key, units))
        ax.grid(alpha=0.3, which="both")
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            legend.setdefault(label, handle)
    _legend_below(fig, list(legend.values()), list(legend), ncol=4)
    fig.suptitle(_title(f"{sc.name}: {sc.parsed.description or ''}", 95))
    return {f"fig-{sc.name}.png": _png(fig)}


def _sweep_law(
    ax: Any, metric: str, ctrl: ControllerName, rows: list[tuple[RunSpec, dict]], n: int, top: float
) -> None:
    """One law's curves of a sweep figure: a line per joint over the swept values, or a
    horizontal line per joint for a law the sweep runs once; diverged runs as x marks."""
    name, style, marker = LAWS[ctrl]
    if len(rows) == 1 and rows[0][0].sweep_value is None:  # not varied by this sweep
        entry = rows[0][1]
        if entry["status"] == "diverged":
            ax.plot([], [], "kx", ms=9, label=f"{name}: diverged ({entry['cause']['cause']})")
            return
        for j in range(n):
            ax.axhline(
                entry[metric][j],
                color=f"C{j}",
                ls=style["ls"],
                lw=0.9,
                label=f"{name}, joint {j + 1}",
            )
        return
    for j in range(n):
        xs = [s.sweep_value for s, e in rows if e[metric] is not None]
        ys = [e[metric][j] for s, e in rows if e[metric] is not None]
        ax.plot(
            xs,
            ys,
            marker=marker,
            ms=5,
            color=f"C{j}",
            ls=style["ls"],
            lw=0.9,
            label=f"{name}, joint {j + 1}",
        )
    bad = [(s.sweep_value, e["cause"]["cause"]) for s, e in rows if e["status"] == "diverged"]
    if bad:
        causes = ", ".join(sorted({c for _, c in bad}))
        ax.plot(
            [v for v, _ in bad], [top] * len(bad), "kx", ms=9, label=f"{name}: diverged ({causes})"
        )


def scenario_figures(sc: Scenario, results: list[tuple[RunSpec, Result, dict]]) -> dict[str, bytes]:
    """PNG files (name -> bytes) for one scenario's runs (spec, logs, metrics entry)."""
    if sc.sweep is None:
        return _time_figures(sc, results)
    return _sweep_figure(sc, sc.sweep.key, results)
