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
:func:`derive.recursion.friction_columns`; with base parameters the kept columns of each
block are stored (Y_b = Y[:, columns]); a free-flyer base is a body with six unit motions.
Coupled mimic joints keep the unrolled form (:func:`applies`): their Y is projected.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from .cemit import c_double
from .joints import body_axes
from .recursion import forward_pass
from .spatial import N_BODY_PARAMS, body_force
from .tree import KinematicTree

BODY_VALUES = 9 + 3 + 6 * N_BODY_PARAMS
"""Values per body that :func:`bodies_function` returns: R (3 × 3, row-major), p (3), K
(6 × 10, row-major)."""


def applies(tree: KinematicTree, mimic_coupled: bool) -> bool:
    """Whether the loop form can serve this tree: bodies in depth-first order (every tree
    :func:`derive.tree.load_tree` builds) and no coupled mimic joints (their Y is projected)."""
    return not mimic_coupled and _depth_first(tree)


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
    q = ca.SX.sym("q", tree.nq)
    dq, v, a = (ca.SX.sym(s, tree.nv) for s in ("dq", "v", "a"))
    poses, V, Vr, Ar = forward_pass(tree, q, dq, v, a)
    pi = ca.SX.sym("pi", N_BODY_PARAMS)
    out = []
    for i in range(len(tree.bodies)):
        R, p = poses[i]
        n_i, f_i = body_force(pi, V[i], Vr[i], Ar[i])
        K = ca.jacobian(ca.vertcat(n_i, f_i), pi)  # exact: f is linear in π
        out += [ca.reshape(R.T, 9, 1), p, ca.reshape(K.T, 6 * N_BODY_PARAMS, 1)]
    return ca.Function(
        "bodies", [q, dq, v, a], [ca.densify(ca.vertcat(*out))], ["q", "dq", "v", "a"], ["B"]
    )


def kernel_c(
    tree: KinematicTree,
    name: str,
    doc: str,
    bodies_c_name: str,
    friction: tuple[str, ...] = (),
    coulomb_width: float = 0.01,
    columns: list[int] | None = None,
    prologue: str = "",
    *,
    key: str,
) -> tuple[str, str]:
    """The declaration and definition of ``NAME_<key>``, the regressor, in loop form.

    Args:
        tree: a tree for which :func:`applies` holds.
        name: the C prefix.
        doc: one-line comment placed above the function.
        bodies_c_name: the C function that computes :func:`bodies_function`
            (``int f(q, dq, v, a, B)``), emitted apart.
        friction: joint-space column kinds appended after the inertial columns, one group
            per 1-dof joint (none for a free-flyer base).
        coulomb_width: width of the smooth Coulomb sign (0: exact sign).
        columns: with base parameters, the standard columns kept (``BaseParameters.columns``,
            in order); None: all 10 n.
        prologue: C statements run after the NULL checks (the free-flyer's quaternion check).

    Returns:
        (prototype without ``;``, definition with its tables).
    """
    bodies = tree.bodies
    nb, nv = len(bodies), tree.nv
    n_inertial = N_BODY_PARAMS * nb if columns is None else len(columns)
    joints = tree.joint_bodies
    p = n_inertial + len(friction) * len(joints)
    nax = [tree.body_nv(i) for i in range(nb)]
    level: list[int] = []
    for b in bodies:
        level.append(0 if b.parent < 0 else level[b.parent] + nax[b.parent])
    pre = f"{name}__rl"
    axes = [
        [float(x) for x in np.array(ca.DM(ca.vertcat(*S))).ravel()]
        for i in range(nb)
        for S in body_axes(tree, i)
    ]
    tables = (
        _table("int", f"{pre}_parent", [b.parent for b in bodies])
        + _table("int", f"{pre}_nax", nax)
        + _table("int", f"{pre}_vfirst", [tree.v_index(i) for i in range(nb)])
        + _matrix_table("double", f"{pre}_axis", axes)
    )
    if columns is None:
        store = _STORE_STANDARD.format(NP=p)
    else:
        where = [-1] * (N_BODY_PARAMS * nb)
        for k, c in enumerate(columns):
            where[c] = k
        tables += _table("int", f"{pre}_column", where)
        store = _STORE_BASE.format(NP=p, pre=pre)
    proto = (
        f"int {name}_{key}(const double *q, const double *dq, const double *v, "
        "const double *a, double *Y)"
    )
    maxd = max(lv + k for lv, k in zip(level, nax, strict=True))
    body = _KERNEL.format(
        proto=proto,
        pre=pre,
        PRE=pre.upper(),
        NB=nb,
        NV=nv,
        NP=p,
        MAXD=maxd,
        NBV=BODY_VALUES,
        bodies=bodies_c_name,
        store=store,
        prologue=prologue + "\n" if prologue else "",
        friction=_friction_c(
            friction, coulomb_width, [tree.v_index(i) for i in joints], n_inertial, p, pre
        ),
    )
    definition = (
        f"/* {doc} (a loop over the tree's (ancestor, body) pairs) */\n"
        f"int {bodies_c_name}(const double *q, const double *dq, const double *v, "
        f"const double *a, double *B);\n{tables}{body}"
    )
    return proto, definition


def _table(ctype: str, name: str, values: Sequence[float]) -> str:
    vals = ", ".join(str(int(x)) if ctype == "int" else c_double(x) for x in values)
    return f"static const {ctype} {name}[] = {{{vals}}};\n"


def _matrix_table(ctype: str, name: str, rows: Sequence[Sequence[float]]) -> str:
    if not rows:
        return _table(ctype, name, [])
    inner = ",\n    ".join("{" + ", ".join(c_double(x) for x in r) + "}" for r in rows)
    return f"static const {ctype} {name}[][{len(rows[0])}] = {{\n    {inner}\n}};\n"


def _friction_c(
    kinds: tuple[str, ...], width: float, rows: list[int], offset: int, p: int, pre: str
) -> str:
    """Joint-space columns: joint m (velocity coordinate rows[m]) has kinds' columns at
    offset + len(kinds) m + k, as :func:`derive.recursion.friction_columns`."""
    if not kinds:
        return ""
    lines = [
        _table("int", f"{pre}_frow", rows).replace("static const", "  static const"),
        f"  for (j = 0; j < {len(rows)}; ++j) {{",
        f"    const int i = {pre}_frow[j];",
        f"    double *F = Y + i * {p} + {offset} + {len(kinds)} * j;",
    ]
    for k, kind in enumerate(kinds):
        if kind == "viscous":
            expr = "dq[i]"
        elif kind == "armature":
            expr = "a[i]"
        elif width > 0:
            expr = f"tanh(dq[i] / {c_double(width)})"
        else:
            expr = "(double)((dq[i] > 0.0) - (dq[i] < 0.0))"
        lines.append(f"    F[{k}] = {expr};")
    lines.append("  }")
    return "\n".join(lines) + "\n"


# The kernel. Motion vectors are 6 doubles (angular, linear), body coordinates. K's rows
# 0-2 (moment) are 0 in column 0 and its rows 3-5 (force) are 0 in columns 4-9, which the
# pair products skip.
_PRODUCT = """      for (c = 0; c < 4; ++c) {{{{ /* K[c], K[10 + c], K[20 + c] are 0 for c = 0 */
        {dst}[c] = x0 * K[c] + x1 * K[10 + c] + x2 * K[20 + c]
                 + x3 * K[30 + c] + x4 * K[40 + c] + x5 * K[50 + c];
      }}}}
      for (c = 4; c < 10; ++c) {{{{
        {dst}[c] = x0 * K[c] + x1 * K[10 + c] + x2 * K[20 + c];
      }}}}
"""
"""The block ʲS_iᵀ K_j into ``dst`` (a template of templates: ``{{{{`` is one brace in C)."""
_STORE_STANDARD = """      double *out = Y + row[t] * {NP} + 10 * j;
""" + _PRODUCT.format(dst="out")
_STORE_BASE = (
    """      double *out = Y + row[t] * {NP}, blk[10];
      const int *col = {pre}_column + 10 * j;
"""
    + _PRODUCT.format(dst="blk")
    + """\
      for (c = 0; c < 10; ++c) {{ /* the base columns kept (regressor_loops.kernel_c) */
        if (col[c] >= 0) out[col[c]] = blk[c];
      }}
"""
)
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
  /* B: per body its pose and K ({bodies}). A body at level d (the velocity coordinates of
   * its ancestors) keeps in S[d][t] the unit motion of the path's t-th coordinate in its
   * frame, t < d + its own; row[t] is that coordinate. Bodies come depth-first, so the
   * parent's S[level] is intact when a child is reached. */
  double B[{NB} * {NBV}], S[{MAXD}][{MAXD}][6];
  int level[{NB}], row[{MAXD}];
  int j, t, r, c;
  if (!q || !dq || !v || !a || !Y) return -1;
{prologue}  {bodies}(q, dq, v, a, B);
  memset(Y, 0, sizeof(double) * {NV} * {NP});
  for (j = 0; j < {NB}; ++j) {{
    const int par = {pre}_parent[j];
    const int d = par < 0 ? 0 : level[par] + {pre}_nax[par], m = {pre}_nax[j];
    const double *R = B + {NBV} * j, *P = R + 9, *K = R + 12;
    level[j] = d;
    for (t = 0; t < d; ++t) {{
      {PRE}_TO_CHILD(R, P, S[level[par]][t], S[d][t]);
    }}
    for (c = 0; c < m; ++c) {{
      row[d + c] = {pre}_vfirst[j] + c;
      for (r = 0; r < 6; ++r) S[d][d + c][r] = {pre}_axis[{pre}_vfirst[j] + c][r];
    }}
    for (t = 0; t < d + m; ++t) {{
      const double *x = S[d][t];
      const double x0 = x[0], x1 = x[1], x2 = x[2], x3 = x[3], x4 = x[4], x5 = x[5];
{store}    }}
  }}
{friction}  return 0;
}}
"""
