"""Fuzzy logic controller for the adaptation gain L (Ozguney & Burkan, section 3, Table 1).

Seven triangular sets NONE, NB, NS, Z, PS, PB, PONE with peaks at k/6 (k = 0..6) and
half-width 1/6 on the normalized universe [0, 1], for both inputs and the output. Mamdani
inference: min for AND and for implication, max for aggregation, centroid
defuzzification computed exactly (the aggregated membership is piecewise linear).

The rule table is data (``sim/fuzzy_table1.json``); the inference is ``sim/csrc/fuzzy.c``
(the one implementation: the generated controllers embed it, :func:`build_c_library` loads
it for Python), given the table through :func:`c_struct`; its numpy oracle is in
tests/law_oracles.py. See ``docs/fuzzy.md``.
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
