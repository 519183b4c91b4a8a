"""Spatial-vector algebra on CasADi SX, in body coordinates.

A motion vector is a pair (ω, v) and a force a pair (n, f), each a (3, 1) SX column
(Featherstone's order: angular first). Working on 3-vectors instead of 6x6 matrices keeps
the expression graph small; SX folds the structural zeros of a URDF's constants away.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

Pair = tuple[ca.SX, ca.SX]


def cross3(a: ca.SX, b: ca.SX) -> ca.SX:
    """Cross product a × b of (3, 1) columns; b may be (3, k), crossed column by column."""
    return ca.vertcat(a[1, 0] * b[2, :] - a[2, 0] * b[1, :],
                      a[2, 0] * b[0, :] - a[0, 0] * b[2, :],
                      a[0, 0] * b[1, :] - a[1, 0] * b[0, :])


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


def scale(m: Pair, s: ca.SX) -> Pair:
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
    mass, h = pi[0], pi[1:4]
    i_o = ca.vertcat(ca.horzcat(pi[4], pi[5], pi[7]),
                     ca.horzcat(pi[5], pi[6], pi[8]),
                     ca.horzcat(pi[7], pi[8], pi[9]))
    w, _v = V
    wr, vr = Vr
    alpha, acc = Ar
    a_t = acc + cross3(w, vr)
    # ½ [ω × I ω_r + ω_r × I ω] is the polarization of ω × I ω: with the symmetric
    # S = ½ (ω ω_rᵀ + ω_r ωᵀ), it is (I S)_zy − (I S)_yz, (I S)_xz − (I S)_zx, (I S)_yx − (I S)_xy.
    S = ca.SX(3, 3)
    for i in range(3):
        for j in range(i, 3):
            S[i, j] = S[j, i] = (w[i] * wr[i] if i == j
                                 else 0.5 * (w[i] * wr[j] + w[j] * wr[i]))
    IS = i_o @ S
    polar = ca.vertcat(IS[2, 1] - IS[1, 2], IS[0, 2] - IS[2, 0], IS[1, 0] - IS[0, 1])
    n = i_o @ (alpha + 0.5 * cross3(w, wr)) + polar + cross3(h, a_t)
    f = mass * a_t + cross3(alpha, h) + cross3(w, cross3(wr, h))
    return n, f


def joint_transform(placement: np.ndarray, axis: np.ndarray, joint_type: str,
                    q: ca.SX) -> tuple[ca.SX, ca.SX]:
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


def _rotation(k: np.ndarray, q: ca.SX) -> ca.SX:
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


def _clean(a: np.ndarray, tol: float = 1e-15) -> np.ndarray:
    """Round URDF numbers within ``tol`` of 0 or ±1 to exact values, so SX folds them."""
    a = np.array(a, dtype=float)
    for target in (0.0, 1.0, -1.0):
        a[np.abs(a - target) < tol] = target
    return a


def motion_axis(axis: np.ndarray, joint_type: str) -> Pair:
    """Joint motion subspace S (a unit motion vector) in the body frame."""
    k = ca.SX(_clean(axis))
    zero = ca.SX.zeros(3, 1)
    return (zero, k) if joint_type == "prismatic" else (k, zero)
