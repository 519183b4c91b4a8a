"""The regressor of a large tree as a loop over its (ancestor, body) pairs in C.

Unrolled, Y(q, q̇, v, a) of a humanoid is 1–2 MB of straight-line machine code: far beyond
the instruction cache, so it runs at half the instructions per ns of a loop
(docs/performance.md, "Regressor loops"). Y has one 1 × 10 block per pair (i, j) of a body
j and a movable ancestor-or-self i, Y[i, 10 j : 10 j + 10] = S_iᵀ ⁱX_j* K_j, with K_j the
6 × 10 body regressor ∂f_j/∂π_j of :func:`derive.spatial.body_force`. Here:

1. the O(n) part stays symbolic and unrolled (:func:`bodies_function`, CSE'd, the URDF's
   constants folded): each body's pose (R, p) in its parent's frame and its K_j, from the
   forward pass of :func:`derive.regressor._forward`;
2. the O(pairs) part is one small C loop, hot in the cache: the axes of j's movable
   ancestors carried down into j's frame, ʲS_i = ʲX_λ ^λS_i (one motion transform per
   pair), and the block ʲS_iᵀ K_j (equal to S_iᵀ ⁱX_j* K_j, which the symbolic form builds
   by carrying K up; the same numbers to rounding).

Joint-space columns (viscous, Coulomb, armature) follow, as
:func:`derive.regressor.friction_columns`. It serves fixed-base trees in depth-first order
with standard parameters and independent joints (:func:`applies`); the others keep the
unrolled form.
"""

from __future__ import annotations

import casadi as ca

from .cemit import c_double
from .spatial import N_BODY_PARAMS, _clean, body_force
from .tree import KinematicTree

FORMS = ("auto", "unrolled", "loops")
"""``--regressor-form`` choices: ``auto`` picks loops for the trees whose unrolled regressor
would be split into blocks (codegen.SPLIT_INSTRUCTIONS)."""
BODY_VALUES = 9 + 3 + 6 * N_BODY_PARAMS
"""Values per body that :func:`bodies_function` returns: R (3 × 3, row-major), p (3), K
(6 × 10, row-major)."""


def applies(tree: KinematicTree, params: str, mimic_coupled: bool) -> bool:
    """Whether the loop form can serve this model (fixed base, 1-dof joints in depth-first
    order, standard parameters, no coupled mimic joints)."""
    return (not tree.floating and params == "standard" and not mimic_coupled
            and all(b.joint_type in ("revolute", "continuous", "prismatic")
                    for b in tree.bodies) and _depth_first(tree))


def _depth_first(tree: KinematicTree) -> bool:
    """Whether the bodies come in depth-first order (each body's parent is on the path of
    the body before it), which the kernel's per-level storage needs."""
    path: list[int] = []
    for j, body in enumerate(tree.bodies):
        while path and path[-1] != body.parent:
            path.pop()
        if body.parent >= 0 and not path:
            return False
        path.append(j)
    return True


def bodies_function(tree: KinematicTree) -> ca.Function:
    """``bodies(q, dq, v, a) -> B``: per body, in q order, its pose (R row-major, p) in the
    parent's frame and its body regressor K (6 × 10 row-major), :data:`BODY_VALUES` each."""
    from .regressor import _forward  # regressor imports this module

    n = tree.nv
    q, dq, v, a = (ca.SX.sym(s, n) for s in ("q", "dq", "v", "a"))
    poses, V, Vr, Ar = _forward(tree, q, dq, v, a)
    pi = ca.SX.sym("pi", N_BODY_PARAMS)
    out = []
    for i in range(len(tree.bodies)):
        R, p = poses[i]
        n_i, f_i = body_force(pi, V[i], Vr[i], Ar[i])
        K = ca.jacobian(ca.vertcat(n_i, f_i), pi)  # exact: f is linear in π
        out += [ca.reshape(R.T, 9, 1), p, ca.reshape(K.T, 6 * N_BODY_PARAMS, 1)]
    return ca.Function("bodies", [q, dq, v, a], [ca.densify(ca.vertcat(*out))],
                       ["q", "dq", "v", "a"], ["B"])


def kernel_c(tree: KinematicTree, name: str, doc: str, bodies_c_name: str,
             friction: tuple[str, ...] = (), coulomb_width: float = 0.01) -> tuple[str, str]:
    """The declaration and definition of ``NAME_regressor`` in loop form.

    Args:
        tree: a tree for which :func:`applies` holds.
        name: the C prefix.
        doc: one-line comment placed above the function.
        bodies_c_name: the C function that computes :func:`bodies_function`
            (``int f(q, dq, v, a, B)``), emitted apart.
        friction: joint-space column kinds appended after the 10 n inertial columns.
        coulomb_width: width of the smooth Coulomb sign (0: exact sign).

    Returns:
        (prototype without ``;``, definition with its tables).
    """
    bodies = tree.bodies
    nb = len(bodies)
    p = N_BODY_PARAMS * nb + len(friction) * nb
    depth: list[int] = []
    for b in bodies:
        depth.append(1 if b.parent < 0 else depth[b.parent] + 1)
    pre = f"{name}__rl"
    axes = [[0.0, 0.0, 0.0, *_clean(b.axis)] if b.joint_type == "prismatic"
            else [*_clean(b.axis), 0.0, 0.0, 0.0] for b in bodies]
    tables = (_table("int", f"{pre}_parent", [b.parent for b in bodies])
              + _table("double", f"{pre}_axis", axes))
    proto = (f"int {name}_regressor(const double *q, const double *dq, const double *v, "
             "const double *a, double *Y)")
    body = _KERNEL.format(proto=proto, pre=pre, PRE=pre.upper(), NB=nb, NP=p, MAXD=max(depth),
                          NBV=BODY_VALUES, bodies=bodies_c_name,
                          friction=_friction_c(friction, coulomb_width, nb, p))
    definition = (f"/* {doc} (a loop over the tree's (ancestor, body) pairs) */\n"
                  f"int {bodies_c_name}(const double *q, const double *dq, const double *v, "
                  f"const double *a, double *B);\n{tables}{body}")
    return proto, definition


def _table(ctype: str, name: str, rows: list[list[float]] | list[float]) -> str:
    if rows and isinstance(rows[0], list):
        inner = ",\n    ".join("{" + ", ".join(c_double(x) for x in r) + "}" for r in rows)
        return f"static const {ctype} {name}[][{len(rows[0])}] = {{\n    {inner}\n}};\n"
    vals = ", ".join(str(int(x)) if ctype == "int" else c_double(x) for x in rows)
    return f"static const {ctype} {name}[] = {{{vals}}};\n"


def _friction_c(kinds: tuple[str, ...], width: float, nb: int, p: int) -> str:
    if not kinds:
        return ""
    lines = [f"  for (j = 0; j < {nb}; ++j) {{",
             f"    double *F = Y + j * {p} + {N_BODY_PARAMS * nb} + {len(kinds)} * j;"]
    for k, kind in enumerate(kinds):
        if kind == "viscous":
            expr = "dq[j]"
        elif kind == "armature":
            expr = "a[j]"
        elif width > 0:
            expr = f"tanh(dq[j] / {c_double(width)})"
        else:
            expr = "(double)((dq[j] > 0.0) - (dq[j] < 0.0))"
        lines.append(f"    F[{k}] = {expr};")
    lines.append("  }")
    return "\n".join(lines) + "\n"


# The kernel. Motion vectors are 6 doubles (angular, linear), body coordinates. K's rows
# 0-2 (moment) are 0 in column 0 and its rows 3-5 (force) are 0 in columns 4-9, which the
# pair products skip.
_KERNEL = r"""
/* out = motion vector m from parent to child coordinates; the child's pose is (R, p). A
 * macro: -O1 inlines no function. */
#define {PRE}_TO_CHILD(R, p, m, out) do {{ \
    const double w0_ = (m)[0], w1_ = (m)[1], w2_ = (m)[2]; \
    const double u0_ = (m)[3] + w1_ * (p)[2] - w2_ * (p)[1]; \
    const double u1_ = (m)[4] + w2_ * (p)[0] - w0_ * (p)[2]; \
    const double u2_ = (m)[5] + w0_ * (p)[1] - w1_ * (p)[0]; \
    (out)[0] = (R)[0] * w0_ + (R)[3] * w1_ + (R)[6] * w2_; \
    (out)[1] = (R)[1] * w0_ + (R)[4] * w1_ + (R)[7] * w2_; \
    (out)[2] = (R)[2] * w0_ + (R)[5] * w1_ + (R)[8] * w2_; \
    (out)[3] = (R)[0] * u0_ + (R)[3] * u1_ + (R)[6] * u2_; \
    (out)[4] = (R)[1] * u0_ + (R)[4] * u1_ + (R)[7] * u2_; \
    (out)[5] = (R)[2] * u0_ + (R)[5] * u1_ + (R)[8] * u2_; \
  }} while (0)

{proto}
{{
  /* B: per body its pose and K ({bodies}). S[d][t]: the axis of the path's t-th body in
   * the frame of its d-th (bodies come depth-first, so the path holds every ancestor). */
  double B[{NB} * {NBV}], S[{MAXD}][{MAXD}][6];
  int level[{NB}], path[{MAXD}];
  int j, t, r, c;
  if (!q || !dq || !v || !a || !Y) return -1;
  {bodies}(q, dq, v, a, B);
  memset(Y, 0, sizeof(double) * {NB} * {NP});
  for (j = 0; j < {NB}; ++j) {{
    const int par = {pre}_parent[j];
    const int d = par < 0 ? 0 : level[par] + 1;
    const double *R = B + {NBV} * j, *P = R + 9, *K = R + 12;
    level[j] = d;
    path[d] = j;
    for (t = 0; t < d; ++t) {{
      {PRE}_TO_CHILD(R, P, S[d - 1][t], S[d][t]);
    }}
    for (r = 0; r < 6; ++r) S[d][d][r] = {pre}_axis[j][r];
    for (t = 0; t <= d; ++t) {{
      const double *x = S[d][t];
      double *out = Y + path[t] * {NP} + 10 * j;
      const double x0 = x[0], x1 = x[1], x2 = x[2], x3 = x[3], x4 = x[4], x5 = x[5];
      for (c = 0; c < 4; ++c) {{ /* K[c], K[10 + c], K[20 + c] are 0 for c = 0 */
        out[c] = x0 * K[c] + x1 * K[10 + c] + x2 * K[20 + c]
                 + x3 * K[30 + c] + x4 * K[40 + c] + x5 * K[50 + c];
      }}
      for (c = 4; c < 10; ++c) {{
        out[c] = x0 * K[c] + x1 * K[10 + c] + x2 * K[20 + c];
      }}
    }}
  }}
{friction}  return 0;
}}
"""
