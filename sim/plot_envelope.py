"""A time series drawn as a pixel column can show it: the min/max envelope and the mean.

A 10 s run logged at 1 kHz has 10001 samples for an axis about 600 pixels wide, so a torque
that flips by ±70 N m every millisecond (the sampled switching law, docs/controller.md)
draws as a solid band when plotted sample by sample, and hides whatever was drawn under
it. :func:`draw` cuts the figure's time span into at most :data:`BINS` slices (about one
pixel column each) and draws each slice's [min, max] as a translucent band
(:data:`FILL_ALPHA`) under the slice means as a line. A slice holds a multiple of
:data:`CYCLE` samples: the chatter of paper-cos repeats every 2 samples, later every 4, and
a slice cutting a cycle would leave part of one over, drawing a ripple of alternating sign
from slice to slice into the mean (for the same reason the mean line leaves out a last
slice shorter than the others, such as the run's final sample alone). All bands sit
below all lines (:data:`FILL_ZORDER` < :data:`LINE_ZORDER`), so a law's chatter tints the
curves under it but never covers a line; lines stack by ``layer``, not by drawing order.
A series with no more samples than bins is a plain line.

Matplotlib is not imported here: :func:`draw` takes the axes.
"""

from __future__ import annotations

from typing import Any

import numpy as np

BINS = 600
"""Slices of the time span at most: about the axes' width in pixels (7 in at 110 dpi, less
the labels)."""
CYCLE = 4
"""Samples per slice are a multiple of this (see above)."""
FILL_ALPHA = 0.3
"""Opacity of the min/max bands: what was drawn under them stays visible."""
FILL_ZORDER = 1.5
LINE_ZORDER = 2.5
"""Every band below every line (and both above the grid); a line of ``layer`` k is drawn at
LINE_ZORDER + k / 100."""


def envelope(
    t: np.ndarray, y: np.ndarray, span: tuple[float, float], bins: int = BINS
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Per non-empty slice of ``span``: (mean t, min y, mean y, max y), after the first
    sample itself (the initial value, which a slice's mean would blur).

    Args:
        t: (m,) increasing sample times, evenly spaced (a run's control instants).
        y: (m,) the samples.
        span: (start, end) of the figure's time axis, common to every curve on it (so
            that every curve's slices are the same pixel columns).
        bins: at most this many slices of the span, each a multiple of :data:`CYCLE`
            sample steps.

    Returns:
        The four (k + 1,) arrays, or None when a plain line shows every sample (at most
        ``bins`` samples, or an empty span). The mean of a last slice shorter than the
        others is NaN (a gap in the line).
    """
    t0, t1 = span
    if len(t) <= bins or not t1 > t0:
        return None
    step = (t[-1] - t[0]) / (len(t) - 1)
    per_bin = CYCLE * int(np.ceil((t1 - t0) / step / (CYCLE * bins)))
    index = np.rint((t - t0) / step).astype(np.intp) // per_bin
    starts = np.flatnonzero(np.r_[True, index[1:] != index[:-1]])
    count = np.diff(np.r_[starts, len(t)])
    mean = np.add.reduceat(y, starts) / count
    if len(count) > 1 and count[-1] < per_bin:
        mean[-1] = np.nan
    first = y[:1]
    return (
        np.r_[t[:1], np.add.reduceat(t, starts) / count],
        np.r_[first, np.minimum.reduceat(y, starts)],
        np.r_[first, mean],
        np.r_[first, np.maximum.reduceat(y, starts)],
    )


def draw(
    ax: Any,
    t: np.ndarray,
    y: np.ndarray,
    span: tuple[float, float],
    *,
    color: str,
    lw: float,
    label: str | None = None,
    layer: int = 0,
    **line: Any,
) -> None:
    """One curve on ``ax``: the envelope band and the mean line, or the plain samples.

    Args:
        color: the law's colour, of the band and the line.
        lw: the line's width.
        label: the legend label (given to the line only).
        layer: the line's place in the stack of lines (higher: on top; 0 to 99).
        line: further line properties (the law's line style, ``ls``).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    env = envelope(t, y, span)
    style = {"color": color, "lw": lw, "zorder": LINE_ZORDER + layer / 100, **line}
    if label is not None:
        style["label"] = label
    if env is None:
        ax.plot(t, y, **style)
        return
    tm, lo, mean, hi = env
    ax.fill_between(tm, lo, hi, color=color, alpha=FILL_ALPHA, lw=0, zorder=FILL_ZORDER)
    ax.plot(tm, mean, **style)
