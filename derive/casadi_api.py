"""CasADi's external-function entry points beside the plain C API.

For each plain function ``NAME_key`` the generated C also defines ``NAME_key_casadi`` and
the query functions that ``casadi.external("NAME_key_casadi", library)`` looks up
(``_n_in``, ``_n_out``, ``_sparsity_in``, ``_sparsity_out``, ``_name_in``, ``_name_out``,
``_work``), so the generated dynamics can be called inside CasADi expressions. The wrapper
writes the plain function's row-major result into CasADi's work vector and copies it out
column-major (CasADi's layout); a NULL input (CasADi's "all zeros") is read as zeros.
"""

from __future__ import annotations

CASADI_INT = "long long int"
"""CasADi's default ``casadi_int``."""


def casadi_entry_points(name: str, shapes: dict[str, tuple[list[str], list[int], tuple]]
                        ) -> tuple[str, dict[str, str]]:
    """C definitions of the CasADi entry points.

    Args:
        name: the model's C identifier.
        shapes: key -> (input names, input lengths, (rows, cols) of the output).

    Returns:
        The C text and the map key -> CasADi function name.
    """
    ci = CASADI_INT
    sparsities: dict[tuple[int, int], str] = {}
    blocks, symbols = [], {}
    for key, (ins, lengths, (rows, cols)) in shapes.items():
        for dims in [(n, 1) for n in lengths] + [(rows, cols)]:
            sparsities.setdefault(dims, f"{name}__sp_{dims[0]}x{dims[1]}")
        fn = f"{name}_{key}_casadi"
        symbols[key] = fn
        zeros = max(lengths)
        args = ", ".join(f"arg[{i}] ? arg[{i}] : z" for i in range(len(ins)))
        sp_in = "\n".join(f"    case {i}: return {sparsities[(n, 1)]};"
                          for i, n in enumerate(lengths))
        names_in = "\n".join(f'    case {i}: return "{s}";' for i, s in enumerate(ins))
        blocks.append(f"""\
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
{ci} {fn}_n_in(void) {{ return {len(ins)}; }}
{ci} {fn}_n_out(void) {{ return 1; }}
const {ci} *{fn}_sparsity_in({ci} i)
{{
  switch (i) {{
{sp_in}
    default: return 0;
  }}
}}
const {ci} *{fn}_sparsity_out({ci} i) {{ return i == 0 ? {sparsities[(rows, cols)]} : 0; }}
const char *{fn}_name_in({ci} i)
{{
  switch (i) {{
{names_in}
    default: return 0;
  }}
}}
const char *{fn}_name_out({ci} i) {{ return i == 0 ? "{key}" : 0; }}
int {fn}_work({ci} *sz_arg, {ci} *sz_res, {ci} *sz_iw, {ci} *sz_w)
{{
  if (sz_arg) *sz_arg = {len(ins)};
  if (sz_res) *sz_res = 1;
  if (sz_iw) *sz_iw = 0;
  if (sz_w) *sz_w = {rows * cols + zeros};
  return 0;
}}
""")
    # CasADi's dense sparsity pattern in compact form: {rows, cols, 1}.
    patterns = "".join(f"static const {ci} {var}[3] = {{{r}, {c}, 1}};\n"
                       for (r, c), var in sorted(sparsities.items()))
    text = ("/* CasADi external entry points (see derive/casadi_api.py). */\n" + patterns +
            "\n" + "\n".join(blocks))
    return text, symbols
