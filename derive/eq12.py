"""The paper's Eq. 11-12 for its 3-axis arm: as printed, corrected, and in lumped form.

Ozguney & Burkan, "Determination of adaptive control parameter using fuzzy logic controller",
Eq. 11-12 give M(q), C(q, q̇) and G(q) of the arm of ``urdf/arm3.urdf``: joint 1 turns about
the vertical, q2 is the elevation of link 1 above the horizontal and q2 + q3 that of link 2;
both links are slender rods (no inertia about their own axis). Notation: q23 = q2 + q3,
s2 = sin q2, c23 = cos(q2 + q3) and so on.

- ``printed_*``: the entries exactly as printed (with lc written as L/2, as Eq. 12 does).
- ``mass_matrix``, ``coriolis``, ``gravity``: the Lagrangian dynamics derived by hand;
  ``coriolis`` is the Christoffel-symbol factorization (Ṁ − 2C skew-symmetric), the one a
  Slotine-Li regressor needs. ``coriolis_paper_form`` is the paper's own factorization with its
  printing errors corrected: C q̇ is right, but Ṁ − 2C is not skew-symmetric.
- ``lumped_regressor``, ``lumped_params``: M a + C v + G = Y(q, q̇, v, a) P with the six
  lumped parameters P1..P6 (see ``LUMPED_NAMES``).

``PRINTED_ERRATA`` lists the printed entries that are wrong and, for each, which printing
errors it carries; docs/eq12-errata.md explains them. Units: SI (kg, m, s, rad, N m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .arrays import FloatArray
from .errors import OptionError

LUMPED_NAMES: tuple[str, ...] = (
    "P1 = I1",
    "P2 = m1 lc1^2 + I2 + m2 L1^2",
    "P3 = m2 L1 lc2",
    "P4 = m2 lc2^2 + I3",
    "P5 = g (m1 lc1 + m2 L1)",
    "P6 = g m2 lc2",
)
"""The lumped parameters, in the order of ``lumped_params`` and the regressor's columns."""

ERROR_KINDS: dict[str, str] = {
    "m11a": "M11: m2 L1 L2 cos q2 printed for m2 L1^2 cos^2 q2",
    "m11b": "M11: m2 L1 I3 cos q23 cos q2 printed for m2 L1 L2 cos q23 cos q2",
    "m11c": "M11: (m2 (L2/2)^2 + I3) cos q12 printed for (m2 (L2/2)^2 + I3) cos^2 q23",
    "lc2sq": "m2 L1 (L2/2)^2 printed for m2 L1 (L2/2) = m2 L1 lc2",
    "sign": "every entry of C printed with the wrong sign",
    "trig2": "sin q2 cos q23 printed for sin(2 q2 + q3) = sin q2 cos q23 + cos q2 sin q23",
    "trig3": "sin q2 cos q23 printed for cos q2 sin q23",
}
"""The distinct printing errors of Eq. 12, by short tag."""

PRINTED_ERRATA: dict[str, tuple[str, ...]] = {
    "M11": ("m11a", "m11b", "m11c"),
    "M23": ("lc2sq",),
    "M32": ("lc2sq",),
    "C11": ("sign",),
    "C12": ("sign", "lc2sq", "trig2"),
    "C13": ("sign", "lc2sq"),
    "C21": ("sign", "lc2sq", "trig2"),
    "C22": ("sign", "lc2sq"),
    "C23": ("sign", "lc2sq"),
    "C31": ("sign", "lc2sq", "trig3"),
    "C32": ("sign", "lc2sq"),
}
"""Wrong printed entries -> the tags (keys of ``ERROR_KINDS``) of the errors each carries.

Every entry of M, C and G not listed here is printed correctly (for lc = L/2). The C entries
are judged against ``coriolis_paper_form``, the paper's factorization corrected.
"""


@dataclass(frozen=True)
class Arm3Params:
    """Physical parameters of the arm; the defaults are Table 2 (unloaded arm).

    Attributes:
        m1: mass of link 1, kg.
        m2: mass of link 2, kg.
        L1: length of link 1 (shoulder to elbow), m.
        L2: length of link 2, m.
        lc1: distance from the shoulder to link 1's centre of mass, m.
        lc2: distance from the elbow to link 2's centre of mass, m.
        I1: inertia of the base about the vertical axis, kg m^2.
        I2: inertia of link 1 about its centre of mass, normal to the rod, kg m^2.
        I3: inertia of link 2 about its centre of mass, normal to the rod, kg m^2.
        g: gravitational acceleration (along -z), m/s^2.
    """

    m1: float = 5.0
    m2: float = 15.0
    L1: float = 1.0
    L2: float = 1.0
    lc1: float = 0.5
    lc2: float = 0.5
    I1: float = 0.02
    I2: float = 5.0 / 12.0
    I3: float = 15.0 / 12.0
    g: float = 9.81

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise OptionError(f.name, value, "must be a finite number >= 0")

    @classmethod
    def table2(cls) -> Arm3Params:
        """Return Table 2's parameters of the unloaded arm."""
        return cls()


_TABLE2 = Arm3Params.table2()


class _Trig(NamedTuple):
    s2: float
    c2: float
    s3: float
    c3: float
    s23: float
    c23: float
    s223: float  # sin(2 q2 + q3)


def _vec3(x: ArrayLike, name: str) -> FloatArray:
    arr = np.asarray(x, dtype=np.float64)
    if arr.shape != (3,):
        raise OptionError(name, arr.shape, "expected an array of shape (3,), one value per joint")
    return arr


def _trig(q: ArrayLike) -> _Trig:
    _, q2, q3 = _vec3(q, "q")
    return _Trig(
        math.sin(q2), math.cos(q2), math.sin(q3), math.cos(q3),
        math.sin(q2 + q3), math.cos(q2 + q3), math.sin(2.0 * q2 + q3),
    )  # fmt: skip


def _inertial(p: Arm3Params) -> tuple[float, float, float, float]:
    """P1..P4 of ``LUMPED_NAMES``, kg m^2."""
    return (
        p.I1,
        p.m1 * p.lc1**2 + p.I2 + p.m2 * p.L1**2,
        p.m2 * p.L1 * p.lc2,
        p.m2 * p.lc2**2 + p.I3,
    )


# ---------------------------------------------------------------- Eq. 12 as printed


def printed_mass_matrix(q: ArrayLike, p: Arm3Params = _TABLE2) -> FloatArray:
    """M(q) of Eq. 12 exactly as printed (cos q12 read as cos(q1 + q2); lc written L/2).

    Args:
        q: joint angles, rad, shape (3,).
        p: arm parameters.

    Returns:
        The printed inertia matrix, kg m^2 (mixed units where the print is garbled), (3, 3).
    """
    q1, q2, _ = _vec3(q, "q")
    t = _trig(q)
    h1, h2 = p.L1 / 2.0, p.L2 / 2.0
    m11 = (
        p.I1
        + (p.m1 * h1**2 + p.I2) * t.c2**2
        + p.m2 * p.L1 * (p.L2 * t.c2 + p.I3 * t.c23 * t.c2)
        + (p.m2 * h2**2 + p.I3) * math.cos(q1 + q2)
    )
    m22 = (p.m1 * h1**2 + p.I2) + p.m2 * p.L1**2 + p.m2 * p.L1 * p.L2 * t.c3 + (p.m2 * h2**2 + p.I3)
    m23 = p.m2 * p.L1 * h2**2 * t.c3 + p.m2 * h2**2 + p.I3
    m32 = p.m2 * p.L1 * h2**2 * t.c3 + p.m2 * h2**2 + p.I3
    m33 = p.m2 * h2**2 + p.I3
    return np.array([[m11, 0.0, 0.0], [0.0, m22, m23], [0.0, m32, m33]])


def printed_coriolis(q: ArrayLike, dq: ArrayLike, p: Arm3Params = _TABLE2) -> FloatArray:
    """C(q, q̇) of Eq. 12 exactly as printed (lc written L/2).

    Args:
        q: joint angles, rad, shape (3,).
        dq: joint velocities, rad/s, shape (3,).
        p: arm parameters.

    Returns:
        The printed Coriolis matrix, kg m^2/s, (3, 3).
    """
    t = _trig(q)
    d1, d2, d3 = _vec3(dq, "dq")
    h1, h2 = p.L1 / 2.0, p.L2 / 2.0
    a = p.m1 * h1**2 + p.I2
    b = p.m2 * h2**2 + p.I3
    k = p.m2 * p.L1 * h2**2
    c11 = 2.0 * (b * t.s23 * t.c23 * (d2 + d3))
    c12 = 2.0 * (a * t.s2 * t.c2 + p.m2 * p.L1**2 * t.s2 * t.c2 + k * t.s2 * t.c23) * d1
    c13 = (2.0 * k * t.c2 * t.s23) * d1
    c21 = (
        -(a * t.s2 * t.c2 + p.m2 * p.L1**2 * t.s2 * t.c2 + k * t.s2 * t.c23 + b * t.s23 * t.c23)
        * d1
    )
    c22 = (2.0 * k * t.s3) * d3
    c23 = (k * t.s3) * d3
    c31 = -((k * t.s2) + b * t.s23) * t.c23 * d1
    c32 = -(k * t.s3) * d2
    return np.array([[c11, c12, c13], [c21, c22, c23], [c31, c32, 0.0]])


def printed_gravity(q: ArrayLike, p: Arm3Params = _TABLE2) -> FloatArray:
    """G(q) of Eq. 12 as printed (Eq. 11's product with [q1 q2 q3] is not applied).

    Args:
        q: joint angles, rad, shape (3,).
        p: arm parameters.

    Returns:
        The printed gravity torques, N m, shape (3,).
    """
    t = _trig(q)
    g21 = (
        p.g * p.m1 * p.L1 / 2.0 * t.c2 + p.g * p.m2 * p.L1 * t.c2 + p.g * p.m2 * p.L2 / 2.0 * t.c23
    )
    return np.array([0.0, g21, p.g * p.m2 * p.L2 / 2.0 * t.c23])


# ---------------------------------------------------------------- corrected


def mass_matrix(q: ArrayLike, p: Arm3Params = _TABLE2) -> FloatArray:
    """The true inertia matrix M(q), from the kinetic energy.

    M11 = P1 + P2 c2^2 + 2 P3 c2 c23 + P4 c23^2, M22 = P2 + 2 P3 c3 + P4,
    M23 = M32 = P3 c3 + P4, M33 = P4, M12 = M13 = 0 (P1..P4 of ``LUMPED_NAMES``).

    Args:
        q: joint angles, rad, shape (3,).
        p: arm parameters.

    Returns:
        M, kg m^2, symmetric positive definite, (3, 3).
    """
    t = _trig(q)
    P1, P2, P3, P4 = _inertial(p)
    m11 = P1 + P2 * t.c2**2 + 2.0 * P3 * t.c2 * t.c23 + P4 * t.c23**2
    m23 = P3 * t.c3 + P4
    return np.array([[m11, 0.0, 0.0], [0.0, P2 + 2.0 * P3 * t.c3 + P4, m23], [0.0, m23, P4]])


def coriolis(q: ArrayLike, dq: ArrayLike, p: Arm3Params = _TABLE2) -> FloatArray:
    """The Christoffel-symbol Coriolis matrix C(q, q̇): C_kj = Σ_i Γ_ijk q̇_i.

    Ṁ − 2C is skew-symmetric and C(q, x) y = C(q, y) x; it equals Pinocchio's
    ``computeCoriolisMatrix``.

    Args:
        q: joint angles, rad, shape (3,).
        dq: joint velocities, rad/s, shape (3,).
        p: arm parameters.

    Returns:
        C, kg m^2/s, (3, 3).
    """
    t = _trig(q)
    d1, d2, d3 = _vec3(dq, "dq")
    _, P2, P3, P4 = _inertial(p)
    al = -(P2 * t.s2 * t.c2 + P3 * t.s223 + P4 * t.s23 * t.c23)  # ½ ∂M11/∂q2
    be = -(P3 * t.c2 * t.s23 + P4 * t.s23 * t.c23)  # ½ ∂M11/∂q3
    w = P3 * t.s3
    return np.array(
        [
            [al * d2 + be * d3, al * d1, be * d1],
            [-al * d1, -w * d3, -w * (d2 + d3)],
            [-be * d1, w * d2, 0.0],
        ]
    )


def coriolis_paper_form(q: ArrayLike, dq: ArrayLike, p: Arm3Params = _TABLE2) -> FloatArray:
    """The paper's factorization of C(q, q̇) with its printing errors corrected.

    Each entry multiplies the same joint velocity as printed; C q̇ equals the true Coriolis and
    centripetal torques, but Ṁ − 2C is not skew-symmetric, so it is not Christoffel's C.

    Args:
        q: joint angles, rad, shape (3,).
        dq: joint velocities, rad/s, shape (3,).
        p: arm parameters.

    Returns:
        C, kg m^2/s, (3, 3).
    """
    t = _trig(q)
    d1, d2, d3 = _vec3(dq, "dq")
    _, P2, P3, P4 = _inertial(p)
    c11 = -2.0 * P4 * t.s23 * t.c23 * (d2 + d3)
    c12 = -2.0 * (P2 * t.s2 * t.c2 + P3 * t.s223) * d1
    c13 = -2.0 * P3 * t.c2 * t.s23 * d1
    c21 = (P2 * t.s2 * t.c2 + P3 * t.s223 + P4 * t.s23 * t.c23) * d1
    c31 = (P3 * t.c2 * t.s23 + P4 * t.s23 * t.c23) * d1
    w = P3 * t.s3
    return np.array([[c11, c12, c13], [c21, -2.0 * w * d3, -w * d3], [c31, w * d2, 0.0]])


def gravity(q: ArrayLike, p: Arm3Params = _TABLE2) -> FloatArray:
    """The true gravity torques G(q) = ∂V/∂q (Eq. 12's G is right).

    Args:
        q: joint angles, rad, shape (3,).
        p: arm parameters.

    Returns:
        G, N m, shape (3,).
    """
    t = _trig(q)
    g3 = p.g * p.m2 * p.lc2 * t.c23
    return np.array([0.0, p.g * (p.m1 * p.lc1 + p.m2 * p.L1) * t.c2 + g3, g3])


# ---------------------------------------------------------------- lumped form


def lumped_params(p: Arm3Params = _TABLE2) -> FloatArray:
    """The six lumped parameters P1..P6 of ``LUMPED_NAMES``.

    Args:
        p: arm parameters.

    Returns:
        [P1, P2, P3, P4] in kg m^2, [P5, P6] in N m, shape (6,).
    """
    g_terms = (p.g * (p.m1 * p.lc1 + p.m2 * p.L1), p.g * p.m2 * p.lc2)
    return np.array(_inertial(p) + g_terms)


def lumped_regressor(q: ArrayLike, dq: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
    """The Slotine-Li regressor Y with Y @ lumped_params(p) = M a + C(q, q̇) v + G.

    C is the Christoffel ``coriolis``; v and a are the reference velocity and acceleration
    (v = q̇, a = q̈ gives inverse dynamics).

    Args:
        q: joint angles, rad, shape (3,).
        dq: joint velocities, rad/s, shape (3,).
        v: reference velocities, rad/s, shape (3,).
        a: reference accelerations, rad/s^2, shape (3,).

    Returns:
        Y, shape (3, 6): columns 1-4 in rad/s^2 (times kg m^2), columns 5-6 dimensionless.
    """
    t = _trig(q)
    d1, d2, d3 = _vec3(dq, "dq")
    v1, v2, v3 = _vec3(v, "v")
    a1, a2, a3 = _vec3(a, "a")
    s2c2, s23c23 = t.s2 * t.c2, t.s23 * t.c23
    x12 = d2 * v1 + d1 * v2  # pairs with ½ ∂M11/∂q2
    x13 = d3 * v1 + d1 * v3  # pairs with ½ ∂M11/∂q3
    w11 = d1 * v1
    Y = np.zeros((3, 6))
    Y[0, 0] = a1
    Y[0, 1] = t.c2**2 * a1 - s2c2 * x12
    Y[1, 1] = a2 + s2c2 * w11
    Y[0, 2] = 2.0 * t.c2 * t.c23 * a1 - t.s223 * x12 - t.c2 * t.s23 * x13
    Y[1, 2] = t.c3 * (2.0 * a2 + a3) + t.s223 * w11 - t.s3 * (d3 * v2 + (d2 + d3) * v3)
    Y[2, 2] = t.c3 * a2 + t.c2 * t.s23 * w11 + t.s3 * d2 * v2
    Y[0, 3] = t.c23**2 * a1 - s23c23 * (x12 + x13)
    Y[1, 3] = Y[2, 3] = a2 + a3 + s23c23 * w11
    Y[1, 4] = t.c2
    Y[1, 5] = Y[2, 5] = t.c23
    return Y
