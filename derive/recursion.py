"""The recursive Slotine–Li construction on CasADi SX: the forward pass of body velocities,
reference velocities and reference accelerations, the regressor and the torque recursion,
and the joint-space friction columns (:mod:`derive.regressor` assembles the model).

The construction is the recursive one of Niemeyer & Slotine (1991) in body coordinates: a
forward pass of V, V^r and A^r = J a + J̇ v, then a backward projection of each body's force
regressor ∂f_i/∂π_i onto its ancestors' joint axes, so the expression grows like n² (not
exponentially, as an expanded Lagrangian would).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .arrays import FloatArray
from .floating import FREE_FLYER
from .joints import body_axes, body_pose, joint_motion
from .spatial import (
    N_BODY_PARAMS,
    Pair,
    Pose,
    add,
    body_force,
    cross_motion,
    force_to_parent,
    motion_to_child,
    scale,
)
from .tree import KinematicTree


def forward_pass(
    tree: KinematicTree, q: ca.SX, dq: ca.SX, v: ca.SX, a: ca.SX, with_gravity: bool = True
) -> tuple[list[Pose], list[Pair], list[Pair], list[Pair]]:
    """Forward pass: poses (R, p) and V, V^r, A^r of every body, body coordinates.

    A^r_i = X_i A^r_λ + S_i a_i + V^r_i × S_i q̇_i (= J a + J̇ v in body coordinates). For the
    free-flyer the last term is 0: its S is constant in its frame and the world is still.
    """
    zero = ca.SX.zeros(3, 1)
    gravity = (zero, ca.SX(-tree.gravity) if with_gravity else zero)
    poses: list[Pose] = []
    V: list[Pair] = []
    Vr: list[Pair] = []
    Ar: list[Pair] = []
    for i, body in enumerate(tree.bodies):
        R, p = body_pose(tree, i, q)
        axes, k = body_axes(tree, i), tree.v_index(i)
        if body.parent < 0:
            Vp, Vrp, Arp = (zero, zero), (zero, zero), gravity
        else:
            Vp, Vrp, Arp = V[body.parent], Vr[body.parent], Ar[body.parent]
        Vi = add(motion_to_child(R, p, Vp), joint_motion(axes, dq, k))
        Vri = add(motion_to_child(R, p, Vrp), joint_motion(axes, v, k))
        Ari = add(motion_to_child(R, p, Arp), joint_motion(axes, a, k))
        if body.joint_type != FREE_FLYER:
            Ari = add(Ari, cross_motion(Vri, scale(axes[0], dq[k])))
        poses.append((R, p))
        V.append(Vi)
        Vr.append(Vri)
        Ar.append(Ari)
    return poses, V, Vr, Ar


def regressor_expression(tree: KinematicTree, q: ca.SX, dq: ca.SX, v: ca.SX, a: ca.SX) -> ca.SX:
    """Y(q, q̇, v, a) as an SX matrix of shape (nv, 10 n) for n bodies.

    Args:
        tree: the robot.
        q: (nq, 1) SX configuration (rad or m; the free-flyer's 7 coordinates first).
        dq, v, a: (nv, 1) SX velocities, reference velocities and reference accelerations.
    """
    nb = len(tree.bodies)
    poses, V, Vr, Ar = forward_pass(tree, q, dq, v, a)
    Y = ca.SX.zeros(tree.nv, N_BODY_PARAMS * nb)
    pi = ca.SX.sym("pi", N_BODY_PARAMS)
    for i in range(nb):
        n_i, f_i = body_force(pi, V[i], Vr[i], Ar[i])
        K = ca.jacobian(ca.vertcat(n_i, f_i), pi)  # (6, 10), exact: f is linear in π
        force = (K[0:3, :], K[3:6, :])
        j = i
        cols = slice(N_BODY_PARAMS * i, N_BODY_PARAMS * (i + 1))
        while j >= 0:
            for c, Sj in enumerate(body_axes(tree, j)):
                Y[tree.v_index(j) + c, cols] = Sj[0].T @ force[0] + Sj[1].T @ force[1]
            force = force_to_parent(*poses[j], force)
            j = tree.bodies[j].parent
    return Y


def torque_expression(
    tree: KinematicTree,
    q: ca.SX,
    dq: ca.SX,
    v: ca.SX,
    a: ca.SX,
    theta: ca.SX,
    with_gravity: bool = True,
) -> ca.SX:
    """τ = Y θ as an (nv, 1) SX column, by the O(n) recursion (not by forming Y).

    Args:
        theta: (10 n, 1) SX parameters, body after body.
        with_gravity: False drops G, giving M a + C v.
    """
    nb = len(tree.bodies)
    poses, V, Vr, Ar = forward_pass(tree, q, dq, v, a, with_gravity)
    forces = [
        body_force(theta[N_BODY_PARAMS * i : N_BODY_PARAMS * (i + 1)], V[i], Vr[i], Ar[i])
        for i in range(nb)
    ]
    tau = ca.SX.zeros(tree.nv, 1)
    for i in reversed(range(nb)):
        for c, S in enumerate(body_axes(tree, i)):
            tau[tree.v_index(i) + c] = S[0].T @ forces[i][0] + S[1].T @ forces[i][1]
        parent = tree.bodies[i].parent
        if parent >= 0:
            forces[parent] = add(forces[parent], force_to_parent(*poses[i], forces[i]))
    return tau


def friction_columns(
    dq: ca.SX,
    kinds: tuple[str, ...],
    width: float,
    rows: list[int] | None = None,
    a: ca.SX | None = None,
) -> ca.SX:
    """(nv, len(kinds) m) joint-space regressor: per joint, one column per kind, joint-major.

    ``viscous`` q̇_i, ``coulomb`` tanh(q̇_i / width) (sign if width is 0), ``armature`` a_i
    (the reference acceleration: I_a,i a_i, so M gains I_a on its diagonal).

    Args:
        rows: the m velocity coordinates that have these columns (default: all); the
            free-flyer base's six have none.
        a: (nv,) the acceleration argument (needed for ``armature``).
    """
    rows = list(range(dq.size1())) if rows is None else rows
    F = ca.SX.zeros(dq.size1(), len(kinds) * len(rows))
    for m, i in enumerate(rows):
        for k, kind in enumerate(kinds):
            if kind == "armature":
                if a is None:
                    raise ValueError("armature columns need the acceleration argument a")
                F[i, len(kinds) * m + k] = a[i]
            else:
                F[i, len(kinds) * m + k] = (
                    dq[i]
                    if kind == "viscous"
                    else (ca.tanh(dq[i] / width) if width > 0 else ca.sign(dq[i]))
                )
    return F


COLUMN_NAMES = {"viscous": "fv", "coulomb": "fc", "armature": "Ia"}
"""Parameter name suffix of each joint-space column kind (``JOINT.fv`` etc.)."""


def urdf_friction(tree: KinematicTree, kinds: tuple[str, ...]) -> FloatArray:
    """Friction parameters from the URDF's ``<dynamics damping friction>`` (0 if absent);
    armature 0 (URDF has no element for it).

    With coupled mimic joints each independent joint's values include its followers',
    reflected through q̇_f = m q̇_l: damping m² d_f, Coulomb |m| f_f (exact for the sign;
    for tanh(q̇ / W) the follower's width is W / |m|), docs/derive.md, "Mimic joints".
    """
    cp = tree.coupling
    if cp is None:
        return np.array(
            [
                0.0
                if k == "armature"
                else tree.bodies[i].damping
                if k == "viscous"
                else tree.bodies[i].friction
                for i in tree.joint_bodies
                for k in kinds
            ],
            dtype=float,
        )
    out: list[float] = []
    for c, i in enumerate(cp.independent):
        shared = [(1.0, tree.bodies[i])] + [
            (f.multiplier, tree.bodies[f.body]) for f in cp.followers if cp.G[f.body, c] != 0.0
        ]
        for k in kinds:
            out.append(
                0.0
                if k == "armature"
                else sum(m * m * b.damping for m, b in shared)
                if k == "viscous"
                else sum(abs(m) * b.friction for m, b in shared)
            )
    return np.array(out, dtype=float)
