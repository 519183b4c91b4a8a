"""Fuzzy logic controller for the adaptation gain L (Ozguney & Burkan, section 3, Table 1).

Seven triangular sets NONE, NB, NS, Z, PS, PB, PONE with peaks at k/6 (k = 0..6) and
half-width 1/6 on the normalized universe [0, 1], for both inputs and the output. Mamdani
inference: min for AND and for implication, max for aggregation, centroid
defuzzification computed exactly (the aggregated membership is piecewise linear).

The rule table is data (``sim/fuzzy_table1.json``); ``sim/csrc/fuzzy.c`` is the C twin
of :func:`infer` and gets the same table through :func:`c_struct`. See ``docs/fuzzy.md``.

Typical use::

    gain = FuzzyGain(FuzzyConfig())
    L = gain(q - q_d, qd - qd_d)   # rad, rad/s -> L in [L_min, L_max]
"""

from __future__ import annotations

import ctypes
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TypeGuard

import numpy as np

from ..derive.cache import compile_cached
from ..derive.errors import CompilerError, OptionError

LABELS: tuple[str, ...] = ("NONE", "NB", "NS", "Z", "PS", "PB", "PONE")
"""Set labels in universe order; set k peaks at k/6."""

NSETS = len(LABELS)
AXES_MODES: tuple[str, ...] = ("error-rate", "error-r", "e1-e2", "max-mean")
"""Ways to map joint errors to the two table axes, see :class:`FuzzyConfig`."""

TABLE_FILE = "fuzzy_table1.json"
C_SOURCE_DIR = Path(__file__).resolve().parent / "csrc"

Rules = tuple[tuple[int, ...], ...]


def load_table(path: str | Path | None = None) -> tuple[tuple[str, ...], ...]:
    """Reads the 7x7 rule table (labels) from JSON.

    Args:
        path: a JSON file like ``sim/fuzzy_table1.json``; None reads the packaged one.

    Returns:
        table[i][j]: output label for "axis 1 is LABELS[i] AND axis 2 is LABELS[j]".

    Raises:
        OptionError: the file's labels, shape or entries are not a 7x7 table of LABELS.
    """
    if path is None:
        text = resources.files(__package__ or "sim").joinpath(TABLE_FILE).read_text("utf-8")
        where = TABLE_FILE
    else:
        text = Path(path).read_text(encoding="utf-8")
        where = str(path)
    data = json.loads(text)
    for key in ("labels", "rows", "columns"):
        if tuple(data.get(key, ())) != LABELS:
            raise OptionError(f"{where}: {key}", data.get(key), f"must be {list(LABELS)}")
    table = data.get("table")
    if not isinstance(table, list) or len(table) != NSETS:
        raise OptionError(f"{where}: table", table, f"must be a list of {NSETS} rows")
    for i, row in enumerate(table):
        if not isinstance(row, list) or len(row) != NSETS:
            raise OptionError(f"{where}: table[{i}]", row, f"must have {NSETS} entries")
        for j, cell in enumerate(row):
            if cell not in LABELS:
                raise OptionError(f"{where}: table[{i}][{j}]", cell, f"use one of {LABELS}")
    return tuple(tuple(row) for row in table)


def rule_indices(table: Sequence[Sequence[str]]) -> Rules:
    """Converts a label table (as from :func:`load_table`) to output set indices 0..6."""
    return tuple(tuple(LABELS.index(cell) for cell in row) for row in table)


RULES: Rules = rule_indices(load_table())
"""Table 1 as set indices: RULES[i][j] = output set of rule (i, j)."""


def membership(x: float) -> np.ndarray:
    """Memberships of x in the seven sets.

    Args:
        x: a point of the normalized universe [0, 1].

    Returns:
        Shape (7,): mu_k(x) = max(0, 1 - 6 |x - k/6|); the end sets are half triangles.
    """
    peaks = np.arange(NSETS) / (NSETS - 1)
    return np.maximum(0.0, 1.0 - (NSETS - 1) * np.abs(x - peaks))


def _fuzzify(x: float) -> tuple[int, float]:
    """Set index k in 0..5 and membership of set k+1 (set k has 1 - w), x in [0, 1]."""
    u = 6.0 * x
    k = min(int(u), NSETS - 2)
    return k, u - k


def _seg_f(a: float, b: float, t: float) -> float:
    """Aggregated membership on an output segment: max(min(a, 1 - t), min(b, t))."""
    return max(min(a, 1.0 - t), min(b, t))


def _seg_moments(a: float, b: float) -> tuple[float, float]:
    """Exact integrals of f and t f over t in [0, 1] for the segment's clip levels a, b."""
    ts = sorted((0.0, 1.0, 0.5, a, 1.0 - a, b, 1.0 - b))
    s0 = s1 = 0.0
    t0 = ts[0]
    f0 = _seg_f(a, b, t0)
    for t1 in ts[1:]:
        f1 = _seg_f(a, b, t1)
        if t1 > t0:
            dt = t1 - t0
            s0 += dt * (f0 + f1) * 0.5
            s1 += dt * (t0 * (2.0 * f0 + f1) + t1 * (f0 + 2.0 * f1)) / 6.0
        t0, f0 = t1, f1
    return s0, s1


def _centroid(alpha: Sequence[float]) -> float:
    """Exact centroid of max_k min(alpha[k], mu_k(y)) over y in [0, 1]; alpha shape (7,)."""
    num = den = 0.0
    for k in range(NSETS - 1):
        a, b = alpha[k], alpha[k + 1]
        if a == 0.0 and b == 0.0:
            continue
        F0, F1 = _seg_moments(a, b)
        num += k * F0 + F1
        den += F0
    return num / (6.0 * den)


def infer(x1: float, x2: float, rules: Rules = RULES) -> float:
    """Mamdani min-max inference with exact centroid on normalized inputs.

    Args:
        x1: axis 1 (table rows), normalized to [0, 1]; values outside are clipped.
        x2: axis 2 (table columns), normalized to [0, 1]; values outside are clipped.
        rules: output set index per rule, default Table 1.

    Returns:
        The crisp output in [1/18, 17/18] (the centroids of the half sets NONE and PONE).

    Raises:
        OptionError: x1 or x2 is not finite.
    """
    for name, x in (("x1", x1), ("x2", x2)):
        if not math.isfinite(x):
            raise OptionError(name, x, "must be a finite number in [0, 1]")
    x1 = min(max(float(x1), 0.0), 1.0)
    x2 = min(max(float(x2), 0.0), 1.0)
    k1, w1 = _fuzzify(x1)
    k2, w2 = _fuzzify(x2)
    m1 = (1.0 - w1, w1)
    m2 = (1.0 - w2, w2)
    alpha = [0.0] * NSETS
    for a in range(2):
        for b in range(2):
            m = rules[k1 + a][k2 + b]
            w = min(m1[a], m2[b])
            if w > alpha[m]:
                alpha[m] = w
    return _centroid(alpha)


def is_finite_number(value: object) -> TypeGuard[float]:
    """True for a finite real number (int, float or a numpy scalar; not a bool).

    The one number check of the simulator's settings (fuzzy settings, scenario files).
    """
    return (
        isinstance(value, (int, float, np.floating, np.integer))
        and not isinstance(value, bool)
        and math.isfinite(value)
    )


def _positive(name: str, value: object, unit: str) -> None:
    if not is_finite_number(value) or value <= 0.0:
        raise OptionError(name, value, f"must be a finite number > 0 ({unit})")


@dataclass(frozen=True)
class FuzzyConfig:
    """How joint errors become the two table axes, and the range of L.

    Axes modes (e = q - q_d in rad, de = qdot - qdot_d in rad/s, shape (n,)):

    - ``"error-rate"`` (default): x1 = ||e|| / e_max, x2 = ||de|| / de_max; the rule text's
      "IF e = Ei AND de = dEj" with Euclidean norms over the joints.
    - ``"error-r"``: x1 = ||e|| / e_max, x2 = ||de + lam e|| / de_max (the sliding
      variable r of Eq. 6 with Lambda = lam I).
    - ``"e1-e2"``: x1 = |e[0]| / e_max, x2 = |e[1]| / e_max (the header "e1\\e2" taken
      literally; joint 3 is ignored).
    - ``"max-mean"``: x1 = max_i |e_i| / e_max, x2 = mean_i |e_i| / e_max (only the joint
      errors; x2 <= x1, so only the table's lower triangle is used).

    Both axes are clipped to [0, 1] after normalization. L = L_min + (L_max - L_min) * y
    with y the fuzzy output in [1/18, 17/18].

    Attributes:
        axes: one of AXES_MODES.
        e_max: position error that saturates an axis to PONE, rad (> 0).
        de_max: velocity error (or r) that saturates axis 2, rad/s (> 0).
        lam: Lambda of r = de + lam e, 1/s (> 0), used by "error-r" only.
        L_min: L for output 0 (>= 0).
        L_max: L for output 1 (>= L_min).

    Raises:
        OptionError: a value is not finite, not positive, L_min > L_max, or an unknown mode.
    """

    axes: str = "error-rate"
    e_max: float = 0.1
    de_max: float = 3.0
    lam: float = 30.0
    L_min: float = 0.1
    L_max: float = 1.9

    def __post_init__(self) -> None:
        if self.axes not in AXES_MODES:
            raise OptionError("axes", self.axes, f"use one of {', '.join(AXES_MODES)}")
        _positive("e_max", self.e_max, "rad")
        _positive("de_max", self.de_max, "rad/s")
        _positive("lam", self.lam, "1/s")
        for name in ("L_min", "L_max"):
            value = getattr(self, name)
            if not is_finite_number(value) or value < 0.0:
                raise OptionError(name, value, "must be a finite number >= 0")
        if self.L_min > self.L_max:
            raise OptionError("L_min", self.L_min, f"must not exceed L_max={self.L_max!r}")


def _vector(name: str, value: object, n: int | None) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.ndim != 1 or v.size == 0 or (n is not None and v.size != n):
        want = f"shape ({n},)" if n is not None else "shape (n,), n >= 1"
        raise OptionError(name, value, f"must be a 1-D array of {want}")
    if not np.all(np.isfinite(v)):
        raise OptionError(name, value, "must be finite")
    return v


class FuzzyGain:
    """The fuzzy adaptation gain L(e, de) of the fuzzy-adaptive law.

    Args:
        config: axes mode, normalization scales and range of L; default FuzzyConfig().
        rules: output set index per rule, default Table 1 (RULES).
    """

    def __init__(self, config: FuzzyConfig | None = None, rules: Rules = RULES) -> None:
        self.config = config if config is not None else FuzzyConfig()
        self.rules = rules

    def axes(self, e: object, de: object) -> tuple[float, float]:
        """Normalized, clipped table inputs.

        Args:
            e: joint position error q - q_d, rad, shape (n,).
            de: joint velocity error qdot - qdot_d, rad/s, shape (n,).

        Returns:
            (x1, x2), each in [0, 1].

        Raises:
            OptionError: e or de is not a finite 1-D array, shapes differ, or "e1-e2" with n < 2.
        """
        c = self.config
        ev = _vector("e", e, None)
        dv = _vector("de", de, ev.size)
        if c.axes == "error-rate":
            x1, x2 = np.linalg.norm(ev) / c.e_max, np.linalg.norm(dv) / c.de_max
        elif c.axes == "error-r":
            x1, x2 = np.linalg.norm(ev) / c.e_max, np.linalg.norm(dv + c.lam * ev) / c.de_max
        elif c.axes == "e1-e2":
            if ev.size < 2:
                raise OptionError("e", e, 'axes="e1-e2" needs at least 2 joints')
            x1, x2 = abs(ev[0]) / c.e_max, abs(ev[1]) / c.e_max
        else:  # "max-mean"
            a = np.abs(ev)
            x1, x2 = a.max() / c.e_max, a.mean() / c.e_max
        return min(float(x1), 1.0), min(float(x2), 1.0)

    def infer(self, x1: float, x2: float) -> float:
        """Fuzzy output in [1/18, 17/18] for normalized inputs, see :func:`infer`."""
        return infer(x1, x2, self.rules)

    def __call__(self, e: object, de: object) -> float:
        """L = L_min + (L_max - L_min) * infer(*axes(e, de)); e in rad, de in rad/s."""
        c = self.config
        return c.L_min + (c.L_max - c.L_min) * infer(*self.axes(e, de), self.rules)

    def c_struct(self) -> CFuzzy:
        """This gain's rule table as the C struct ``armdyn_fuzzy``."""
        return c_struct(self.rules)


class CFuzzy(ctypes.Structure):
    """ctypes mirror of ``armdyn_fuzzy`` in sim/csrc/fuzzy.h."""

    _fields_ = [("rule", (ctypes.c_int * NSETS) * NSETS)]


def c_struct(rules: Rules = RULES) -> CFuzzy:
    """Fills an ``armdyn_fuzzy`` from set indices (by default Table 1 from the JSON)."""
    s = CFuzzy()
    for i, row in enumerate(rules):
        for j, m in enumerate(row):
            s.rule[i][j] = m
    return s


def build_c_library(
    out_dir: str | Path | None = None, flags: Sequence[str] = ("-O2",)
) -> ctypes.CDLL:
    """Compiles sim/csrc/fuzzy.c into a cached libarmdyn_fuzzy.so and loads it.

    The library is built with ``derive.cache.compile_cached`` (compiler ``$CC``, else
    ``cc``; cache ``derive.cache.cache_dir()``, keyed by the source and the flags), like the
    loop library of :func:`sim.simloop.library_path`.

    Args:
        out_dir: unused (kept for old callers; the library lives in the cache).
        flags: extra compiler flags besides ``-std=c99 -shared -fPIC``.

    Returns:
        The library with argtypes/restype set for the ``armdyn_fuzzy_*`` functions.

    Raises:
        CompilerError: the compiler is missing or fails, or the struct layout differs from
            CFuzzy.
    """
    del out_dir
    out = compile_cached(
        [C_SOURCE_DIR / "fuzzy.c"],
        [C_SOURCE_DIR / "fuzzy.h"],
        C_SOURCE_DIR,
        "libarmdyn_fuzzy.so",
        ("-std=c99", *flags, "-shared", "-fPIC"),
        C_SOURCE_DIR / "fuzzy.c",
        "sim/csrc/fuzzy.c does not compile",
    )
    lib = ctypes.CDLL(str(out))
    dbl, ptr = ctypes.c_double, ctypes.POINTER(CFuzzy)
    dptr = ctypes.POINTER(dbl)
    lib.armdyn_fuzzy_sizeof.restype = ctypes.c_size_t
    lib.armdyn_fuzzy_sizeof.argtypes = []
    lib.armdyn_fuzzy_check.restype = ctypes.c_int
    lib.armdyn_fuzzy_check.argtypes = [ptr]
    lib.armdyn_fuzzy_infer.restype = dbl
    lib.armdyn_fuzzy_infer.argtypes = [ptr, dbl, dbl]
    lib.armdyn_fuzzy_infer_n.restype = None
    lib.armdyn_fuzzy_infer_n.argtypes = [ptr, ctypes.c_size_t, dptr, dptr, dptr]
    if lib.armdyn_fuzzy_sizeof() != ctypes.sizeof(CFuzzy):
        raise CompilerError(out, "sizeof(armdyn_fuzzy) differs from sim.fuzzy.CFuzzy")
    return lib


def c_infer_n(lib: ctypes.CDLL, s: CFuzzy, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Calls ``armdyn_fuzzy_infer_n`` on float64 arrays of one shape (n,); returns (n,)."""
    a = np.ascontiguousarray(x1, dtype=np.float64)
    b = np.ascontiguousarray(x2, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 1:
        raise OptionError("x1, x2", (a.shape, b.shape), "must be 1-D arrays of one shape")
    out = np.empty_like(a)
    dptr = ctypes.POINTER(ctypes.c_double)
    lib.armdyn_fuzzy_infer_n(
        ctypes.byref(s),
        a.size,
        a.ctypes.data_as(dptr),
        b.ctypes.data_as(dptr),
        out.ctypes.data_as(dptr),
    )
    return out
