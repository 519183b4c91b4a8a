"""Forward dynamics q̈ = M⁻¹ (τ − C q̇ − G − F θ_f) and its exact derivatives, on CasADi SX.

Two forms of q̈ are built (docs/performance.md, "Forward dynamics", says which one the C uses
and why):

- ``ltl``: M (from the recursion, as ``NAME_mass_matrix``) factored as M = Lᵀ D L with L
  unit lower triangular in the tree's own sparsity (Featherstone's LTDL: eliminating from the
  leaves towards the root makes no fill-in, L[k, i] ≠ 0 only for i an ancestor of k), then
  two sparse triangular solves. No symbolic inverse, no dense solve.
- ``aba``: the articulated-body algorithm (Featherstone) with 6×6 SX inertias.

The derivatives follow Pinocchio's route: with a = q̈ and v = q̇,
∂q̈/∂x = −M⁻¹ ∂τ/∂x (x = q, q̇; ∂τ/∂q̇ here is the sum of armdyn's ∂τ/∂q̇ and ∂τ/∂v) and
∂q̈/∂τ = M⁻¹, every solve reusing the same factorization.
"""

from __future__ import annotations

from typing import Literal, Protocol

import casadi as ca

from .cemit import canonicalize
from .options import check_choice
from .spatial import (
    N_BODY_PARAMS,
    inertia,
    joint_transform,
    motion_axis,
)
from .tree import KinematicTree

FDMethod = Literal["ltl", "aba"]
FD_METHODS: tuple[FDMethod, ...] = ("ltl", "aba")
Factor = tuple[dict[tuple[int, int], ca.SX], list[ca.SX]]
"""(L, D) of M = Lᵀ D L: L[(k, i)] for i an ancestor of k, D the pivots."""


class TreeSparsity(Protocol):
    """What M's sparse factorization reads: a :class:`derive.tree.KinematicTree`, or the
    :class:`derive.mimic.Coupling` of coupled mimic joints (M_r's elimination tree)."""

    @property
    def nv(self) -> int: ...

    @property
    def dof_parents(self) -> list[int]: ...


def check_fd_method(value: object) -> FDMethod:
    """``value`` if it is an :data:`FDMethod`.

    Raises:
        OptionError: naming ``fd_method``, the value and the choices.
    """
    return check_choice(value, FD_METHODS, "fd_method")


def _ancestors(tree: TreeSparsity, k: int) -> list[int]:
    """Ancestors of velocity coordinate k in M's sparsity (``tree.dof_parents``), nearest
    first."""
    parents = tree.dof_parents
    out, i = [], parents[k]
    while i >= 0:
        out.append(i)
        i = parents[i]
    return out


def ltdl_factor(tree: TreeSparsity, M: ca.SX) -> Factor:
    """M = Lᵀ D L by eliminating from the leaves (Featherstone 2005, "LTDL"); no fill-in.

    Args:
        tree: the robot; bodies are numbered so that a parent precedes its children. Only
            its ``nv`` and ``dof_parents`` are read, so a :class:`derive.mimic.Coupling`
            (M_r's elimination tree, ``--mimic couple``) serves as well.
        M: (n, n) SX mass matrix (symmetric, positive definite).
    """
    n = tree.nv
    H = {(i, j): M[i, j] for i in range(n) for j in [i, *_ancestors(tree, i)]}
    for k in reversed(range(n)):
        anc = _ancestors(tree, k)
        for i in anc:
            ratio = H[(k, i)] / H[(k, k)]
            for j in [i, *_ancestors(tree, i)]:
                H[(i, j)] = H[(i, j)] - ratio * H[(k, j)]
            H[(k, i)] = ratio
    L = {(k, i): H[(k, i)] for k in range(n) for i in _ancestors(tree, k)}
    return L, [H[(k, k)] for k in range(n)]


def ltdl_solve(tree: TreeSparsity, factor: Factor, B: ca.SX) -> ca.SX:
    """X = M⁻¹ B for the factor of :func:`ltdl_factor`; B is (n, k), solved column by column."""
    L, D = factor
    n = tree.nv
    cols = []
    for c in range(B.size2()):
        y = [B[i, c] for i in range(n)]
        for k in reversed(range(n)):  # Lᵀ y = b: row i of Lᵀ holds L[k, i], k below i
            for i in _ancestors(tree, k):
                y[i] = y[i] - L[(k, i)] * y[k]
        x = [y[k] / D[k] for k in range(n)]
        for k in range(n):  # L x = z, ancestors first
            for i in _ancestors(tree, k):
                x[k] = x[k] - L[(k, i)] * x[i]
        cols.append(ca.vertcat(*x))
    return ca.horzcat(*cols)


NOT_PD_STATUS = -3
"""What the generated ``NAME_forward_dynamics`` returns when a pivot of M = Lᵀ D L is not
> 0: M(q; θ) is not positive definite (θ not physically consistent, or a massless subtree),
so there is no q̈ (ddq untouched)."""


def ltdl_solve_function(tree: TreeSparsity) -> ca.Function:
    """``solve(M, b) -> (x, D)``: x = M⁻¹ b for a numeric M given row-major as n² values, and
    the pivots D (n) of M = Lᵀ D L (all > 0 exactly when M is positive definite).

    Only M's entries of ancestor pairs are read (the tree's sparsity). The generated C's
    ``NAME_forward_dynamics`` applies it to ``NAME_mass_matrix`` and ``NAME_torque`` and
    checks the pivots (:data:`NOT_PD_STATUS`).
    """
    n = tree.nv
    m = ca.SX.sym("M", n * n)
    b = ca.SX.sym("b", n)
    M = ca.SX(n, n)
    for i in range(n):
        for j in [i, *_ancestors(tree, i)]:
            M[i, j] = M[j, i] = m[i * n + j]
    factor = ltdl_factor(tree, M)
    return ca.Function(
        "solve",
        [m, b],
        [ltdl_solve(tree, factor, b), ca.vertcat(*factor[1])],
        ["M", "b"],
        ["x", "D"],
    )


def forward_dynamics_ltl(tree: TreeSparsity, M: ca.SX, rhs: ca.SX) -> ca.SX:
    """q̈ = M⁻¹ rhs by the sparse factorization; rhs = τ − C q̇ − G − F θ_f (n, 1)."""
    return ltdl_solve(tree, ltdl_factor(tree, M), rhs)


def _motion_transform(R: ca.SX, p: ca.SX) -> ca.SX:
    """6×6 X (parent to child coordinates, motion vectors) of a child at pose (R, p)."""
    px = ca.vertcat(
        ca.horzcat(0, -p[2], p[1]), ca.horzcat(p[2], 0, -p[0]), ca.horzcat(-p[1], p[0], 0)
    )
    Rt = R.T
    return ca.vertcat(ca.horzcat(Rt, ca.SX.zeros(3, 3)), ca.horzcat(-Rt @ px, Rt))


def _skew(w: ca.SX) -> ca.SX:
    return ca.vertcat(
        ca.horzcat(0, -w[2], w[1]), ca.horzcat(w[2], 0, -w[0]), ca.horzcat(-w[1], w[0], 0)
    )


def _crm(m: ca.SX) -> ca.SX:
    """6×6 motion cross-product matrix m× of m = (ω, v)."""
    wx, vx = _skew(m[0:3]), _skew(m[3:6])
    return ca.vertcat(ca.horzcat(wx, ca.SX.zeros(3, 3)), ca.horzcat(vx, wx))


def _inertia6(pi: ca.SX) -> ca.SX:
    """6×6 spatial inertia about the body origin from 10 standard parameters."""
    mass, h, i_o = inertia(pi)
    hx = _skew(h)
    return ca.vertcat(ca.horzcat(i_o, hx), ca.horzcat(-hx, mass * ca.SX.eye(3)))


def forward_dynamics_aba(
    tree: KinematicTree,
    q: ca.SX,
    dq: ca.SX,
    tau: ca.SX,
    theta: ca.SX,
    armature: ca.SX | None = None,
) -> ca.SX:
    """q̈ by the articulated-body algorithm; ``tau`` is the torque net of friction.

    Args:
        q, dq, tau: (n, 1) SX joint positions, velocities, torques.
        theta: (10 n, 1) SX standard inertial parameters.
        armature: (n, 1) SX reflected rotor inertias added to each joint's D (as
            Pinocchio's ``aba`` does with ``model.armature``), or None.
    """
    n = tree.nv
    X: list[ca.SX] = []
    S: list[ca.SX] = []
    c: list[ca.SX] = []
    IA: list[ca.SX] = []
    pA: list[ca.SX] = []
    V: list[ca.SX] = []
    for i, body in enumerate(tree.bodies):
        R, p = joint_transform(body.placement, body.axis, body.joint_type, q[i])
        Xi = _motion_transform(R, p)
        s = motion_axis(body.axis, body.joint_type)
        Si = ca.vertcat(s[0], s[1])
        vj = Si * dq[i]
        Vi = vj if body.parent < 0 else Xi @ V[body.parent] + vj
        Ii = _inertia6(theta[N_BODY_PARAMS * i : N_BODY_PARAMS * (i + 1)])
        X.append(Xi)
        S.append(Si)
        V.append(Vi)
        c.append(_crm(Vi) @ vj)
        IA.append(Ii)
        pA.append(-_crm(Vi).T @ (Ii @ Vi))  # v ×* I v, with ×* = −(×)ᵀ
    U: dict[int, ca.SX] = {}
    D: dict[int, ca.SX] = {}
    u: dict[int, ca.SX] = {}
    for i in reversed(range(n)):
        U[i] = IA[i] @ S[i]
        D[i] = S[i].T @ U[i] if armature is None else S[i].T @ U[i] + armature[i]
        u[i] = tau[i] - S[i].T @ pA[i]
        parent = tree.bodies[i].parent
        if parent >= 0:
            Ia = IA[i] - U[i] @ U[i].T / D[i]
            pa = pA[i] + Ia @ c[i] + U[i] * u[i] / D[i]
            IA[parent] = IA[parent] + X[i].T @ Ia @ X[i]
            pA[parent] = pA[parent] + X[i].T @ pa
    base = ca.vertcat(ca.SX.zeros(3, 1), ca.SX(-tree.gravity))
    A: dict[int, ca.SX] = {}
    ddq = ca.SX.zeros(n, 1)
    for i, body in enumerate(tree.bodies):
        ap = X[i] @ (base if body.parent < 0 else A[body.parent]) + c[i]
        ddq[i] = (u[i] - U[i].T @ ap) / D[i]
        A[i] = ap + S[i] * ddq[i]
    return ddq


def forward_dynamics_derivatives(
    tree: TreeSparsity, M: ca.SX, dtau_dq: ca.SX, dtau_ddq: ca.SX
) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(∂q̈/∂q, ∂q̈/∂q̇, ∂q̈/∂τ) from ∂τ/∂q and ∂τ/∂q̇ of inverse dynamics at a = q̈, v = q̇.

    Args:
        M: (n, n) SX mass matrix, factored once for all three solves.
        dtau_dq, dtau_ddq: (n, n) SX ∂τ/∂q and the total ∂τ/∂q̇ (velocity and reference
            velocity together), evaluated at a = q̈, v = q̇.
    """
    n = tree.nv
    factor = ltdl_factor(tree, M)
    rhs = ca.horzcat(-dtau_dq, -dtau_ddq, ca.SX.eye(n))
    sol = ltdl_solve(tree, factor, rhs)
    return sol[:, 0:n], sol[:, n : 2 * n], sol[:, 2 * n : 3 * n]


def torque_derivatives_function(torque: ca.Function) -> ca.Function:
    """``torque_derivatives(q, dq, v, a, theta) -> (dtau_dq, dtau_ddq, dtau_dv, dtau_da)``.

    Args:
        torque: the SX Function ``torque(q, dq, v, a, theta) -> tau``.

    AD runs on τ with its common subexpressions merged first (commutative ones included):
    a smaller graph gives a smaller derivative (UR5: 5,982 operations instead of 6,369).
    """
    ins = torque.sx_in()
    tau = ca.cse(canonicalize(torque).call(ins))[0]
    n = tau.size1()
    dtau = ca.jacobian(tau, ca.vertcat(*ins[:4]))
    blocks = [ca.densify(dtau[:, k * n : (k + 1) * n]) for k in range(4)]
    return ca.Function(
        "torque_derivatives",
        ins,
        blocks,
        torque.name_in(),
        ["dtau_dq", "dtau_ddq", "dtau_dv", "dtau_da"],
    )


def forward_dynamics_derivatives_function(
    tree: TreeSparsity,
    mass_matrix: ca.Function,
    forward_dynamics: ca.Function,
    torque_derivatives: ca.Function,
) -> ca.Function:
    """``forward_dynamics_derivatives(q, dq, tau, theta) -> (ddq, ddq_dq, ddq_ddq, ddq_dtau)``.

    Pinocchio's route: ∂τ/∂q and ∂τ/∂q̇ + ∂τ/∂v at v = q̇, a = q̈, then −M⁻¹ times them by
    the same sparse factorization of M, which also gives M⁻¹ = ∂q̈/∂τ.
    """
    q, dq, tau, theta = forward_dynamics.sx_in()
    ddq = forward_dynamics.call([q, dq, tau, theta])[0]
    M = mass_matrix.call([q, theta])[0]
    dtau_dq, dtau_ddq, dtau_dv, _ = torque_derivatives.call([q, dq, dq, ddq, theta])
    outs = forward_dynamics_derivatives(tree, M, dtau_dq, dtau_ddq + dtau_dv)
    return ca.Function(
        "forward_dynamics_derivatives",
        [q, dq, tau, theta],
        [ddq, *(ca.densify(x) for x in outs)],
        forward_dynamics.name_in(),
        ["ddq", "ddq_dq", "ddq_ddq", "ddq_dtau"],
    )
