"""C99 from a CasADi SX Function's instruction list.

CasADi does the symbolic work (folding, common subexpressions, register allocation of its
work vector); this module prints that straight-line algorithm as one plain C function with
dense, row-major outputs. CasADi's own code generator is not used for the shipped files:
its output keeps unused parameters and per-element null checks, which fail
``-Wall -Wextra -Werror -pedantic`` and cost time, and it cannot emit the plain API.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

_BINARY = {
    ca.OP_ADD: "{0} + {1}",
    ca.OP_SUB: "{0} - {1}",
    ca.OP_MUL: "{0} * {1}",
    ca.OP_DIV: "{0} / {1}",
    ca.OP_POW: "pow({0}, {1})",
    ca.OP_CONSTPOW: "pow({0}, {1})",
    ca.OP_ATAN2: "atan2({0}, {1})",
    ca.OP_FMIN: "fmin({0}, {1})",
    ca.OP_FMAX: "fmax({0}, {1})",
    ca.OP_COPYSIGN: "copysign({0}, {1})",
    # the controllers' branches (controller.laws): a comparison is 0.0 or 1.0, and
    # if_else_zero(c, x) selects, so a NaN in the branch not taken does not leak
    ca.OP_LT: "(double)({0} < {1})",
    ca.OP_LE: "(double)({0} <= {1})",
    ca.OP_EQ: "(double)({0} == {1})",
    ca.OP_NE: "(double)({0} != {1})",
    ca.OP_AND: "(double)({0} != 0.0 && {1} != 0.0)",
    ca.OP_OR: "(double)({0} != 0.0 || {1} != 0.0)",
    ca.OP_IF_ELSE_ZERO: "({0} != 0.0 ? {1} : 0.0)",
}
_UNARY = {
    ca.OP_ASSIGN: "{0}",
    ca.OP_NEG: "-{0}",
    ca.OP_SQ: "{0} * {0}",
    ca.OP_TWICE: "2.0 * {0}",
    ca.OP_INV: "1.0 / {0}",
    ca.OP_SIN: "sin({0})",
    ca.OP_COS: "cos({0})",
    ca.OP_TAN: "tan({0})",
    ca.OP_SQRT: "sqrt({0})",
    ca.OP_EXP: "exp({0})",
    ca.OP_LOG: "log({0})",
    ca.OP_FABS: "fabs({0})",
    ca.OP_TANH: "tanh({0})",
    ca.OP_SIGN: "(({0} > 0.0) - ({0} < 0.0))",
    ca.OP_NOT: "(double)({0} == 0.0)",
}


def c_double(x: float) -> str:
    """A double literal that reads back to exactly ``x`` (the shortest such decimal)."""
    if not np.isfinite(x):
        raise ValueError(f"non-finite constant {x!r} in a generated expression")
    text = repr(float(x))
    return text if ("." in text or "e" in text) else text + ".0"


def emit_function(
    fn: ca.Function,
    c_name: str,
    arg_names: list[str],
    out_names: list[str],
    doc: str,
    prologue: str = "",
) -> tuple[str, str]:
    """Print a C function computing ``fn``; every output dense and row-major.

    Args:
        fn: an SX Function with dense-column inputs.
        c_name: the C identifier of the function.
        arg_names: C names of the inputs (``const double *``), one per input of ``fn``.
        out_names: C names of the outputs (``double *``), one per output of ``fn``.
        doc: one-line comment placed above the function.
        prologue: C statements run after the NULL checks, before anything is written
            (e.g. the free-flyer's quaternion check, which returns a status).

    Returns:
        The declaration (prototype without ``;``) and the definition.
    """
    params = [f"const double *{a}" for a in arg_names] + [f"double *{o}" for o in out_names]
    proto = f"int {c_name}({', '.join(params)})"
    body: list[str] = []
    nw = fn.sz_w()
    if nw:
        body.append("  double " + ", ".join(f"w{k}" for k in range(nw)) + ";")
    checks = " || ".join(f"!{x}" for x in arg_names + out_names)
    body.append(f"  if ({checks}) return -1;")
    if prologue:
        body.append(prologue)
    out_pos = [_row_major_positions(fn.sparsity_out(i)) for i in range(fn.n_out())]
    for i, name in enumerate(out_names):
        body.extend(_zero_fill(name, out_pos[i], fn.size1_out(i) * fn.size2_out(i)))
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        ins = fn.instruction_input(k)
        outs = fn.instruction_output(k)
        if op == ca.OP_INPUT:
            body.append(f"  w{outs[0]} = {arg_names[ins[0]]}[{ins[1]}];")
        elif op == ca.OP_OUTPUT:
            body.append(f"  {out_names[outs[0]]}[{out_pos[outs[0]][outs[1]]}] = w{ins[0]};")
        elif op == ca.OP_CONST:
            body.append(f"  w{outs[0]} = {c_double(fn.instruction_constant(k))};")
        elif op in _BINARY:
            expr = _BINARY[op].format(f"w{ins[0]}", f"w{ins[1]}")
            body.append(f"  w{outs[0]} = {expr};")
        elif op in _UNARY:
            body.append(f"  w{outs[0]} = {_UNARY[op].format(f'w{ins[0]}')};")
        else:
            raise NotImplementedError(f"CasADi operation {op} has no C translation")
    body.append("  return 0;")
    definition = f"/* {doc} */\n{proto}\n{{\n" + "\n".join(body) + "\n}\n"
    return proto, definition


@dataclass(frozen=True)
class Block:
    """One piece of a function split by :func:`emit_blocks`.

    Attributes:
        proto: its prototype (no ``;``), external linkage so that gcc does not inline it.
        definition: its C text.
        cost: its instruction count (what its compile time grows with).
    """

    proto: str
    definition: str
    cost: int


def emit_blocks(
    fn: ca.Function,
    c_name: str,
    arg_names: list[str],
    out_names: list[str],
    doc: str,
    block: int,
    prologue: str = "",
) -> tuple[str, str, list[Block]]:
    """Print ``fn`` as blocks of at most ``block`` instructions and a function calling them.

    gcc's time on one straight-line function grows faster than its length (its alias
    walks, dead-store elimination and scheduling look across the whole basic block), so a
    very large expression compiles much faster as a sequence of functions: each block
    keeps CasADi's work values in local variables and exchanges only the values that cross
    a block boundary through a work array ``w`` of the caller (docs/performance.md,
    "Large trees"). The blocks are ``void c_name__k(...)`` taking only the inputs and
    outputs they use.

    ``prologue`` is run by the caller after its NULL checks, as in :func:`emit_function`.

    Returns:
        The caller's prototype (no ``;``), the caller's definition, and the blocks in call
        order.
    """
    out_pos = [_row_major_positions(fn.sparsity_out(i)) for i in range(fn.n_out())]
    n_ins = fn.n_instructions()
    pieces = []
    for start in range(0, n_ins, block):
        lines: list[str] = []
        live_in: set[int] = set()
        defined: set[int] = set()
        used: set[str] = set()
        for k in range(start, min(n_ins, start + block)):
            line, reads, writes, pointer = _statement(fn, k, arg_names, out_names, out_pos)
            live_in.update(r for r in reads if r not in defined)
            defined.update(writes)
            if pointer:
                used.add(pointer)
            lines.append(line)
        pieces.append((lines, live_in, defined, used, min(n_ins, start + block) - start))
    live_out: list[set[int]] = [set()] * len(pieces)
    live: set[int] = set()
    for i in reversed(range(len(pieces))):
        _, live_in, defined, _, _ = pieces[i]
        live_out[i] = defined & live
        live = live_in | (live - defined)
    blocks, calls, any_shared = [], [], False
    for i, (lines, live_in, defined, used, cost) in enumerate(pieces):
        ins = [a for a in arg_names if a in used]
        outs = [o for o in out_names if o in used]
        shared = ["w"] if live_in or live_out[i] else []
        any_shared = any_shared or bool(shared)
        params = (
            [f"const double *{a}" for a in ins]
            + [f"double *{s}" for s in shared]
            + [f"double *{o}" for o in outs]
        )
        proto = f"void {c_name}__{i}({', '.join(params) or 'void'})"
        body = []
        if defined or live_in:
            body.append("  double " + ", ".join(f"w{x}" for x in sorted(live_in | defined)) + ";")
        body += [f"  w{x} = w[{x}];" for x in sorted(live_in)]
        body += lines
        body += [f"  w[{x}] = w{x};" for x in sorted(live_out[i])]
        blocks.append(
            Block(
                proto, f"/* {c_name}, block {i} */\n{proto}\n{{\n" + "\n".join(body) + "\n}\n", cost
            )
        )
        calls.append(f"  {c_name}__{i}({', '.join(ins + shared + outs)});")
    params = [f"const double *{a}" for a in arg_names] + [f"double *{o}" for o in out_names]
    proto = f"int {c_name}({', '.join(params)})"
    body = []
    if any_shared:
        body.append(f"  double w[{max(fn.sz_w(), 1)}];")
    checks = " || ".join(f"!{x}" for x in arg_names + out_names)
    body.append(f"  if ({checks}) return -1;")
    if prologue:
        body.append(prologue)
    for i, name in enumerate(out_names):
        body.extend(_zero_fill(name, out_pos[i], fn.size1_out(i) * fn.size2_out(i), unroll=_UNROLL))
    body += calls
    body.append("  return 0;")
    return proto, f"/* {doc} */\n{proto}\n{{\n" + "\n".join(body) + "\n}\n", blocks


def _statement(
    fn: ca.Function, k: int, arg_names: list[str], out_names: list[str], out_pos: list[list[int]]
) -> tuple[str, list[int], list[int], str | None]:
    """Instruction ``k`` as C: (line, work slots read, slots written, argument used)."""
    op = fn.instruction_id(k)
    ins = fn.instruction_input(k)
    outs = fn.instruction_output(k)
    if op == ca.OP_INPUT:
        return f"  w{outs[0]} = {arg_names[ins[0]]}[{ins[1]}];", [], [outs[0]], arg_names[ins[0]]
    if op == ca.OP_OUTPUT:
        return (
            f"  {out_names[outs[0]]}[{out_pos[outs[0]][outs[1]]}] = w{ins[0]};",
            [ins[0]],
            [],
            out_names[outs[0]],
        )
    if op == ca.OP_CONST:
        return f"  w{outs[0]} = {c_double(fn.instruction_constant(k))};", [], [outs[0]], None
    if op in _BINARY:
        expr = _BINARY[op].format(f"w{ins[0]}", f"w{ins[1]}")
        return f"  w{outs[0]} = {expr};", [ins[0], ins[1]], [outs[0]], None
    if op in _UNARY:
        return f"  w{outs[0]} = {_UNARY[op].format(f'w{ins[0]}')};", [ins[0]], [outs[0]], None
    raise NotImplementedError(f"CasADi operation {op} has no C translation")


def _row_major_positions(sp: ca.Sparsity) -> list[int]:
    """Row-major flat index of each structural non-zero (CasADi stores column-major)."""
    rows, cols = sp.get_triplet()
    n_cols = sp.size2()
    return [r * n_cols + c for r, c in zip(rows, cols, strict=True)]


_UNROLL = 8
"""Stores per iteration of the zero-fill loops of split functions: they are compiled at
-O1, which neither vectorizes a loop nor turns it into ``memset``, so a plain loop costs three
instructions per entry (Talos reduced's regressor: 70,000 instead of 45,000)."""


def _zero_fill(name: str, nonzeros: list[int], size: int, unroll: int = 1) -> list[str]:
    """Statements that zero the structurally zero entries of an output, in runs; with
    ``unroll`` > 1 long runs are loops of that many stores per iteration."""
    is_nz = np.zeros(size, dtype=bool)
    is_nz[nonzeros] = True
    lines: list[str] = []
    k = 0
    while k < size:
        if is_nz[k]:
            k += 1
            continue
        start = k
        while k < size and not is_nz[k]:
            k += 1
        if k - start <= 2 or (unroll > 1 and k - start < 2 * unroll):
            lines.extend(f"  {name}[{j}] = 0.0;" for j in range(start, k))
        elif unroll > 1:
            end = start + (k - start) // unroll * unroll
            stores = " ".join(f"{name}[k + {u}] = 0.0;" for u in range(unroll))
            lines.append(
                f"  {{ int k; for (k = {start}; k < {end}; k += {unroll}) {{ {stores} }} }}"
            )
            lines.extend(f"  {name}[{j}] = 0.0;" for j in range(end, k))
        else:
            lines.append(f"  {{ int k; for (k = {start}; k < {k}; ++k) {name}[k] = 0.0; }}")
    return lines


_COMMUTATIVE = frozenset((ca.OP_ADD, ca.OP_MUL))


def canonicalize(fn: ca.Function) -> ca.Function:
    """Rebuild an SX Function with hash-consing that treats a + b, b + a (and a b, b a) alike.

    CasADi's common-subexpression elimination compares operands in order, so the
    products that the Christoffel-consistent body force forms in both orders survive it.
    Values are numbered by the instruction that made them, so the result is deterministic.
    """
    ins = fn.sx_in()
    slot: dict[int, tuple[int, ca.SX]] = {}  # work slot -> (value number, expression)
    table: dict[tuple[object, ...], tuple[int, ca.SX]] = {}
    outs = [ca.SX.zeros(fn.sparsity_out(i)) for i in range(fn.n_out())]
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        i_args = fn.instruction_input(k)
        o_args = fn.instruction_output(k)
        if op == ca.OP_OUTPUT:
            outs[o_args[0]].nz[o_args[1]] = slot[i_args[0]][1]
            continue
        key: tuple[object, ...]
        if op == ca.OP_INPUT:
            key = ("in", i_args[0], i_args[1])
        elif op == ca.OP_CONST:
            key = ("const", fn.instruction_constant(k))
        else:
            operands = [slot[w][0] for w in i_args[: 2 if op in _BINARY else 1]]
            if op in _COMMUTATIVE:
                operands.sort()
            key = (op, *operands)
        if key not in table:
            table[key] = (k, _apply(op, key, ins, i_args, slot, fn, k))
        slot[o_args[0]] = table[key]
    return ca.Function(fn.name(), ins, outs, fn.name_in(), fn.name_out())


def _apply(
    op: int,
    key: tuple[object, ...],
    ins: list[ca.SX],
    i_args: list[int],
    slot: dict[int, tuple[int, ca.SX]],
    fn: ca.Function,
    k: int,
) -> ca.SX:
    if op == ca.OP_INPUT:
        return ins[i_args[0]].nz[i_args[1]]
    if op == ca.OP_CONST:
        return ca.SX(fn.instruction_constant(k))
    args = [slot[w][1] for w in i_args[: 2 if op in _BINARY else 1]]
    return ca.SX.binary(op, *args) if op in _BINARY else ca.SX.unary(op, args[0])


SPLIT_INSTRUCTIONS = 5000
"""Functions longer than this (in CasADi instructions) are emitted as blocks
(:func:`emit_blocks`); arm3, UR5 and Panda stay below it."""
DERIVATIVE_SPLIT_INSTRUCTIONS = 15000
"""The split threshold of the ``--derivatives`` entry points: asked for, they may cost
compile time for speed; Panda's (6,889–13,861 instructions) stay whole functions, 10–35 %
faster than in blocks (docs/performance.md, "Exact derivatives")."""
BLOCK_INSTRUCTIONS = 150
"""Instructions per block of a split function (docs/performance.md, "Large trees")."""


def emit(
    fn: ca.Function,
    c_name: str,
    args: list[str],
    outs: list[str],
    doc: str,
    limit: int = SPLIT_INSTRUCTIONS,
    prologue: str = "",
) -> tuple[str, str, list[Block]]:
    """(prototype, definition, blocks) of ``fn``: one function, or blocks above ``limit``
    CasADi instructions (docs/performance.md, "Large trees")."""
    if fn.n_instructions() > limit:
        return emit_blocks(
            sparse_outputs(fn), c_name, args, outs, doc, BLOCK_INSTRUCTIONS, prologue=prologue
        )
    return (*emit_function(fn, c_name, args, outs, doc, prologue=prologue), [])


def static(proto: str, definition: str) -> str:
    """An emitted definition made ``static`` (a helper of one entry point, not exported)."""
    return definition.replace(f"*/\n{proto}\n", f"*/\nstatic {proto}\n", 1)


def sparse_outputs(fn: ca.Function) -> ca.Function:
    """The same Function with its exactly-zero outputs structural (``ca.sparsify``).

    The regressor is dense in CasADi (``SX.zeros``) but Y[j, block i] is 0 unless joint j
    is an ancestor of body i: Talos full's Y has 19,360 entries, most of them 0, each an
    output instruction. Structural zeros are written by the caller's zero-fill loops
    instead (:func:`emit_blocks`), so the compiler sees far fewer statements.
    """
    ins = fn.sx_in()
    outs = [ca.sparsify(o) for o in fn.call(ins)]
    return ca.Function(fn.name(), ins, outs, fn.name_in(), fn.name_out())


def with_cse(fn: ca.Function) -> ca.Function:
    """The same Function with common subexpressions eliminated, commutative ones included
    (:func:`canonicalize` between two passes of CasADi's ``cse``)."""

    def cse(f: ca.Function) -> ca.Function:
        ins = f.sx_in()
        return ca.Function(f.name(), ins, ca.cse(f.call(ins)), f.name_in(), f.name_out())

    return cse(canonicalize(cse(fn)))
