"""Tests of sim.fuzzy and sim/csrc/fuzzy.c: Table 1, inference, C twin, mapping, config."""

from __future__ import annotations

import json
import math

import law_oracles
import numpy as np
import pytest
from law_oracles import FuzzyGain, infer

from armdyn.derive.errors import OptionError
from armdyn.sim import fuzzy
from armdyn.sim.fuzzy import LABELS, RULES, FuzzyConfig

# Table 1 of Ozguney & Burkan, typed again from the paper (independent of the JSON file).
# Rows: first axis NONE..PONE (the paper prints the first as "NON E"); columns: second axis.
PAPER_TABLE_1 = [
    ["NONE", "NONE", "NB", "NB", "NS", "NS", "Z"],
    ["NONE", "NB", "NB", "NS", "NS", "Z", "PS"],
    ["NB", "NB", "NS", "NS", "Z", "PS", "PS"],
    ["NB", "NS", "NS", "Z", "PS", "PS", "PB"],
    ["NS", "NS", "Z", "PS", "PS", "PB", "PB"],
    ["NS", "Z", "PS", "PS", "PB", "PB", "PONE"],
    ["Z", "PS", "PS", "PB", "PB", "PONE", "PONE"],
]  # fmt: skip
PAPER_LABELS = ["NONE", "NB", "NS", "Z", "PS", "PB", "PONE"]
PEAKS = [k / 6 for k in range(7)]
SKFUZZY_POINTS = 24001  # 24000 intervals: every set peak k/6 lies on the grid


# ---------------------------------------------------------------- table and sets


def test_table_equals_paper_table_1():
    assert list(LABELS) == PAPER_LABELS
    assert [list(row) for row in fuzzy.load_table()] == PAPER_TABLE_1
    raw = json.loads((fuzzy.C_SOURCE_DIR.parent / fuzzy.TABLE_FILE).read_text(encoding="utf-8"))
    assert raw["table"] == PAPER_TABLE_1
    assert raw["rows"] == PAPER_LABELS and raw["columns"] == PAPER_LABELS
    indices = tuple(tuple(PAPER_LABELS.index(c) for c in row) for row in PAPER_TABLE_1)
    assert indices == RULES


def test_table_is_monotone_and_symmetric():
    r = np.array(RULES)
    assert np.all(np.diff(r, axis=0) >= 0) and np.all(np.diff(r, axis=1) >= 0)
    assert np.array_equal(r, r.T)
    assert np.array_equal(r[::-1, ::-1], 6 - r)  # point symmetry about Z


def test_membership_sets():
    for k, p in enumerate(PEAKS):
        mu = law_oracles.membership(p)
        assert mu[k] == pytest.approx(1.0, abs=1e-15)
        assert np.sum(mu) == pytest.approx(1.0, abs=1e-15)
    mu = law_oracles.membership(0.25)  # halfway between NB (1/6) and NS (2/6)
    np.testing.assert_allclose(mu, [0, 0.5, 0.5, 0, 0, 0, 0], atol=1e-15)


def test_bad_table_file_raises(tmp_path):
    data = {"labels": PAPER_LABELS, "rows": PAPER_LABELS, "columns": PAPER_LABELS}
    bad = [row[:] for row in PAPER_TABLE_1]
    bad[2][3] = "XX"
    path = tmp_path / "t.json"
    path.write_text(json.dumps({**data, "table": bad}))
    with pytest.raises(OptionError, match=r"table\[2\]\[3\]"):
        fuzzy.load_table(path)
    path.write_text(json.dumps({**data, "table": PAPER_TABLE_1[:6]}))
    with pytest.raises(OptionError, match="7 rows"):
        fuzzy.load_table(path)


# ---------------------------------------------------------------- inference


def test_known_outputs():
    # At the corners a single rule fires fully: NONE (half triangle, centroid 1/18) and PONE.
    assert infer(0.0, 0.0) == pytest.approx(1 / 18, abs=1e-15)
    assert infer(1.0, 1.0) == pytest.approx(17 / 18, abs=1e-15)
    assert infer(0.0, 1.0) == pytest.approx(0.5, abs=1e-15)
    assert infer(0.5, 0.5) == pytest.approx(0.5, abs=1e-15)
    # At any pair of peaks one rule fires fully: the full set's centroid.
    centroid = [1 / 18, 1 / 6, 2 / 6, 3 / 6, 4 / 6, 5 / 6, 17 / 18]
    for i, p in enumerate(PEAKS):
        for j, q in enumerate(PEAKS):
            assert infer(p, q) == pytest.approx(centroid[RULES[i][j]], abs=1e-14)


def test_exact_centroid_of_clipped_sets():
    # One set Z clipped at 0.3: a trapezoid symmetric about 1/2.
    assert law_oracles._centroid([0, 0, 0, 0.3, 0, 0, 0]) == pytest.approx(0.5, abs=1e-15)
    # NONE clipped at h, in t = 6y on [0, 1]: F0 = int min(h, 1 - t) = h - h^2/2,
    # F1 = int t min(h, 1 - t) = h (1 - h)^2 / 2 + h^2 / 2 - h^3 / 3, centroid F1 / (6 F0).
    for h in (1.0, 0.75, 0.5, 0.1):
        F0, F1 = h - h**2 / 2, h * (1 - h) ** 2 / 2 + h**2 / 2 - h**3 / 3
        assert law_oracles._centroid([h, 0, 0, 0, 0, 0, 0]) == pytest.approx(
            F1 / (6 * F0), abs=1e-15
        )
    # Random clip levels against a fine midpoint sum of the piecewise-linear aggregate.
    y = (np.arange(600000) + 0.5) / 600000
    mu = np.maximum(0.0, 1.0 - 6.0 * np.abs(y[:, None] - np.array(PEAKS)))
    rng = np.random.default_rng(7)
    for _ in range(5):
        alpha = rng.uniform(0, 1, 7) * (rng.uniform(size=7) < 0.6)
        alpha[3] = max(alpha[3], 0.2)
        agg = np.max(np.minimum(alpha, mu), axis=1)
        approx = float(np.sum(y * agg) / np.sum(agg))
        assert law_oracles._centroid(list(alpha)) == pytest.approx(approx, abs=1e-9)


def test_output_properties():
    rng = np.random.default_rng(3)
    for x1, x2 in rng.uniform(0, 1, (200, 2)):
        y = infer(x1, x2)
        assert 1 / 18 - 1e-15 <= y <= 17 / 18 + 1e-15
        assert infer(x2, x1) == pytest.approx(y, abs=1e-15)  # table symmetric
        assert infer(1 - x1, 1 - x2) == pytest.approx(1 - y, abs=1e-12)  # point symmetric
    diag = [infer(x, x) for x in np.linspace(0, 1, 301)]
    assert np.all(np.diff(diag) >= -1e-15)  # larger errors on both axes -> larger L
    # Off the diagonal min-max-centroid ripples a little inside runs of equal table entries
    # (a clipped half set's centroid moves inward): bounded by 0.016 of the output range.
    xs = np.linspace(0, 1, 121)
    grid = np.array([[infer(a, b) for b in xs] for a in xs])
    assert (np.maximum.accumulate(grid, axis=0) - grid).max() < 0.016


def test_infer_clips_and_rejects_nan():
    assert infer(-0.5, 2.0) == infer(0.0, 1.0)
    with pytest.raises(OptionError, match="x1"):
        infer(math.nan, 0.5)
    with pytest.raises(OptionError, match="x2"):
        infer(0.5, math.inf)


# ---------------------------------------------------------------- scikit-fuzzy reference


@pytest.fixture(scope="module")
def skfuzzy_sim():
    ctrl = pytest.importorskip("skfuzzy.control")
    skfuzzy = pytest.importorskip("skfuzzy")
    u = np.linspace(0.0, 1.0, SKFUZZY_POINTS)
    x1, x2 = ctrl.Antecedent(u, "x1"), ctrl.Antecedent(u, "x2")
    out = ctrl.Consequent(u, "L", defuzzify_method="centroid")
    for var in (x1, x2, out):
        for k, name in enumerate(PAPER_LABELS):
            p = k / 6
            var[name] = skfuzzy.trimf(u, [max(p - 1 / 6, 0.0), p, min(p + 1 / 6, 1.0)])
    rules = [
        ctrl.Rule(x1[PAPER_LABELS[i]] & x2[PAPER_LABELS[j]], out[PAPER_TABLE_1[i][j]])
        for i in range(7)
        for j in range(7)
    ]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False)


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_python_equals_skfuzzy(skfuzzy_sim):
    rng = np.random.default_rng(20240613)
    points = [(0.0, 0.0), (1.0, 1.0), (0.0, 1.0), (1 / 6, 0.5), (0.25, 0.75)]
    points += [tuple(p) for p in rng.uniform(0, 1, (45, 2))]
    for x1, x2 in points:
        skfuzzy_sim.input["x1"] = x1
        skfuzzy_sim.input["x2"] = x2
        skfuzzy_sim.compute()
        ref = skfuzzy_sim.output["L"]
        assert infer(x1, x2) == pytest.approx(ref, abs=1e-6), (x1, x2)


# ---------------------------------------------------------------- C twin


@pytest.fixture(scope="module")
def clib():
    flags = ("-O2", "-Wall", "-Wextra", "-pedantic", "-Werror")
    return fuzzy.build_c_library(flags=flags)


def test_c_library_uses_cc_and_the_cache(tmp_path, monkeypatch):
    """build_c_library compiles with $CC into derive.loader's cache, like the loop library."""
    from armdyn.derive.errors import CompilerError

    monkeypatch.setenv("ARMDYN_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(CompilerError, match="no-such-cc"):
        fuzzy.build_c_library()
    monkeypatch.setenv("CC", "cc")
    lib = fuzzy.build_c_library(tmp_path / "ignored")
    assert lib.armdyn_fuzzy_check(fuzzy.c_struct()) == 0
    assert list((tmp_path / "cache").glob("*/libarmdyn_fuzzy.so"))
    assert not (tmp_path / "ignored").exists()


def test_c_equals_python(clib):
    s = fuzzy.c_struct()
    assert clib.armdyn_fuzzy_check(s) == 0
    rng = np.random.default_rng(11)
    special = np.array(PEAKS + [k / 12 for k in range(13)] + [1e-300, 1 - 1e-16])
    g1, g2 = np.meshgrid(special, special, indexing="ij")
    x1 = np.concatenate([g1.ravel(), rng.uniform(0, 1, 1000 - g1.size)])
    x2 = np.concatenate([g2.ravel(), rng.uniform(0, 1, 1000 - g2.size)])
    got = fuzzy.c_infer_n(clib, s, x1, x2)
    want = np.array([infer(a, b) for a, b in zip(x1, x2, strict=True)])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    for a, b in [(0.0, 0.0), (1.0, 1.0), (0.3, 0.9)]:
        assert clib.armdyn_fuzzy_infer(s, a, b) == pytest.approx(infer(a, b), abs=1e-12)


def test_c_clipping_nan_and_bad_table(clib):
    s = fuzzy.c_struct()
    assert clib.armdyn_fuzzy_infer(s, -3.0, math.inf) == pytest.approx(infer(0, 1), abs=1e-15)
    assert math.isnan(clib.armdyn_fuzzy_infer(s, math.nan, 0.5))
    bad = fuzzy.c_struct()
    bad.rule[3][4] = 7
    assert clib.armdyn_fuzzy_check(bad) == 1 + 3 * 7 + 4
    assert math.isnan(clib.armdyn_fuzzy_infer(bad, 0.5, 4 / 6))


# ---------------------------------------------------------------- mapping and config


def test_default_config_and_range_of_L():
    c = FuzzyConfig()
    assert (c.axes, c.e_max, c.de_max, c.lam, c.L_min, c.L_max) == (
        "error-rate",
        0.1,
        3.0,
        30.0,
        0.1,
        1.9,
    )
    g = FuzzyGain()
    zero = np.zeros(3)
    assert g(zero, zero) == pytest.approx(0.1 + 1.8 / 18, abs=1e-15)
    big = np.full(3, 10.0)
    assert g(big, big) == pytest.approx(0.1 + 1.8 * 17 / 18, abs=1e-15)
    assert g(zero, big) == pytest.approx(1.0, abs=1e-15)  # Z -> middle of the range
    with pytest.raises(AttributeError):
        c.e_max = 1.0  # frozen


def test_axes_error_rate_normalization_and_clipping():
    g = FuzzyGain(FuzzyConfig(e_max=0.1, de_max=2.0))
    e = np.array([0.03, 0.0, -0.04])  # norm 0.05 rad
    de = np.array([0.0, -1.2, 1.6])  # norm 2.0 rad/s
    assert g.axes(e, de) == pytest.approx((0.5, 1.0), abs=1e-15)
    assert g.axes(10 * e, 10 * de) == (1.0, 1.0)
    assert g(e, de) == pytest.approx(0.1 + 1.8 * infer(0.5, 1.0), abs=1e-15)


def test_axes_other_modes():
    e = np.array([0.02, -0.06, 0.01])
    de = np.array([0.3, 0.3, -0.9])
    r = de + 30.0 * e
    g = FuzzyGain(FuzzyConfig(axes="error-r", e_max=0.1, de_max=3.0, lam=30.0))
    assert g.axes(e, de) == pytest.approx((np.linalg.norm(e) / 0.1, np.linalg.norm(r) / 3.0))
    g = FuzzyGain(FuzzyConfig(axes="e1-e2", e_max=0.08))
    assert g.axes(e, de) == pytest.approx((0.25, 0.75))
    assert g.axes(-e, de) == g.axes(e, de)
    g = FuzzyGain(FuzzyConfig(axes="max-mean", e_max=0.1))
    assert g.axes(e, de) == pytest.approx((0.6, 0.3))
    assert g.axes(100 * e, de) == (1.0, 1.0)


def test_bad_inputs_raise():
    g = FuzzyGain()
    cases = [
        ((np.zeros(3), np.zeros(2)), "de"),
        ((np.array([0.0, math.nan, 0.0]), np.zeros(3)), "e"),
        ((np.zeros(3), np.array([0.0, 0.0, math.inf])), "de"),
        ((np.zeros((3, 1)), np.zeros(3)), "e"),
    ]
    for args, option in cases:
        with pytest.raises(OptionError) as err:
            g(*args)
        assert err.value.option == option
    with pytest.raises(OptionError, match="2 joints"):
        FuzzyGain(FuzzyConfig(axes="e1-e2"))(np.zeros(1), np.zeros(1))


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("axes", "error"),
        ("axes", None),
        ("e_max", 0.0),
        ("e_max", -0.1),
        ("e_max", math.nan),
        ("de_max", math.inf),
        ("de_max", "3"),
        ("lam", 0),
        ("L_min", math.nan),
        ("L_min", -1.0),
        ("L_max", math.inf),
        ("L_max", True),
    ],
)
def test_bad_config_raises(field, value):
    with pytest.raises(OptionError) as err:
        FuzzyConfig(**{field: value})
    assert err.value.option == field
    assert field in str(err.value)


def test_L_min_above_L_max_raises():
    with pytest.raises(OptionError, match="L_max"):
        FuzzyConfig(L_min=2.0, L_max=1.0)
    assert FuzzyConfig(L_min=1.0, L_max=1.0).L_min == 1.0  # constant gain is allowed
