"""CasADi's external-function entry points beside the plain C API, with exact Jacobians.

For each plain function ``NAME_key`` the generated C also defines ``NAME_key_casadi`` and
the query functions that ``casadi.external("NAME_key_casadi", library)`` looks up
(``_n_in``, ``_n_out``, ``_sparsity_in``, ``_sparsity_out``, ``_name_in``, ``_name_out``,
``_work``), so the generated dynamics can be called inside CasADi expressions. The wrapper
writes the plain function's row-major result into CasADi's work vector and copies it out
column-major (CasADi's layout); a NULL input (CasADi's "all zeros") is read as zeros.

With ``--derivatives`` each of them also gets ``jac_NAME_key_casadi``: CasADi's external
functions take their Jacobian from the symbol ``jac_`` + name in the same library, with the
signature of ``Function.jacobian()``: inputs the function's inputs, then its nominal output
(``out_<output>``, declared with no non-zeros: never read), outputs one dense block
``jac_<output>_<input>`` of shape (numel(output), numel(input)) per input, rows in CasADi's
column-major numbering of the output. The blocks are composed in C from the exact derivative
entry points (``NAME_torque_derivatives``, ``NAME_forward_dynamics_derivatives``) and
``NAME_regressor`` by identities that hold exactly (see docs/derive.md, "CasADi"):

- torque: ∂τ/∂(q, q̇, v, a) from ``NAME_torque_derivatives``, ∂τ/∂θ = Y(q, q̇, v, a);
- forward_dynamics: ∂q̈/∂(q, q̇, τ) from ``NAME_forward_dynamics_derivatives``, and
  ∂q̈/∂θ = −M⁻¹ Y(q, q̇, q̇, q̈) (differentiate Y(q, q̇, q̇, q̈) θ = τ at fixed τ);
- gravity, mass_matrix, coriolis: τ is affine in a and v, so G = τ(q, 0, 0, 0),
  M e_j = τ(q, 0, 0, e_j) − G and C e_j = τ(q, q̇, e_j, 0) − τ(q, q̇, 0, 0), and likewise
  their derivatives (∂/∂θ: the same with Y);
- regressor: τ is linear in θ, so column k of Y is τ(q, q̇, v, a; θ = e_k);
- regressor_transpose: row k of ∂(Yᵀ r)/∂x is rᵀ ∂τ/∂x at θ = e_k, and ∂(Yᵀ r)/∂r = Yᵀ.

No new symbolic code: the Jacobians cost nothing at compile time beyond the derivative entry
points themselves. They have no second derivatives (no ``jac_jac_...``): ipopt over them
uses ``hessian_approximation="limited-memory"``.
"""

from __future__ import annotations

from collections.abc import Set as AbstractSet

CASADI_INT = "long long int"
"""CasADi's default ``casadi_int``."""


def casadi_entry_points(
    name: str,
    shapes: dict[str, tuple[list[str], list[int], tuple[int, int]]],
    jacobians: AbstractSet[str] = frozenset(),
) -> tuple[str, dict[str, str]]:
    """C definitions of the CasADi entry points.

    Args:
        name: the model's C identifier.
        shapes: key -> (input names, input lengths, (rows, cols) of the output).
        jacobians: keys that also get ``jac_`` entry points (the registry's ``jacobian``
            rows, when the C holds the derivative entry points; ``shapes`` must then hold
            ``torque``).

    Returns:
        The C text and the map key -> CasADi function name.
    """
    ci = CASADI_INT
    sparsities: dict[tuple[int, int], str] = {}
    empty: dict[tuple[int, int], str] = {}
    blocks, symbols = [], {}
    for key, (ins, lengths, (rows, cols)) in shapes.items():
        for dims in [(n, 1) for n in lengths] + [(rows, cols)]:
            sparsities.setdefault(dims, f"{name}__sp_{dims[0]}x{dims[1]}")
        fn = f"{name}_{key}_casadi"
        symbols[key] = fn
        out_name = key  # CasADi's output name, as before
        zeros = max(lengths)
        args = ", ".join(f"arg[{i}] ? arg[{i}] : z" for i in range(len(ins)))
        blocks.append(
            f"""\
/* casadi.external("{fn}", library): {key} with CasADi's calling convention. */
int {fn}(const double **arg, double **res, {ci} *iw, double *w, int mem)
{{
  double *out = w, *z = w + {rows * cols};
  int i, k, status;
  (void)iw;
  (void)mem;
  for (i = 0; i < {zeros}; ++i) z[i] = 0.0;
  status = {name}_{key}({args}, out);
  if (status != 0) return status;
  if (res[0])
    for (i = 0; i < {rows}; ++i)
      for (k = 0; k < {cols}; ++k) res[0][k * {rows} + i] = out[i * {cols} + k];
  return 0;
}}
"""
            + _queries(
                fn,
                ins,
                [sparsities[(n, 1)] for n in lengths],
                [out_name],
                [sparsities[(rows, cols)]],
                rows * cols + zeros,
            )
        )
        if key in jacobians:
            n_v, n_p = shapes["torque"][1][0], shapes["torque"][1][-1]
            numel = rows * cols
            jac_dims = [(numel, n) for n in lengths]
            for dims in jac_dims:
                sparsities.setdefault(dims, f"{name}__sp_{dims[0]}x{dims[1]}")
            empty.setdefault((rows, cols), f"{name}__sp0_{rows}x{cols}")
            jac = f"jac_{fn}"
            blocks.append(
                _jacobian(name, key, jac, ins, n_v, n_p)
                + _queries(
                    jac,
                    [*ins, f"out_{out_name}"],
                    [sparsities[(n, 1)] for n in lengths] + [empty[(rows, cols)]],
                    [f"jac_{out_name}_{s}" for s in ins],
                    [sparsities[d] for d in jac_dims],
                    _jacobian_work(n_v, n_p),
                )
            )
    # CasADi's compressed sparsity patterns: dense as {rows, cols, 1}; no non-zeros as
    # {rows, cols, colind = 0 (cols + 1 times)}.
    patterns = "".join(
        f"static const {ci} {var}[3] = {{{r}, {c}, 1}};\n"
        for (r, c), var in sorted(sparsities.items())
    )
    patterns += "".join(
        f"static const {ci} {var}[{c + 3}] = {{{r}, {c}{', 0' * (c + 1)}}};\n"
        for (r, c), var in sorted(empty.items())
    )
    helper = _PUT.format(name=name) if empty else ""
    text = (
        "/* CasADi external entry points (see derive/casadi_api.py). */\n"
        + patterns
        + "\n"
        + helper
        + "\n".join(blocks)
    )
    return text, symbols


def _queries(
    fn: str, ins: list[str], sp_in: list[str], outs: list[str], sp_out: list[str], n_w: int
) -> str:
    """The query functions ``casadi.external`` looks up beside ``fn``."""
    ci = CASADI_INT

    def switch(values: list[str]) -> str:
        return "\n".join(f"    case {i}: return {v};" for i, v in enumerate(values))

    def _one_of(signature: str, values: list[str]) -> str:
        if len(values) == 1:  # the form of the single-output entry points
            return f"{signature} {{ return i == 0 ? {values[0]} : 0; }}\n"
        return (
            f"{signature}\n{{\n  switch (i) {{\n{switch(values)}\n"
            "    default: return 0;\n  }\n}\n"
        )

    sparsity_out = _one_of(f"const {ci} *{fn}_sparsity_out({ci} i)", sp_out)
    name_out = _one_of(f"const char *{fn}_name_out({ci} i)", [f'"{s}"' for s in outs])
    return f"""\
{ci} {fn}_n_in(void) {{ return {len(ins)}; }}
{ci} {fn}_n_out(void) {{ return {len(outs)}; }}
const {ci} *{fn}_sparsity_in({ci} i)
{{
  switch (i) {{
{switch(sp_in)}
    default: return 0;
  }}
}}
{sparsity_out}const char *{fn}_name_in({ci} i)
{{
  switch (i) {{
{switch([f'"{s}"' for s in ins])}
    default: return 0;
  }}
}}
{name_out}int {fn}_work({ci} *sz_arg, {ci} *sz_res, {ci} *sz_iw, {ci} *sz_w)
{{
  if (sz_arg) *sz_arg = {len(ins)};
  if (sz_res) *sz_res = {len(outs)};
  if (sz_iw) *sz_iw = 0;
  if (sz_w) *sz_w = {n_w};
  return 0;
}}
"""


_PUT = """\
/* b[(off + i) + R k] = a[i c + k] - a0[i c + k] for the r x c row-major a (a0 NULL: 0):
 * writes a block, or the rows off.. of one, of a column-major R-row CasADi output b. */
static void {name}__casadi_put(double *b, int R, int off, const double *a, const double *a0,
                               int r, int c)
{{
  int i, k;
  if (!b) return;
  for (i = 0; i < r; ++i)
    for (k = 0; k < c; ++k) b[off + i + R * k] = a[i * c + k] - (a0 ? a0[i * c + k] : 0.0);
}}

"""


_USES = {
    "torque": ("z", "D", "Y"),
    "forward_dynamics": ("z", "D", "Y", "T", "ddq"),
    "gravity": ("z", "D", "Y"),
    "mass_matrix": ("z", "e", "D0", "D", "Y0", "Y"),
    "coriolis": ("z", "e", "D0", "D", "Y0", "Y"),
    "regressor": ("z", "t", "D"),
    "regressor_transpose": ("z", "t", "D", "Y", "W"),
}
"""Work arrays each ``jac_`` entry point uses (:func:`_jacobian`)."""


def _jacobian_work(n: int, p: int) -> int:
    """Doubles of work of every ``jac_`` entry point (see :func:`_jacobian`'s layout)."""
    return max(n, p) + n + p + 8 * n * n + 3 * n * p + n + 5 * n * p


def _jacobian(name: str, key: str, fn: str, ins: list[str], n: int, p: int) -> str:
    """The C of ``jac_NAME_key_casadi``: CasADi's Jacobian of ``key`` (see the module doc)."""
    nn, np_ = n * n, n * p
    td, reg, put = f"{name}_torque_derivatives", f"{name}_regressor", f"{name}__casadi_put"
    inputs = "".join(f"  const double *{s} = arg[{i}] ? arg[{i}] : z;\n" for i, s in enumerate(ins))
    d0 = ", ".join(f"D0 + {k * nn}" for k in range(4))
    d = ", ".join(f"D + {k * nn}" for k in range(4))
    if key == "torque":
        body = f"""\
  if ((status = {td}(q, dq, v, a, theta, {d})) != 0) return status;
  for (k = 0; k < 4; ++k) {put}(res[k], {n}, 0, D + k * {nn}, 0, {n}, {n});
  if (res[4]) {{
    if ((status = {reg}(q, dq, v, a, Y)) != 0) return status;
    {put}(res[4], {n}, 0, Y, 0, {n}, {p});
  }}
"""
    elif key == "forward_dynamics":
        body = f"""\
  if ((status = {name}_forward_dynamics_derivatives(q, dq, tau, theta, ddq, D, D + {nn},
                                                    D + {2 * nn})) != 0) return status;
  for (k = 0; k < 3; ++k) {put}(res[k], {n}, 0, D + k * {nn}, 0, {n}, {n});
  if (res[3]) {{ /* d ddq / d theta = -M^-1 Y(q, dq, dq, ddq), M^-1 = d ddq / d tau */
    if ((status = {reg}(q, dq, dq, ddq, Y)) != 0) return status;
    for (i = 0; i < {n}; ++i)
      for (k = 0; k < {p}; ++k) {{
        double s = 0.0;
        for (j = 0; j < {n}; ++j) s -= D[{2 * nn} + i * {n} + j] * Y[j * {p} + k];
        T[i * {p} + k] = s;
      }}
    {put}(res[3], {n}, 0, T, 0, {n}, {p});
  }}
"""
    elif key == "gravity":
        body = f"""\
  if ((status = {td}(q, z, z, z, theta, {d})) != 0) return status;
  {put}(res[0], {n}, 0, D, 0, {n}, {n});
  if (res[1]) {{
    if ((status = {reg}(q, z, z, z, Y)) != 0) return status;
    {put}(res[1], {n}, 0, Y, 0, {n}, {p});
  }}
"""
    elif key in ("mass_matrix", "coriolis"):
        # M e_j = tau(q, 0, 0, e_j) - tau(q, 0, 0, 0); C e_j = tau(q, dq, e_j, 0) - tau(q, dq, 0, 0)
        dq, va, th = ("z", "z, e", 1) if key == "mass_matrix" else ("dq", "e, z", 2)
        dq_block = (
            ""
            if key == "mass_matrix"
            else (f"    {put}(res[1], {nn}, {n} * j, D + {nn}, D0 + {nn}, {n}, {n});\n")
        )
        body = f"""\
  if ((status = {td}(q, {dq}, z, z, theta, {d0})) != 0) return status;
  if (res[{th}] && (status = {reg}(q, {dq}, z, z, Y0)) != 0) return status;
  for (j = 0; j < {n}; ++j) {{
    e[j] = 1.0;
    if ((status = {td}(q, {dq}, {va}, theta, {d})) != 0) return status;
    {put}(res[0], {nn}, {n} * j, D, D0, {n}, {n});
{dq_block}    if (res[{th}]) {{
      if ((status = {reg}(q, {dq}, {va}, Y)) != 0) return status;
      {put}(res[{th}], {nn}, {n} * j, Y, Y0, {n}, {p});
    }}
    e[j] = 0.0;
  }}
"""
    elif key == "regressor":
        body = f"""\
  for (j = 0; j < {p}; ++j) {{ /* column j of Y is tau(q, dq, v, a) at theta = e_j */
    t[j] = 1.0;
    if ((status = {td}(q, dq, v, a, t, {d})) != 0) return status;
    for (k = 0; k < 4; ++k) {put}(res[k], {np_}, {n} * j, D + k * {nn}, 0, {n}, {n});
    t[j] = 0.0;
  }}
"""
    elif key == "regressor_transpose":
        body = f"""\
  for (j = 0; j < {p}; ++j) {{ /* row j of d(Y^T r)/dx is r^T d tau/dx at theta = e_j */
    t[j] = 1.0;
    if ((status = {td}(q, dq, v, a, t, {d})) != 0) return status;
    for (k = 0; k < 4; ++k)
      for (c = 0; c < {n}; ++c) {{
        double s = 0.0;
        for (i = 0; i < {n}; ++i) s += r[i] * D[k * {nn} + i * {n} + c];
        W[k * {np_} + j * {n} + c] = s;
      }}
    t[j] = 0.0;
  }}
  for (k = 0; k < 4; ++k) {put}(res[k], {p}, 0, W + k * {np_}, 0, {p}, {n});
  if (res[4]) {{ /* d(Y^T r)/dr = Y^T */
    if ((status = {reg}(q, dq, v, a, Y)) != 0) return status;
    for (i = 0; i < {n}; ++i)
      for (j = 0; j < {p}; ++j) W[{4 * np_} + j * {n} + i] = Y[i * {p} + j];
    {put}(res[4], {p}, 0, W + {4 * np_}, 0, {p}, {n});
  }}
"""
    else:  # pragma: no cover - the registry's jacobian rows are the keys above
        raise ValueError(f"no Jacobian composition for {key}")
    z_len = max(n, p)
    layout = [
        ("z", z_len),
        ("e", n),
        ("t", p),
        ("D0", 4 * nn),
        ("D", 4 * nn),
        ("Y0", np_),
        ("Y", np_),
        ("T", np_),
        ("ddq", n),
        ("W", 5 * np_),
    ]
    pointers, offset = [], 0
    for var, size in layout:
        if var in _USES[key]:
            pointers.append(f"*{var} = w + {offset}")
        offset += size
    loops = {
        "torque": "k",
        "forward_dynamics": "j, k",
        "gravity": "",
        "mass_matrix": "j",
        "coriolis": "j",
        "regressor": "j, k",
        "regressor_transpose": "j, k, c",
    }[key]
    decl = f"  int i, {loops + ', ' if loops else ''}status;\n"
    zero_fill = f"  for (i = 0; i < {z_len + n + p}; ++i) w[i] = 0.0; /* z, e and t */\n"
    return (
        f"/* CasADi's Jacobian of {key} (derive/casadi_api.py): dense blocks "
        f"d {key} / d({', '.join(ins)}). */\n"
        f"int {fn}(const double **arg, double **res, {CASADI_INT} *iw, double *w, int mem)\n"
        f"{{\n  double {', '.join(pointers)};\n{decl}{inputs}"
        "  (void)iw;\n  (void)mem;\n" + zero_fill + body + "  return 0;\n}\n"
    )
