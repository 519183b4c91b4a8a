"""Spatial-vector algebra on CasADi SX, in body coordinates.

A motion vector is a pair (ω, v) and a force a pair (n, f), each a (3, 1) SX column
(Featherstone's order: angular first). Working on 3-vectors instead of 6x6 matrices keeps
the expression graph small; SX folds the structural zeros of a URDF's constants away.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

from .arrays import FloatArray

Pair = tuple[ca.SX, ca.SX]
Pose = tuple[ca.SX, ca.SX]
"""A body's pose (R, p) in its parent's frame: rotation (3, 3) and position (3, 1)."""
N_BODY_PARAMS = 10
"""Standard parameters per body: [m, m c (3), Ixx, Ixy, Iyy, Ixz, Iyz, Izz]."""
Inertia = tuple[ca.SX, ca.SX, ca.SX]
"""A spatial inertia (or an inertia-like symmetric map) about a frame's origin, as
(m, h, I_o): mass, first moment m c (3, 1) and rotational inertia (3, 3) about the origin."""


def cross3(a: ca.SX, b: ca.SX) -> ca.SX:
    """Cross product a × b of (3, 1) columns; b may be (3, k), crossed column by column.

    CasADi's own ``cross`` builds the same expressions, (a_1 b_2 − a_2 b_1, ...), in C++:
    twelve times faster than indexing from Python, which was half of a Panda derive's
    symbolic time (docs/performance.md, "Derive time")."""
    k = b.size2()
    return ca.cross(a if k == 1 else ca.repmat(a, 1, k), b, 1)


def motion_to_child(R: ca.SX, p: ca.SX, m: Pair) -> Pair:
    """Motion vector from parent to child coordinates; the child's pose is (R, p)."""
    w, v = m
    return R.T @ w, R.T @ (v + cross3(w, p))


def force_to_parent(R: ca.SX, p: ca.SX, f: Pair) -> Pair:
    """Force vector from child to parent coordinates; the child's pose is (R, p)."""
    n, fl = f
    f_parent = R @ fl
    return R @ n + cross3(p, f_parent), f_parent


def cross_motion(a: Pair, b: Pair) -> Pair:
    """a × b for motion vectors."""
    return cross3(a[0], b[0]), cross3(a[0], b[1]) + cross3(a[1], b[0])


def add(*terms: Pair) -> Pair:
    """Sum of spatial vectors."""
    return sum((t[0] for t in terms[1:]), terms[0][0]), sum((t[1] for t in terms[1:]), terms[0][1])


def scale(m: Pair, s: ca.SX | float) -> Pair:
    """A spatial vector times a scalar."""
    return m[0] * s, m[1] * s


def body_force(pi: ca.SX, V: Pair, Vr: Pair, Ar: Pair) -> Pair:
    """Slotine–Li body force f = I A^r + B(I, V) V^r with the Christoffel-consistent B.

    B(I, V) V^r = ½ [V ×* (I V^r) + V^r ×* (I V) + I (V × V^r)]. Expanded per parameter
    (with the Jacobi identity) this is, for V = (ω, v), V^r = (ω_r, v_r), A^r = (α, a) and
    ã = a + ω × v_r:
        n = I_o (α + ½ ω × ω_r) + ½ [ω × I_o ω_r + ω_r × I_o ω] + h × ã,
        f = m ã + α × h + ω × (ω_r × h).
    The expanded form spares the terms that cancel (v × v_r + v_r × v, ...), which CasADi
    would otherwise keep. With V^r = V it is the usual I A + V ×* I V.
    """
    mass, h, i_o = inertia(pi)
    w, _v = V
    wr, vr = Vr
    alpha, acc = Ar
    a_t = acc + cross3(w, vr)
    # ½ [ω × I ω_r + ω_r × I ω] is the polarization of ω × I ω: with the symmetric
    # S = ½ (ω ω_rᵀ + ω_r ωᵀ), it is (I S)_zy − (I S)_yz, (I S)_xz − (I S)_zx, (I S)_yx − (I S)_xy.
    S = ca.SX(3, 3)
    for i in range(3):
        for j in range(i, 3):
            S[i, j] = S[j, i] = w[i] * wr[i] if i == j else 0.5 * (w[i] * wr[j] + w[j] * wr[i])
    IS = i_o @ S
    polar = ca.vertcat(IS[2, 1] - IS[1, 2], IS[0, 2] - IS[2, 0], IS[1, 0] - IS[0, 1])
    n = i_o @ (alpha + 0.5 * cross3(w, wr)) + polar + cross3(h, a_t)
    f = mass * a_t + cross3(alpha, h) + cross3(w, cross3(wr, h))
    return n, f


def cross_force(m: Pair, f: Pair) -> Pair:
    """m ×* f: a motion vector crossed with a force vector."""
    (w, v), (n, fl) = m, f
    return cross3(w, n) + cross3(v, fl), cross3(w, fl)


def dot(f: Pair, m: Pair) -> ca.SX:
    """The scalar f · m of a force and a motion vector (power)."""
    return ca.dot(f[0], m[0]) + ca.dot(f[1], m[1])


def inertia(pi: ca.SX) -> Inertia:
    """The spatial inertia of a body's 10 parameters [m, m c, Ixx Ixy Iyy Ixz Iyz Izz]."""
    i_o = ca.vertcat(
        ca.horzcat(pi[4], pi[5], pi[7]),
        ca.horzcat(pi[5], pi[6], pi[8]),
        ca.horzcat(pi[7], pi[8], pi[9]),
    )
    return pi[0], pi[1:4], i_o


def inertia_add(a: Inertia, b: Inertia) -> Inertia:
    """Sum of two inertias in the same frame."""
    return a[0] + b[0], a[1] + b[1], a[2] + b[2]


def inertia_times(inert: Inertia, m: Pair) -> Pair:
    """The force I m = (I_o ω + h × v, m v + ω × h) of a motion m = (ω, v)."""
    mass, h, i_o = inert
    w, v = m
    return i_o @ w + cross3(h, v), mass * v + cross3(w, h)


def inertia_rate(inert: Inertia, V: Pair) -> Inertia:
    """D = (V ×*) I − I (V ×), the rate of change of I carried with velocity V = (ω, v).

    D is inertia-like with zero mass: first moment ω × h + m v and rotational part
    [ω]× I_o − I_o [ω]× − ([v]× [h]× + [h]× [v]×), so it moves between frames as an
    inertia does (:func:`inertia_to_parent`).
    """
    mass, h, i_o = inert
    w, v = V
    wi = _skew(w) @ i_o  # [ω]× I_o − I_o [ω]× = wi + wiᵀ, I_o symmetric
    rot = _symmetric(
        lambda i, j: (
            wi[i, j] + wi[j, i] - v[i] * h[j] - h[i] * v[j] + (2 * ca.dot(v, h) if i == j else 0)
        )
    )
    return ca.SX(0), cross3(w, h) + mass * v, rot


def inertia_to_parent(R: ca.SX, p: ca.SX, inert: Inertia) -> Inertia:
    """An inertia from child to parent coordinates (Xᵀ I X); the child's pose is (R, p).

    About the parent's origin: h' = R h + m p and
    I' = R I_o Rᵀ − [p]× [R h]× − [R h]× [p]× − m [p]×², only the upper triangle computed.
    """
    mass, h, i_o = inert
    ri = R @ i_o
    hr = R @ h
    massless = isinstance(mass, ca.SX) and mass.is_zero()

    def entry(i: int, j: int) -> ca.SX:
        e = ca.dot(ri[i, :].T, R[j, :].T) - p[i] * hr[j] - hr[i] * p[j]
        if i == j:
            e += 2 * ca.dot(p, hr)
        if not massless:
            e += mass * ((ca.dot(p, p) if i == j else 0) - p[i] * p[j])
        return e

    return mass, hr if massless else hr + mass * p, _symmetric(entry)


def _symmetric(entry: Callable[[int, int], ca.SX]) -> ca.SX:
    """The symmetric 3×3 SX with entries entry(i, j), each computed once (i ≤ j)."""
    out = ca.SX(3, 3)
    for i in range(3):
        for j in range(i, 3):
            out[i, j] = out[j, i] = entry(i, j)
    return out


def _skew(w: ca.SX) -> ca.SX:
    """[w]×, the cross-product matrix of a (3, 1) column."""
    return ca.vertcat(
        ca.horzcat(0, -w[2], w[1]), ca.horzcat(w[2], 0, -w[0]), ca.horzcat(-w[1], w[0], 0)
    )


def joint_transform(
    placement: FloatArray, axis: FloatArray, joint_type: str, q: ca.SX
) -> tuple[ca.SX, ca.SX]:
    """Pose (R, p) of a body in its parent's frame, for joint value q.

    Args:
        placement: (4, 4) pose of the joint frame in the parent body frame at q = 0.
        axis: (3,) unit axis in the joint frame.
        joint_type: ``revolute``, ``continuous`` or ``prismatic``.
        q: the joint's SX symbol (rad or m).
    """
    R0 = ca.SX(_clean(placement[:3, :3]))
    p0 = ca.SX(_clean(placement[:3, 3]))
    k = _clean(axis)
    if joint_type == "prismatic":
        return R0, p0 + R0 @ ca.SX(k) * q
    return R0 @ _rotation(k, q), p0


def _rotation(k: FloatArray, q: ca.SX) -> ca.SX:
    """Rotation about unit axis k, R = c I + s [k]x + (1 - c) k kᵀ.

    Entries are assembled term by term so that an axis-aligned k gives exactly c, ±s, 0
    and 1 (no ``1 - (1 - c)`` for the compiler to keep).
    """
    c, s = ca.cos(q), ca.sin(q)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    R = ca.SX(3, 3)
    for i in range(3):
        for j in range(3):
            kk = k[i] * k[j]
            diag = 1.0 if i == j else 0.0
            if kk == 1.0 and diag == 1.0:
                entry = ca.SX(1.0)  # the axis itself: c + (1 - c) = 1
            else:
                entry = (c * diag if diag else 0.0) + K[i, j] * s + (kk * (1 - c) if kk else 0.0)
            R[i, j] = entry
    return R


def _clean(a: FloatArray, tol: float = 1e-15) -> FloatArray:
    """Round URDF numbers within ``tol`` of 0 or ±1 to exact values, so SX folds them."""
    a = np.array(a, dtype=float)
    for target in (0.0, 1.0, -1.0):
        a[np.abs(a - target) < tol] = target
    return a


def motion_axis(axis: FloatArray, joint_type: str) -> Pair:
    """Joint motion subspace S (a unit motion vector) in the body frame."""
    k = ca.SX(_clean(axis))
    zero = ca.SX.zeros(3, 1)
    return (zero, k) if joint_type == "prismatic" else (k, zero)
