"""The joint-space inertia matrix M(q) as one expression, by composite rigid bodies.

Featherstone's composite-rigid-body algorithm in SX: the composite inertia I^c_j of the
subtree of body j (one inertia transform per body, leaves first), then for each joint j
the force F = I^c_j S_j carried up through its ancestors k: M[j, j] = S_j · F,
M[k, j] = M[j, k] = S_k · F in k's frame. This is the structure ``derive.coriolis`` uses for
C, without the rate and momentum terms. It equals ∂τ/∂a of the Slotine–Li recursion with far
fewer operations than that Jacobian (which repeats the body-force algebra per column):
after CSE, Talos full (44 joints) 8,147 instructions instead of 25,020 and Panda 1,041
instead of 3,122 (docs/performance.md, "Large trees").

Used from :data:`COMPOSITE_M_JOINTS` joints on, fixed base only (a free-flyer root keeps
∂τ/∂a: its 6-dof root joint is not one of :func:`joint_transform`'s); the smaller arms keep
M = ∂τ/∂a, so that
their generated code (``generated/arm3``, the README's speed table and issue 13's comparison
of C with M) stays as it was; switching them too is a decision of its own.
"""

from __future__ import annotations

import casadi as ca

from .spatial import (
    N_BODY_PARAMS,
    dot,
    force_to_parent,
    inertia,
    inertia_add,
    inertia_times,
    inertia_to_parent,
    joint_transform,
    motion_axis,
)
from .tree import KinematicTree

COMPOSITE_M_JOINTS = 16
"""Trees with at least this many joints get M from :func:`mass_matrix_expression`."""


def mass_matrix_expression(tree: KinematicTree, q: ca.SX, theta: ca.SX) -> ca.SX:
    """M(q) as a dense, symmetric (n, n) SX matrix, linear in θ.

    Args:
        tree: the robot.
        q: (n, 1) SX joint positions (rad or m).
        theta: (10 n, 1) SX standard inertial parameters, body after body.
    """
    n = tree.nv
    poses, S, comp = [], [], []
    for i, body in enumerate(tree.bodies):
        poses.append(joint_transform(body.placement, body.axis, body.joint_type, q[i]))
        S.append(motion_axis(body.axis, body.joint_type))
        comp.append(inertia(theta[N_BODY_PARAMS * i : N_BODY_PARAMS * (i + 1)]))
    for i in reversed(range(n)):
        parent = tree.bodies[i].parent
        if parent >= 0:
            comp[parent] = inertia_add(comp[parent], inertia_to_parent(*poses[i], comp[i]))
    M = ca.SX.zeros(n, n)
    for j in range(n):
        F = inertia_times(comp[j], S[j])
        M[j, j] = dot(F, S[j])
        child, k = j, tree.bodies[j].parent
        while k >= 0:
            F = force_to_parent(*poses[child], F)
            M[k, j] = M[j, k] = dot(F, S[k])
            child, k = k, tree.bodies[k].parent
    return M
