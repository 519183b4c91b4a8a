"""The two entry points emitted other than as one symbolic Function: the regressor as C
loops over the tree's (ancestor, body) pairs, and the forward dynamics composed in C."""

from __future__ import annotations

from . import cemit, regressor_loops
from .cemit import Block, emit, emit_function, static, with_cse
from .errors import OptionError
from .floating import quaternion_check_c
from .forward import NOT_PD_STATUS
from .options import check_regressor_form
from .regressor import SymbolicModel

LOOP_INSTRUCTIONS = 10000
"""``--regressor-form auto`` emits the regressor as loops above this many CasADi instructions
of its unrolled form (docs/performance.md, "Regressor loops")."""


def regressor_loops_chosen(model: SymbolicModel, form: str = "auto") -> bool:
    """Whether ``NAME_regressor`` is emitted as loops (:mod:`derive.regressor_loops`).

    ``auto``: where the loop form applies and the unrolled regressor has more than
    :data:`LOOP_INSTRUCTIONS` CasADi instructions.

    Raises:
        OptionError: ``form`` is not a choice, or ``loops`` for a model it cannot serve.
    """
    form = check_regressor_form(form, "--regressor-form")
    if form == "unrolled":
        return False
    fits = regressor_loops.applies(model.tree, model.coupling is not None)
    if form == "loops" and not fits:
        raise OptionError(
            "--regressor-form",
            form,
            "the loop form needs independent mimic "
            "joints (their coupled Y is projected); use auto or unrolled",
        )
    return fits and (form == "loops" or model.regressor.n_instructions() > LOOP_INSTRUCTIONS)


def regressor_loops_c(
    model: SymbolicModel, name: str, key: str, args: list[str], doc: str
) -> tuple[str, str, list[Block]]:
    """``NAME_<key>`` (the regressor) as loops: the symbolic per-body part (blocks if long)
    and the C kernel over the pairs."""
    c_name = f"{name}__rl_bodies"
    _, bodies, blocks = emit(
        with_cse(model.regressor_bodies),
        c_name,
        args,
        ["B"],
        "per body: pose in the parent's frame and body regressor (NAME_regressor's loops)",
        cemit.SPLIT_INSTRUCTIONS,
    )
    proto, kernel = regressor_loops.kernel_c(
        model.tree,
        name,
        doc,
        c_name,
        model.friction,
        model.coulomb_width,
        columns=None if model.base is None else list(model.base.columns),
        prologue=quaternion_check_c() if model.tree.floating else "",
        key=key,
    )
    return proto, f"{bodies}\n{kernel}", blocks


def forward_dynamics_c(
    model: SymbolicModel,
    name: str,
    key: str,
    doc: str,
    prologue: str = "",
    mass: str = "mass_matrix",
    torque: str = "torque",
) -> tuple[str, str]:
    """``NAME_<key>`` (q̈) composed of M (``NAME_<mass>``, or a static composite-body M where
    that is ∂τ/∂a: ``SymbolicModel.factored_mass_matrix``), ``NAME_<torque>`` (C q̇ + G +
    friction at v = q̇, a = 0) and the tree-sparse LTDL solve
    (``SymbolicModel.ltdl_solve``), emitted as a static helper.

    The fused SX expression runs faster (UR5: 3,951 instead of about 5,700 instructions) but
    compiles in about as long as M and τ together; composed, the default pipeline's compile
    time does not grow (docs/performance.md, "Forward dynamics").
    """
    n = model.nv
    solve_proto, solve_def = emit_function(
        with_cse(model.ltdl_solve),
        f"{name}__ltdl_solve",
        ["M", "b"],
        ["x", "D"],
        "x = M^-1 b, M = L^T D L in the tree's sparsity; D the pivots",
    )
    solve_def = static(solve_proto, solve_def)
    m_fn = f"{name}_{mass}"
    if model.factored_mass_matrix is not None:  # composite bodies: Panda 1,041 against 3,122
        m_fn = f"{name}__factored_mass_matrix"
        m_proto, m_def = emit_function(
            with_cse(model.factored_mass_matrix),
            m_fn,
            ["q", "theta"],
            ["M"],
            "M(q, theta) by composite rigid bodies, for the forward dynamics",
        )
        solve_def = static(m_proto, m_def) + "\n" + solve_def
    args = "const double *q, const double *dq, const double *tau, const double *theta"
    proto = f"int {name}_{key}({args}, double *ddq)"
    body = (
        f"/* {doc} */\n{proto}\n{{\n"
        f"  double M[{n * n}], zero[{n}], b[{n}], x[{n}], D[{n}];\n  int i;\n"
        "  if (!q || !dq || !tau || !theta || !ddq) return -1;\n"
        + (f"{prologue}\n" if prologue else "")
        + f"  for (i = 0; i < {n}; ++i) zero[i] = 0.0;\n"
        f"  if ({m_fn}(q, theta, M) != 0 ||\n"
        f"      {name}_{torque}(q, dq, dq, zero, theta, b) != 0) return -1;\n"
        f"  for (i = 0; i < {n}; ++i) b[i] = tau[i] - b[i];\n"
        f"  if ({name}__ltdl_solve(M, b, x, D) != 0) return -1;\n"
        "  /* M not positive definite (a NaN pivot too): no q-double-dot */\n"
        f"  for (i = 0; i < {n}; ++i) if (!(D[i] > 0.0)) return {NOT_PD_STATUS};\n"
        f"  for (i = 0; i < {n}; ++i) ddq[i] = x[i];\n  return 0;\n}}\n"
    )
    return proto, solve_def + "\n" + body
