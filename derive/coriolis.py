"""The Christoffel-consistent Coriolis matrix C(q, q̇) as one expression, by composite bodies.

C = Σ_i J_iᵀ (I_i J̇_i + B_i J_i) with B(I, V) = ½ [(V ×*) I + (I V) ×̄* − I (V ×)], the
factorization of Echeandia & Wensing (2021) (Pinocchio's ``computeCoriolisMatrix``; it is
∂τ/∂v of the Slotine–Li recursion). Column k of J̇_i is X_{i←k} Ψ̇_k with Ψ̇_k = V_k × S_k
for every body i below joint k, so the sums over a subtree collapse into composites, as in
the composite-rigid-body algorithm:

    B = ½ D + ½ (I V) ×̄*,   D = (V ×*) I − I (V ×)   (inertia-like: it moves as I does),

so the subtree of body j needs only its composite inertia I^c_j, composite rate D^c_j and
composite momentum h^c_j (B^c_j = ½ D^c_j + ½ h^c_j ×̄*). In body j's frame, for the entries
C[j, k] with k an ancestor of j (or j itself) and C[k, j]:

    C[j, k] = (I^c_j S_j) · Ψ̇_k + (B^c_jᵀ S_j) · S_k,   B^c_jᵀ S_j = ½ D^c_j S_j − ½ S_j ×* h^c_j,
    C[k, j] = (I^c_j Ψ̇_j + B^c_j S_j) · S_k,          B^c_j S_j = ½ D^c_j S_j + ½ S_j ×* h^c_j,

with the three forces carried up to k's frame. Entries of unrelated joints are 0. The cost
is O(n) inertia transforms plus O(n²) force transforms, one shared forward pass: no
per-column recursion (see docs/performance.md, "Coriolis matrix").
"""

from __future__ import annotations

import casadi as ca

from .joints import body_axes, body_pose, joint_motion
from .spatial import (
    N_BODY_PARAMS,
    Pair,
    add,
    cross_force,
    cross_motion,
    dot,
    force_to_parent,
    inertia,
    inertia_add,
    inertia_rate,
    inertia_times,
    inertia_to_parent,
    motion_to_child,
    scale,
)
from .tree import KinematicTree


def coriolis_expression(tree: KinematicTree, q: ca.SX, dq: ca.SX, theta: ca.SX) -> ca.SX:
    """C(q, q̇) as an (nv, nv) SX matrix, linear in θ; Ṁ − 2C is skew.

    Christoffel-consistent (C(q, x) y = C(q, y) x) for a fixed base; with a free-flyer base
    (whose velocity is a twist in its own frame, not the rate of a coordinate) it is
    Pinocchio's ``computeCoriolisMatrix``, which is not. The base's six unit motions are
    columns like the joints' (Ψ̇ = V × S for each).

    Args:
        tree: the robot.
        q: (nq, 1) SX configuration; dq: (nv, 1) SX velocities.
        theta: (10 n, 1) SX standard inertial parameters, body after body.
    """
    n = tree.nv
    zero = ca.SX.zeros(3, 1)
    poses, S, Sdot, comp, rate, momentum = [], [], [], [], [], []
    V: list[Pair] = []
    for i, body in enumerate(tree.bodies):
        R, p = body_pose(tree, i, q)
        S_i = body_axes(tree, i)
        V_p = (zero, zero) if body.parent < 0 else V[body.parent]
        V_i = add(motion_to_child(R, p, V_p), joint_motion(S_i, dq, tree.v_index(i)))
        I_i = inertia(theta[N_BODY_PARAMS * i : N_BODY_PARAMS * (i + 1)])
        poses.append((R, p))
        S.append(S_i)
        V.append(V_i)
        Sdot.append([cross_motion(V_i, s) for s in S_i])
        comp.append(I_i)
        rate.append(inertia_rate(I_i, V_i))
        momentum.append(inertia_times(I_i, V_i))
    for i in reversed(range(len(tree.bodies))):
        parent = tree.bodies[i].parent
        if parent >= 0:
            R, p = poses[i]
            comp[parent] = inertia_add(comp[parent], inertia_to_parent(R, p, comp[i]))
            rate[parent] = inertia_add(rate[parent], inertia_to_parent(R, p, rate[i]))
            momentum[parent] = add(momentum[parent], force_to_parent(R, p, momentum[i]))
    C = ca.SX.zeros(n, n)
    for j in range(len(tree.bodies)):
        vj = tree.v_index(j)
        for c, s_c in enumerate(S[j]):
            half_DS = scale(inertia_times(rate[j], s_c), 0.5)
            half_Sxh = scale(cross_force(s_c, momentum[j]), 0.5)
            G = inertia_times(comp[j], s_c)
            H = (half_DS[0] - half_Sxh[0], half_DS[1] - half_Sxh[1])
            F = add(inertia_times(comp[j], Sdot[j][c]), half_DS, half_Sxh)
            for d, s_d in enumerate(S[j]):  # the joint's own block (1 x 1, or the base's 6 x 6)
                C[vj + c, vj + d] = dot(G, Sdot[j][d]) + dot(H, s_d)
            child, k = j, tree.bodies[j].parent
            while k >= 0:
                G, H, F = (force_to_parent(*poses[child], f) for f in (G, H, F))
                vk = tree.v_index(k)
                for d, s_d in enumerate(S[k]):
                    C[vj + c, vk + d] = dot(G, Sdot[k][d]) + dot(H, s_d)
                    C[vk + d, vj + c] = dot(F, s_d)
                child, k = k, tree.bodies[k].parent
    return C
