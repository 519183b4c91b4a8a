"""Eq. 12 of the paper, printed and corrected, checked against Pinocchio (docs/eq12-errata.md)."""

from __future__ import annotations

import ctypes
import math
import subprocess
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from armdyn.derive import eq12
from armdyn.derive.errors import OptionError

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "urdf" / "arm3.urdf"
N_STATES = 20
ATOL = 1e-10  # quantities are O(1..100) in SI units; double round-off is ~1e-14
DEVIATES = 1e-2  # a printing error changes an entry by O(0.1..10) somewhere in the sample
TABLE2 = eq12.Arm3Params.table2()

ENTRIES = (
    [f"M{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)]
    + [f"C{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)]
    + ["G11", "G21", "G31"]
)


def _random_params(rng: np.random.Generator) -> eq12.Arm3Params:
    u = rng.uniform
    return eq12.Arm3Params(
        m1=u(1, 20), m2=u(1, 20), L1=u(0.5, 2), L2=u(0.5, 2), lc1=u(0.1, 1), lc2=u(0.1, 1),
        I1=u(0.01, 1), I2=u(0.01, 2), I3=u(0.01, 2), g=u(1, 15),
    )  # fmt: skip


def _pin_model(p: eq12.Arm3Params) -> pin.Model:
    """arm3.urdf with its inertias, elbow offset and gravity replaced by those of ``p``."""
    model = pin.buildModelFromUrdf(str(URDF))
    model.inertias[1] = pin.Inertia(1.0, np.zeros(3), np.diag([p.I1 / 2, p.I1 / 2, p.I1]))
    model.inertias[2] = pin.Inertia(p.m1, np.array([p.lc1, 0, 0]), np.diag([0, p.I2, p.I2]))
    model.inertias[3] = pin.Inertia(p.m2, np.array([p.lc2, 0, 0]), np.diag([0, p.I3, p.I3]))
    placement = model.jointPlacements[3]
    placement.translation = np.array([p.L1, 0.0, 0.0])
    model.jointPlacements[3] = placement
    model.gravity = pin.Motion(np.array([0.0, 0.0, -p.g]), np.zeros(3))
    return model


@pytest.fixture(scope="module")
def urdf_model() -> tuple[pin.Model, pin.Data]:
    """Pinocchio's model of arm3.urdf as shipped (Table 2)."""
    model = pin.buildModelFromUrdf(str(URDF))
    return model, model.createData()


@pytest.fixture(scope="module", params=["table2", "random"])
def arm(request, urdf_model) -> tuple[eq12.Arm3Params, pin.Model, pin.Data]:
    """(params, Pinocchio model, data): Table 2 with the URDF as is, or random parameters."""
    if request.param == "table2":
        return (eq12.Arm3Params.table2(), *urdf_model)
    p = _random_params(np.random.default_rng(7))
    model = _pin_model(p)
    return p, model, model.createData()


def _states(seed: int, n: int = N_STATES):
    """n random (q, dq, v, a), each of shape (3,)."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (
            rng.uniform(-math.pi, math.pi, 3),
            rng.uniform(-2, 2, 3),
            rng.uniform(-2, 2, 3),
            rng.uniform(-5, 5, 3),
        )


def _M(model, data, q):
    M = pin.crba(model, data, q)
    return np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle only


def _C(model, data, q, dq):
    return pin.computeCoriolisMatrix(model, data, q, dq).copy()


def _G(model, data, q):
    return pin.computeGeneralizedGravity(model, data, q).copy()


def _Mdot(model, data, q, dq, h=1e-6):
    return (_M(model, data, q + h * dq) - _M(model, data, q - h * dq)) / (2 * h)


def _entry(name: str, M, C, G) -> float:
    i = int(name[1]) - 1
    if name[0] == "G":
        return G[i]
    return (M if name[0] == "M" else C)[i, int(name[2]) - 1]


# ---------------------------------------------------------------- corrected Eq. 12


def test_mass_matrix_matches_pinocchio(arm):
    p, model, data = arm
    for q, *_ in _states(1):
        np.testing.assert_allclose(eq12.mass_matrix(q, p), _M(model, data, q), rtol=0, atol=ATOL)


def test_gravity_matches_pinocchio(arm):
    p, model, data = arm
    for q, *_ in _states(2):
        np.testing.assert_allclose(eq12.gravity(q, p), _G(model, data, q), rtol=0, atol=ATOL)


def test_printed_gravity_matches_pinocchio(urdf_model):
    for q, *_ in _states(3):
        np.testing.assert_allclose(
            eq12.printed_gravity(q), _G(*urdf_model, q), rtol=0, atol=ATOL
        )  # fmt: skip


def test_coriolis_matches_pinocchio(arm):
    p, model, data = arm
    for q, dq, *_ in _states(4):
        np.testing.assert_allclose(
            eq12.coriolis(q, dq, p), _C(model, data, q, dq), rtol=0, atol=ATOL
        )


@pytest.mark.parametrize("form", ["coriolis", "coriolis_paper_form"])
def test_coriolis_times_dq_is_pinocchio_bias(arm, form):
    p, model, data = arm
    for q, dq, *_ in _states(5):
        bias = pin.rnea(model, data, q, dq, np.zeros(3)) - _G(model, data, q)
        got = getattr(eq12, form)(q, dq, p) @ dq
        np.testing.assert_allclose(got, bias, rtol=0, atol=ATOL)


def test_christoffel_coriolis_is_symmetric_in_velocities(arm):
    p = arm[0]
    for q, x, y, _ in _states(6):
        np.testing.assert_allclose(
            eq12.coriolis(q, x, p) @ y, eq12.coriolis(q, y, p) @ x, rtol=0, atol=ATOL
        )


def test_mdot_minus_2c_is_skew(arm):
    p, model, data = arm
    for q, dq, *_ in _states(8):
        N = _Mdot(model, data, q, dq) - 2 * eq12.coriolis(q, dq, p)
        np.testing.assert_allclose(N + N.T, 0.0, rtol=0, atol=1e-7)  # central differences


def test_paper_form_is_energy_consistent_but_not_skew(arm):
    """q̇ᵀ(Ṁ − 2C)q̇ = 0 for any valid factorization; rᵀ(Ṁ − 2C)r = 0 only for a skew one."""
    p, model, data = arm
    worst = 0.0
    for q, dq, r, _ in _states(9):
        N = _Mdot(model, data, q, dq) - 2 * eq12.coriolis_paper_form(q, dq, p)
        np.testing.assert_allclose(dq @ N @ dq, 0.0, rtol=0, atol=1e-6)
        worst = max(worst, abs(r @ N @ r), np.abs(N + N.T).max())
    assert worst > 1.0


def test_paper_form_differs_from_christoffel(arm):
    p = arm[0]
    diff = max(
        np.abs(eq12.coriolis_paper_form(q, dq, p) - eq12.coriolis(q, dq, p)).max()
        for q, dq, *_ in _states(10)
    )
    assert diff > 1.0


def test_paper_form_keeps_printed_velocity_pattern():
    """Each entry of the corrected paper form depends on the same velocities as printed."""
    for q, *_ in _states(11, 5):
        for k in range(3):
            e_k = np.eye(3)[k]
            printed = np.abs(eq12.printed_coriolis(q, e_k)) > 1e-12
            corrected = np.abs(eq12.coriolis_paper_form(q, e_k)) > 1e-12
            np.testing.assert_array_equal(corrected, printed)


# ---------------------------------------------------------------- the print and its errata


def _reference(q, dq, urdf_model):
    """M, G from Pinocchio; C the paper's factorization, corrected (checked against rnea)."""
    return _M(*urdf_model, q), eq12.coriolis_paper_form(q, dq), _G(*urdf_model, q)


def _max_deviation(name, printed, reference, seed=12) -> float:
    return max(
        abs(_entry(name, *printed(q, dq)) - _entry(name, *reference(q, dq)))
        for q, dq, *_ in _states(seed)
    )


def _printed(q, dq):
    return eq12.printed_mass_matrix(q), eq12.printed_coriolis(q, dq), eq12.printed_gravity(q)


@pytest.mark.parametrize("name", sorted(eq12.PRINTED_ERRATA))
def test_printed_entry_deviates(name, urdf_model):
    def ref(q, dq):
        return _reference(q, dq, urdf_model)

    assert _max_deviation(name, _printed, ref) > DEVIATES


@pytest.mark.parametrize("name", [e for e in ENTRIES if e not in eq12.PRINTED_ERRATA])
def test_printed_entry_agrees(name, urdf_model):
    def ref(q, dq):
        return _reference(q, dq, urdf_model)

    assert _max_deviation(name, _printed, ref) < ATOL


def test_printed_m11_depends_on_q1_and_can_be_negative():
    """cos q12 = cos(q1 + q2) makes the printed M depend on the base angle, and indefinite."""
    q = np.array([math.pi / 2, math.pi / 2, 0.0])
    M = eq12.printed_mass_matrix(q)
    np.testing.assert_allclose(M[0, 0], 0.02 - 5.0, rtol=0, atol=ATOL)
    assert np.linalg.eigvalsh(M).min() < 0
    m11_a = eq12.printed_mass_matrix([0.0, 0.3, 0.2])[0, 0]
    m11_b = eq12.printed_mass_matrix([1.0, 0.3, 0.2])[0, 0]
    assert abs(m11_a - m11_b) > 1.0


def _eq12_with(errors: frozenset[str], q, dq, p: eq12.Arm3Params = TABLE2):
    """Eq. 12 in the paper's factorization with exactly the printing errors ``errors``.

    Written for lc = L/2 (Table 2); tags are those of eq12.ERROR_KINDS.
    """
    s2, c2, s3, c3 = math.sin(q[1]), math.cos(q[1]), math.sin(q[2]), math.cos(q[2])
    s23, c23 = math.sin(q[1] + q[2]), math.cos(q[1] + q[2])
    P2 = p.m1 * (p.L1 / 2) ** 2 + p.I2 + p.m2 * p.L1**2
    P4 = p.m2 * (p.L2 / 2) ** 2 + p.I3
    P3 = p.m2 * p.L1 * ((p.L2 / 2) ** 2 if "lc2sq" in errors else p.L2 / 2)
    m11a = p.m2 * p.L1 * p.L2 * c2 if "m11a" in errors else p.m2 * p.L1**2 * c2**2
    m11b = p.m2 * p.L1 * (p.I3 if "m11b" in errors else p.L2) * c23 * c2
    m11c = P4 * (math.cos(q[0] + q[1]) if "m11c" in errors else c23**2)
    m11 = p.I1 + (p.m1 * (p.L1 / 2) ** 2 + p.I2) * c2**2 + m11a + m11b + m11c
    m22 = P2 + p.m2 * p.L1 * p.L2 * c3 + P4  # M22 keeps m2 L1 L2: no lc2sq there
    M = np.array([[m11, 0, 0], [0, m22, P3 * c3 + P4], [0, P3 * c3 + P4, P4]])
    t12 = s2 * c23 if "trig2" in errors else math.sin(2 * q[1] + q[2])
    t31 = s2 * c23 if "trig3" in errors else c2 * s23
    d1, d2, d3 = dq
    C = np.array(
        [
            [-2 * P4 * s23 * c23 * (d2 + d3), -2 * (P2 * s2 * c2 + P3 * t12) * d1,
             -2 * P3 * c2 * s23 * d1],
            [(P2 * s2 * c2 + P3 * t12 + P4 * s23 * c23) * d1, -2 * P3 * s3 * d3, -P3 * s3 * d3],
            [(P3 * t31 + P4 * s23 * c23) * d1, P3 * s3 * d2, 0.0],
        ]
    )  # fmt: skip
    if "sign" in errors:
        C = -C
    g3 = p.g * p.m2 * p.L2 / 2 * c23
    G = np.array([0.0, p.g * (p.m1 * p.L1 / 2 + p.m2 * p.L1) * c2 + g3, g3])
    return M, C, G


def test_error_model_reproduces_print_and_correction(urdf_model):
    everything = frozenset(eq12.ERROR_KINDS)
    for q, dq, *_ in _states(13):
        for got, ref in zip(_eq12_with(everything, q, dq), _printed(q, dq), strict=True):
            np.testing.assert_allclose(got, ref, rtol=0, atol=ATOL)
        for got, ref in zip(
            _eq12_with(frozenset(), q, dq), _reference(q, dq, urdf_model), strict=True
        ):
            np.testing.assert_allclose(got, ref, rtol=0, atol=ATOL)


@pytest.mark.parametrize("tag", sorted(eq12.ERROR_KINDS))
def test_each_printing_error_is_real_and_where_listed(tag):
    """With only this error present, exactly the entries the errata list for it deviate."""

    def clean(q, dq):
        return _eq12_with(frozenset(), q, dq)

    def one_error(q, dq):
        return _eq12_with(frozenset({tag}), q, dq)

    listed = {e for e, tags in eq12.PRINTED_ERRATA.items() if tag in tags}
    assert listed
    deviating = {e for e in ENTRIES if _max_deviation(e, one_error, clean, seed=14) > DEVIATES}
    assert deviating == listed
    for e in set(ENTRIES) - listed:
        assert _max_deviation(e, one_error, clean, seed=14) < ATOL


def test_errata_tags_are_all_used():
    used = {t for tags in eq12.PRINTED_ERRATA.values() for t in tags}
    assert used == set(eq12.ERROR_KINDS)
    assert set(eq12.PRINTED_ERRATA) <= set(ENTRIES)


# ---------------------------------------------------------------- lumped regressor


def test_lumped_regressor_matches_pinocchio(arm):
    p, model, data = arm
    P = eq12.lumped_params(p)
    for q, dq, v, a in _states(15):
        ref = _M(model, data, q) @ a + _C(model, data, q, dq) @ v + _G(model, data, q)
        Y = eq12.lumped_regressor(q, dq, v, a)
        assert Y.shape == (3, 6)
        np.testing.assert_allclose(Y @ P, ref, rtol=0, atol=1e-9)
        np.testing.assert_allclose(
            eq12.lumped_regressor(q, dq, dq, a) @ P, pin.rnea(model, data, q, dq, a),
            rtol=0, atol=1e-9,
        )  # fmt: skip


def test_lumped_parameters_are_minimal():
    """The six columns are linearly independent functions: no lumped parameter is redundant."""
    Y = np.vstack([eq12.lumped_regressor(*s) for s in _states(16)])
    s = np.linalg.svd(Y, compute_uv=False)
    assert s.size == 6 and s[-1] / s[0] > 1e-3


def test_lumped_regressor_c_matches_python(tmp_path):
    bench = ROOT / "benchmarks"
    lib_path = tmp_path / "libarm3_lumped.so"
    subprocess.run(
        ["gcc", "-std=c99", "-O2", "-Wall", "-Werror", "-shared", "-fPIC", "-o", str(lib_path),
         str(bench / "arm3_lumped.c"), "-lm"],
        check=True, capture_output=True, timeout=60,
    )  # fmt: skip
    lib = ctypes.CDLL(str(lib_path))
    fn = lib.arm3_lumped_regressor
    fn.argtypes = [ctypes.POINTER(ctypes.c_double)] * 5
    fn.restype = ctypes.c_int

    def ptr(x: np.ndarray):
        return x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    Y = np.empty((3, 6))
    for q, dq, v, a in _states(17):
        Y.fill(np.nan)
        args = [np.ascontiguousarray(x) for x in (q, dq, v, a)]
        assert fn(*(ptr(x) for x in args), ptr(Y)) == 0
        np.testing.assert_allclose(Y, eq12.lumped_regressor(q, dq, v, a), rtol=0, atol=1e-12)
    assert fn(None, ptr(args[1]), ptr(args[2]), ptr(args[3]), ptr(Y)) == -1


def test_bad_inputs_raise_option_error():
    with pytest.raises(OptionError, match="shape"):
        eq12.mass_matrix(np.zeros(2))
    with pytest.raises(OptionError, match="dq"):
        eq12.coriolis(np.zeros(3), np.zeros((3, 1)))
    with pytest.raises(OptionError, match="m1"):
        eq12.Arm3Params(m1=-1.0)
    with pytest.raises(OptionError, match="g"):
        eq12.Arm3Params(g=float("nan"))
