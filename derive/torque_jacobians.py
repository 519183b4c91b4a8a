"""Structured ∂τ/∂(q, q̇, v, a) of the Slotine–Li torque τ = M a + C(q, q̇) v + G, one frame.

Everything a joint j moves turns rigidly about its world axis u = S_j when q_j changes, so
the derivative of any world quantity x of a body below j is u × x (its Lie derivative) plus a
residual that comes only from the ancestors' velocities, which do not turn (Carpentier &
Mansard 2018 use the same world-frame argument). With V_p, V^r_p, A^r_p of j's parent (the
base's A^r is −g) and w = u × V_p, w_r = u × V^r_p, α = u × A^r_p − w_r × V_p, the body force
f_i = I_i A^r_i + B(I_i, V_i) V^r_i of a body i below j changes by

    δf_i = u ×* f_i − ρ_i,   ρ_i = I_i α + B̄(I_i, V_i) w_r + B̄(I_i, V^r_i) w,
    B̄(I, V) x = ½ D(I, V) x + ½ x ×* (I V),   D(I, V) = (V ×*) I − I (V ×)

(A^r_i = A^r_λ + S_i a_i + (V^r_i × S_i) q̇_i, the regressor's recursion in world terms; B̄ is
:mod:`derive.coriolis`'s B). D is inertia-like, so the residuals sum over a subtree into the
composites I^c, D^c, D^{r,c}, h^c = Σ I V, h^{r,c} = Σ I V^r (plain sums: one frame), and since
(u × S_k)·F_k + S_k·(u ×* F_k) = 0, with F the composite body force:

    ∂τ_k/∂q_j = −S_k · ρ^c_k(j)                 for j = k or an ancestor of k,
    ∂τ_k/∂q_j = S_k · (u_j ×* F_j − ρ^c_j(j))    for k an ancestor of j,

and 0 for unrelated joints. "World" is any one frame: the value of each formula does not
depend on it, and the root body's own frame (when the tree has one root) is the cheapest.
The same composites give M, C(q, q̇) = ∂τ/∂v and C(q, v) (the
inertial ∂τ/∂q̇) by the composite-body formulas of :mod:`derive.coriolis`, with no frame
changes: O(n) composites and O(n²) dot products of spatial vectors. Fixed base, 1-dof joints
only (a free-flyer base or coupled mimic joints keep CasADi's AD of τ, derive.forward).
"""

from __future__ import annotations

import casadi as ca

from .errors import OptionError
from .joints import body_axes, body_pose
from .spatial import (
    N_BODY_PARAMS,
    Inertia,
    Pair,
    Pose,
    add,
    cross3,
    cross_force,
    cross_motion,
    dot,
    inertia,
    inertia_add,
    inertia_rate,
    inertia_times,
    inertia_to_parent,
    scale,
)
from .tree import KinematicTree


def _bbar(rate: Inertia, momentum: Pair, x: Pair) -> Pair:
    """B̄ x = ½ D x + ½ x ×* h (module docstring) of a composite rate D and momentum h."""
    return scale(add(inertia_times(rate, x), cross_force(x, momentum)), 0.5)


def _bbar_t(rate: Inertia, momentum: Pair, s: Pair) -> Pair:
    """B̄ᵀ s = ½ D s − ½ s ×* h, so that s · (B̄ x) = (B̄ᵀ s) · x."""
    return scale(add(inertia_times(rate, s), scale(cross_force(s, momentum), -1.0)), 0.5)


def _neg(m: Pair) -> Pair:
    return scale(m, -1.0)


def torque_jacobians_expression(
    tree: KinematicTree, q: ca.SX, dq: ca.SX, v: ca.SX, a: ca.SX, theta: ca.SX
) -> dict[str, ca.SX]:
    """∂τ/∂q, the inertial ∂τ/∂q̇ (= C(q, v)), ∂τ/∂v (= C(q, q̇)), ∂τ/∂a (= M) and τ.

    Args:
        tree: a fixed-base robot of 1-dof joints.
        q, dq, v, a: (n, 1) SX positions, velocities, reference velocities and
            accelerations (rad, rad/s, rad/s² or m, m/s, m/s²).
        theta: (10 n, 1) SX standard inertial parameters, body after body.

    Returns:
        ``dq``, ``ddq``, ``dv``, ``da``: (n, n) SX; ``tau``: (n, 1), the torque the same
        recursion gives (friction and armature not included).
    """
    if tree.floating or tree.coupling is not None:
        raise OptionError(
            "root" if tree.floating else "mimic",
            "free-flyer" if tree.floating else "couple",
            "the structured derivatives take a fixed base and independent joints only",
        )
    nb = len(tree.bodies)
    zero = ca.SX.zeros(3, 1)
    gravity = ca.SX(-tree.gravity)
    # The formulas are dot products of vectors built by frame-covariant operations, so any
    # one frame gives the same numbers. With one root body, its frame: its joint's rotation
    # then enters through gravity only, not through every other body's pose (UR5 3,955
    # operations instead of 6,321 in the base frame; a frame further down the chain is worse
    # on arm3 and UR5, docs/performance.md).
    own_frame = [i for i, b in enumerate(tree.bodies) if b.parent < 0] == [0]
    if own_frame:
        gravity = body_pose(tree, 0, q)[0].T @ gravity
    root = ((zero, zero), (zero, zero), (zero, gravity))
    pose: list[Pose] = []
    S: list[Pair] = []
    V: list[Pair] = []
    Vr: list[Pair] = []
    Ar: list[Pair] = []
    Sd: list[Pair] = []
    Sdr: list[Pair] = []
    comp: list[Inertia] = []
    rate: list[Inertia] = []
    rate_r: list[Inertia] = []
    mom: list[Pair] = []
    mom_r: list[Pair] = []
    force: list[Pair] = []
    for i, body in enumerate(tree.bodies):
        R, p = (ca.SX.eye(3), zero) if own_frame and i == 0 else body_pose(tree, i, q)
        if body.parent >= 0:
            Rp, pp = pose[body.parent]
            R, p = Rp @ R, pp + Rp @ p
        pose.append((R, p))
        s_w, s_v = body_axes(tree, i)[0]
        w_axis = R @ s_w
        s = (w_axis, R @ s_v + cross3(p, w_axis))
        Vp, Vrp, Arp = (
            root if body.parent < 0 else (V[body.parent], Vr[body.parent], Ar[body.parent])
        )
        Vi, Vri = add(Vp, scale(s, dq[i])), add(Vrp, scale(s, v[i]))
        sd, sdr = cross_motion(Vp, s), cross_motion(Vrp, s)  # V × S = V_p × S: S × S = 0
        Ari = add(Arp, scale(s, a[i]), scale(sdr, dq[i]))
        Ii = inertia_to_parent(R, p, inertia(theta[N_BODY_PARAMS * i : N_BODY_PARAMS * (i + 1)]))
        S.append(s)
        V.append(Vi)
        Vr.append(Vri)
        Ar.append(Ari)
        Sd.append(sd)
        Sdr.append(sdr)
        comp.append(Ii)
        rate.append(inertia_rate(Ii, Vi))
        rate_r.append(inertia_rate(Ii, Vri))
        h, hr = inertia_times(Ii, Vi), inertia_times(Ii, Vri)
        mom.append(h)
        mom_r.append(hr)
        # f = I A^r + B(I, V) V^r = I A^r + B̄(I, V) V^r + I (V × V^r)
        force.append(
            add(inertia_times(Ii, add(Ari, cross_motion(Vi, Vri))), _bbar(rate[i], h, Vri))
        )
    for i in reversed(range(nb)):  # composites: one frame, plain sums
        k = tree.bodies[i].parent
        if k >= 0:
            comp[k] = inertia_add(comp[k], comp[i])
            rate[k] = inertia_add(rate[k], rate[i])
            rate_r[k] = inertia_add(rate_r[k], rate_r[i])
            mom[k], mom_r[k] = add(mom[k], mom[i]), add(mom_r[k], mom_r[i])
            force[k] = add(force[k], force[i])
    out = {key: ca.SX.zeros(nb, nb) for key in ("dq", "ddq", "dv", "da")}
    tau = ca.vertcat(*(dot(force[k], S[k]) for k in range(nb)))
    # per joint j: α_j = u × A^r_p − w_r × V_p, with w = u × V_p = −Ψ̇_j, w_r = −Ψ̇^r_j
    alpha = []
    for j, body in enumerate(tree.bodies):
        Vp, Arp = root[0::2] if body.parent < 0 else (V[body.parent], Ar[body.parent])
        alpha.append(add(cross_motion(S[j], Arp), cross_motion(Sdr[j], Vp)))
    for k in range(nb):
        s = S[k]
        a_k = inertia_times(comp[k], s)
        e_k, g_k = _bbar_t(rate[k], mom[k], s), _bbar_t(rate_r[k], mom_r[k], s)
        rho = add(
            inertia_times(comp[k], alpha[k]),
            _neg(_bbar(rate[k], mom[k], Sdr[k])),
            _neg(_bbar(rate_r[k], mom_r[k], Sd[k])),
        )
        phi = add(cross_force(s, force[k]), _neg(rho))  # u_k ×* F_k − ρ^c_k(k)
        # C[k, j] = (I^c_k S_k)·Ψ̇_j + (B̄^c_kᵀ S_k)·S_j (j = k or above),
        # C[j, k] = (I^c_k Ψ̇_k + B̄^c_k S_k)·S_j (j above k)
        cf = add(inertia_times(comp[k], Sd[k]), _bbar(rate[k], mom[k], s))
        cfr = add(inertia_times(comp[k], Sdr[k]), _bbar(rate_r[k], mom_r[k], s))
        j = k
        while j >= 0:
            out["dq"][k, j] = dot(e_k, Sdr[j]) + dot(g_k, Sd[j]) - dot(a_k, alpha[j])
            out["dv"][k, j] = dot(a_k, Sd[j]) + dot(e_k, S[j])
            out["ddq"][k, j] = dot(a_k, Sdr[j]) + dot(g_k, S[j])
            out["da"][k, j] = dot(a_k, S[j])
            if j != k:
                out["dq"][j, k] = dot(phi, S[j])
                out["dv"][j, k] = dot(cf, S[j])
                out["ddq"][j, k] = dot(cfr, S[j])
                out["da"][j, k] = out["da"][k, j]
            j = tree.bodies[j].parent
    out["tau"] = tau
    return out
