"""Symbolic Slotine–Li regressor Y(q, q̇, v, a) and M, C, G, built recursively on CasADi SX.

Y θ = M(q) a + C(q, q̇) v + G(q) with the Christoffel-consistent C. The construction is the
recursive one of Niemeyer & Slotine (1991) in body coordinates: a forward pass of body
velocities V, reference velocities V^r and reference accelerations A^r = J a + J̇ v, then a
backward projection of each body's force regressor ∂f_i/∂π_i onto its ancestors' joint axes,
so the expression grows like n² (not exponentially, as an expanded Lagrangian would).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .spatial import (
    add,
    body_force,
    cross_motion,
    force_to_parent,
    joint_transform,
    motion_axis,
    motion_to_child,
    scale,
)
from .tree import KinematicTree

N_BODY_PARAMS = 10


@dataclass(frozen=True)
class SymbolicModel:
    """The symbolic dynamics of one robot, each quantity paired with a named Function.

    Attributes:
        tree: the kinematic tree it was built from.
        regressor: ``regressor(q, dq, v, a) -> Y``, Y of shape (n, p).
        mass_matrix: ``mass_matrix(q, theta) -> M`` (n, n).
        coriolis: ``coriolis(q, dq, theta) -> C`` (n, n), Christoffel-consistent.
        gravity: ``gravity(q, theta) -> G`` (n,).
        torque: ``torque(q, dq, v, a, theta) -> tau`` = Y θ (n,).
        velocity_product: ``velocity_product(q, dq, v, theta) -> Cv`` = C(q, q̇) v (n,).
    """

    tree: KinematicTree
    regressor: ca.Function
    mass_matrix: ca.Function
    coriolis: ca.Function
    gravity: ca.Function
    torque: ca.Function
    velocity_product: ca.Function

    @property
    def nq(self) -> int:
        """Number of joints n."""
        return self.tree.nq

    @property
    def np(self) -> int:
        """Number of parameters p."""
        return int(self.regressor.size2_out(0))


def _forward(tree: KinematicTree, q: ca.SX, dq: ca.SX, v: ca.SX, a: ca.SX,
             with_gravity: bool = True):
    """Forward pass: poses (R, p) and V, V^r, A^r of every body, body coordinates."""
    zero = ca.SX.zeros(3, 1)
    gravity = (zero, ca.SX(-tree.gravity) if with_gravity else zero)
    poses, V, Vr, Ar = [], [], [], []
    for i, body in enumerate(tree.bodies):
        R, p = joint_transform(body.placement, body.axis, body.joint_type, q[i])
        S = motion_axis(body.axis, body.joint_type)
        if body.parent < 0:
            Vp, Vrp, Arp = (zero, zero), (zero, zero), gravity
        else:
            Vp, Vrp, Arp = V[body.parent], Vr[body.parent], Ar[body.parent]
        Vi = add(motion_to_child(R, p, Vp), scale(S, dq[i]))
        Vri = add(motion_to_child(R, p, Vrp), scale(S, v[i]))
        Ari = add(motion_to_child(R, p, Arp), scale(S, a[i]), cross_motion(Vri, scale(S, dq[i])))
        poses.append((R, p))
        V.append(Vi)
        Vr.append(Vri)
        Ar.append(Ari)
    return poses, V, Vr, Ar


def _axis(tree: KinematicTree, j: int):
    return motion_axis(tree.bodies[j].axis, tree.bodies[j].joint_type)


def regressor_expression(tree: KinematicTree, q: ca.SX, dq: ca.SX, v: ca.SX,
                         a: ca.SX) -> ca.SX:
    """Y(q, q̇, v, a) as an SX matrix of shape (n, 10 n).

    Args:
        tree: the robot.
        q, dq, v, a: (n, 1) SX columns: positions (rad or m), velocities, reference
            velocities and reference accelerations.
    """
    n = tree.nq
    poses, V, Vr, Ar = _forward(tree, q, dq, v, a)
    Y = ca.SX.zeros(n, N_BODY_PARAMS * n)
    pi = ca.SX.sym("pi", N_BODY_PARAMS)
    for i in range(n):
        n_i, f_i = body_force(pi, V[i], Vr[i], Ar[i])
        K = ca.jacobian(ca.vertcat(n_i, f_i), pi)  # (6, 10), exact: f is linear in π
        force = (K[0:3, :], K[3:6, :])
        j = i
        while j >= 0:
            Sj = _axis(tree, j)
            cols = slice(N_BODY_PARAMS * i, N_BODY_PARAMS * (i + 1))
            Y[j, cols] = Sj[0].T @ force[0] + Sj[1].T @ force[1]
            force = force_to_parent(*poses[j], force)
            j = tree.bodies[j].parent
    return Y


def torque_expression(tree: KinematicTree, q: ca.SX, dq: ca.SX, v: ca.SX, a: ca.SX,
                      theta: ca.SX, with_gravity: bool = True) -> ca.SX:
    """τ = Y θ as an (n, 1) SX column, by the O(n) recursion (not by forming Y).

    Args:
        theta: (10 n, 1) SX parameters, body after body.
        with_gravity: False drops G, giving M a + C v.
    """
    n = tree.nq
    poses, V, Vr, Ar = _forward(tree, q, dq, v, a, with_gravity)
    forces = [body_force(theta[N_BODY_PARAMS * i:N_BODY_PARAMS * (i + 1)], V[i], Vr[i], Ar[i])
              for i in range(n)]
    tau = ca.SX.zeros(n, 1)
    for i in reversed(range(n)):
        S = _axis(tree, i)
        tau[i] = S[0].T @ forces[i][0] + S[1].T @ forces[i][1]
        parent = tree.bodies[i].parent
        if parent >= 0:
            forces[parent] = add(forces[parent], force_to_parent(*poses[i], forces[i]))
    return tau


def build_model(tree: KinematicTree) -> SymbolicModel:
    """Build the regressor and M, C, G as named CasADi Functions.

    Args:
        tree: the robot, from :func:`derive.tree.load_tree`.
    """
    n = tree.nq
    q, dq, v, a = (ca.SX.sym(s, n) for s in ("q", "dq", "v", "a"))
    theta = ca.SX.sym("theta", N_BODY_PARAMS * n)
    Y = regressor_expression(tree, q, dq, v, a)
    tau = torque_expression(tree, q, dq, v, a, theta)
    M = ca.jacobian(tau, a)
    C = ca.jacobian(tau, v)
    G = ca.substitute(ca.substitute(tau, v, ca.SX.zeros(n)), a, ca.SX.zeros(n))
    G = ca.substitute(G, dq, ca.SX.zeros(n))
    return SymbolicModel(
        tree=tree,
        regressor=ca.Function("regressor", [q, dq, v, a], [Y],
                              ["q", "dq", "v", "a"], ["Y"]),
        mass_matrix=ca.Function("mass_matrix", [q, theta], [ca.densify(M)],
                                ["q", "theta"], ["M"]),
        coriolis=ca.Function("coriolis", [q, dq, theta], [ca.densify(C)],
                             ["q", "dq", "theta"], ["C"]),
        gravity=ca.Function("gravity", [q, theta], [ca.densify(G)], ["q", "theta"], ["G"]),
        torque=ca.Function("torque", [q, dq, v, a, theta], [tau],
                           ["q", "dq", "v", "a", "theta"], ["tau"]),
        velocity_product=ca.Function(
            "velocity_product", [q, dq, v, theta],
            [torque_expression(tree, q, dq, v, ca.SX.zeros(n), theta, with_gravity=False)],
            ["q", "dq", "v", "theta"], ["Cv"]),
    )

