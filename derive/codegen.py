"""Generated C files and manifest for one robot, written atomically.

``DIR/NAME/`` holds ``NAME.h`` (the plain C API), ``NAME.c`` (self-contained C99) and
``manifest.json`` (a :class:`derive.manifest.Manifest`: joints, parameters, layouts, input
hash, tool versions, the sha256 of every other file). Identifiers in
the C come only from NAME; URDF names appear only in the manifest. The files are a pure
function of the URDF's bytes and the options: no timestamps, no absolute paths.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import re
from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import regressor_loops
from .casadi_api import casadi_entry_points
from .cemit import Block, canonicalize, emit_blocks, emit_function
from .errors import OptionError
from .floating import QUAT_STATUS, quaternion_check_c
from .forward import NOT_PD_STATUS, ltdl_solve_function
from .manifest import MANIFEST_FILE, Manifest
from .options import check_regressor_form
from .regressor import SymbolicModel

_C_KEYWORDS = frozenset((
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else",
    "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long", "register",
    "restrict", "return", "short", "signed", "sizeof", "static", "struct", "switch", "typedef",
    "union", "unsigned", "void", "volatile", "while", "_Bool", "_Complex", "_Imaginary",
))
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,62}")

API_ARGS = {
    "regressor": (["q", "dq", "v", "a"], ["Y"]),
    "mass_matrix": (["q", "theta"], ["M"]),
    "coriolis": (["q", "dq", "theta"], ["C"]),
    "gravity": (["q", "theta"], ["G"]),
    "torque": (["q", "dq", "v", "a", "theta"], ["tau"]),
    "regressor_transpose": (["q", "dq", "v", "a", "r"], ["Ytr"]),
    "forward_dynamics": (["q", "dq", "tau", "theta"], ["ddq"]),
    "torque_derivatives": (["q", "dq", "v", "a", "theta"],
                           ["dtau_dq", "dtau_ddq", "dtau_dv", "dtau_da"]),
    "rnea_derivatives": (["q", "dq", "ddq", "theta"], ["dtau_dq", "dtau_ddq", "M"]),
    "forward_dynamics_derivatives": (["q", "dq", "tau", "theta"],
                                     ["ddq", "ddq_dq", "ddq_ddq", "ddq_dtau"]),
}
"""C arguments of each entry point: inputs (``const double *``), outputs (``double *``)."""
DERIVATIVE_KEYS = ("torque_derivatives", "rnea_derivatives", "forward_dynamics_derivatives")
"""Entry points generated only with ``--derivatives``."""


def api_keys(derivatives: bool) -> list[str]:
    """The entry points of a folder derived with or without ``--derivatives``."""
    return [k for k in API_ARGS if derivatives or k not in DERIVATIVE_KEYS]


def _output_shapes(key: str, n: int, p: int) -> list[tuple[int, ...]]:
    """Shape of each output of an entry point: a vector is (n,), a matrix (rows, cols)."""
    if key == "regressor":
        return [(n, p)]
    if key == "regressor_transpose":
        return [(p,)]
    if key in ("mass_matrix", "coriolis"):
        return [(n, n)]
    if key == "torque_derivatives":
        return [(n, n)] * 4
    if key == "rnea_derivatives":
        return [(n, n)] * 3
    if key == "forward_dynamics_derivatives":
        return [(n,)] + [(n, n)] * 3
    return [(n,)]


def _output_shape(key: str, n: int, p: int) -> tuple[int, int]:
    """(rows, cols) of a single-output entry point; a vector is (n, 1)."""
    shape = _output_shapes(key, n, p)[0]
    return (shape[0], shape[1] if len(shape) > 1 else 1)


BATCH_KEY = "regressor_batch"
"""The batch entry point: ``NAME_regressor`` over N samples (see :func:`_batch_entry`)."""


STREAM_MIN_DOUBLES = 1 << 20
"""A batch call writes Y with non-temporal (streaming) stores when it has more doubles than
this (8 MiB, twice the L2 here): a W that large goes to memory anyway, and streaming skips
the read-for-ownership of every line (docs/identification.md, "Batch regressor")."""

STREAM_MAX_SAMPLE = 4096
"""Doubles of one sample's Y up to which it is built in a stack buffer and streamed out
(32 KiB: L1-resident, and small for a thread's stack); larger models write directly."""


def _batch_entry(name: str, n: int, p: int, nq: int | None = None) -> tuple[str, str]:
    """Prototype and definition of ``NAME_regressor_batch``, a loop around ``NAME_regressor``.

    Sample k reads ``q + k nq`` and ``dq + k n`` (likewise v, a: (N, n) row-major) and writes
    ``Y + k n p`` (Y: (N, n, p) row-major, i.e. the N regressors stacked into an (N n, p)
    matrix). nq is n unless the base floats. Above :data:`STREAM_MIN_DOUBLES` of output,
    each sample's Y is built in a stack buffer and copied out with SSE2 streaming stores
    (x86-64; elsewhere ``memcpy``); the values are the same either way.
    """
    nq = n if nq is None else nq
    m = n * p
    q_at = "q + i" if nq == n else f"q + k * {nq}u"
    proto = (f"int {name}_{BATCH_KEY}(size_t N, const double *q, const double *dq, "
             "const double *v, const double *a, double *Y)")

    def loop(dest: str, after: str = "", pad: str = "  ") -> str:
        """The loop over the samples, indented by ``pad``; ``after`` runs after each call."""
        body = ([f"if ({name}_regressor(q + i, dq + i, v + i, a + i, {dest})) return -1;"]
                if nq == n else  # the status tells a bad quaternion from a NULL pointer
                [f"const int s = {name}_regressor({q_at}, dq + i, v + i, a + i, {dest});",
                 "if (s) return s;"])
        lines = [f"const size_t i = k * {n}u;", *body, *([after] if after else [])]
        return (f"{pad}for (k = 0; k < N; ++k) {{\n"
                + "".join(f"{pad}  {x}\n" for x in lines) + f"{pad}}}\n")

    stream = ""
    helper = ""
    if m <= STREAM_MAX_SAMPLE:
        helper = (
            f"/* dst[0..m) = src[0..m) with streaming stores (no read-for-ownership of dst). */\n"
            f"static void {name}__stream(double *dst, const double *src, size_t m)\n{{\n"
            "#if defined(__SSE2__)\n"
            "  size_t j = 0;\n"
            "  if (((uintptr_t)dst & 15u) != 0) { dst[0] = src[0]; j = 1; }\n"
            "  for (; j + 2 <= m; j += 2) _mm_stream_pd(dst + j, _mm_loadu_pd(src + j));\n"
            "  for (; j < m; ++j) dst[j] = src[j];\n"
            "#else\n"
            "  memcpy(dst, src, m * sizeof(double));\n"
            "#endif\n}\n\n")
        stream = (
            f"  if (N > {STREAM_MIN_DOUBLES}u / {m}u) {{ /* larger than the caches: stream */\n"
            f"    double y[{m}];\n"
            + loop("y", f"{name}__stream(Y + i * {p}u, y, {m}u);", pad="    ")
            + "#if defined(__SSE2__)\n    _mm_sfence();\n#endif\n    return 0;\n  }\n")
    definition = (
        f"{helper}/* Y(q, dq, v, a) for N samples: inputs (N, {n}), Y (N, {n}, {p}), "
        f"row-major. */\n{proto}\n{{\n  size_t k;\n"
        "  if (N == 0) return 0;\n"
        "  if (!q || !dq || !v || !a || !Y) return -1;\n"
        + stream + loop(f"Y + i * {p}u") + "  return 0;\n}\n")
    return proto, definition


def _input_size(arg: str, n: int, p: int, nq: int | None = None) -> int:
    """Doubles of one C input: θ has p, q has nq (n unless the base floats), the rest n."""
    if arg == "q" and nq is not None:
        return nq
    return p if arg == "theta" else n


@dataclass(frozen=True)
class GeneratedCode:
    """The generated files of one robot, unwritten.

    Attributes:
        name: the C identifier NAME.
        sources: file name -> text (or bytes for the copied URDF), all but the manifest.
        manifest: the manifest, listing the sha256 of every file of ``sources``.
    """

    name: str
    sources: dict[str, str | bytes]
    manifest: Manifest

    @property
    def files(self) -> dict[str, str | bytes]:
        """Every file of the folder: the sources and ``manifest.json``."""
        return {**self.sources, MANIFEST_FILE: self.manifest.to_json()}

    def with_file(self, fname: str, content: str | bytes) -> GeneratedCode:
        """The same code with one more file, listed in the manifest."""
        sources = {**self.sources, fname: content}
        return dataclasses.replace(self, sources=sources,
                                   manifest=self.manifest.with_files(sources))


def c_identifier(text: str) -> str:
    """Turn a robot name into a C identifier (lower case, ``_`` for anything else)."""
    ident = re.sub(r"[^A-Za-z0-9_]", "_", text.encode("ascii", "replace").decode()).strip("_")
    ident = re.sub(r"_+", "_", ident).lower()[:40] or "robot"
    if ident[0].isdigit() or ident in _C_KEYWORDS:
        ident = "robot_" + ident
    return ident


def check_name(name: str) -> str:
    """Validate a user-given NAME for C identifiers and file names."""
    if not _IDENT.fullmatch(name) or name in _C_KEYWORDS or name.startswith("__"):
        raise OptionError("--name", name, "NAME must be a C identifier: a letter or _ then "
                          "letters, digits or _, at most 63 characters, not a C keyword")
    return name


def sanitize_comment(text: str) -> str:
    """Printable ASCII without comment delimiters, for a C comment."""
    safe = re.sub(r"[^A-Za-z0-9_.,:=+/\- ]", "_", text)  # no "*": no "*/" or "/*"
    return safe.replace("*/", "__")[:120]


def tool_versions() -> dict[str, str]:
    """Versions of the libraries that shaped the generated code."""
    names = ("armdyn", "casadi", "yourdfpy", "lxml", "numpy")
    out = {}
    for n in names:
        try:
            out[n] = importlib.metadata.version(n)
        except importlib.metadata.PackageNotFoundError:
            out[n] = "unknown"
    return out


def generate(model: SymbolicModel, name: str, urdf_label: str, flags: str = "",
             options: dict | None = None, derivatives: bool = False,
             regressor_form: str = "auto") -> GeneratedCode:
    """Generate the C sources and the manifest of a symbolic model.

    Args:
        model: from :func:`derive.regressor.build_model`.
        name: C identifier used as prefix of every symbol and as file stem.
        urdf_label: the URDF as the user named it (relative path or file name, never an
            absolute path), recorded in the manifest and in the regeneration command.
        flags: the derive options as command-line flags, for the regeneration command.
        options: the derive options as recorded in the manifest.
        derivatives: also emit ``NAME_torque_derivatives``, ``NAME_rnea_derivatives`` and
            ``NAME_forward_dynamics_derivatives``.
        regressor_form: ``auto``, ``unrolled`` or ``loops`` (:func:`regressor_loops_chosen`).

    Raises:
        OptionError: ``regressor_form`` is ``loops`` for a model the loop form cannot serve.
    """
    command = f"armdyn derive {urdf_label} --name {name}{flags}"
    n, p, nq = model.nv, model.n_params, model.nq
    floating = model.tree.floating
    docs = {
        "regressor": f"Y(q, dq, v, a): {n}x{p} row-major; Y theta = M a + C v + G",
        "mass_matrix": f"M(q, theta): {n}x{n} row-major",
        "coriolis": f"C(q, dq, theta): {n}x{n} row-major, Christoffel-consistent",
        "gravity": f"G(q, theta): {n}",
        "torque": f"tau = M a + C v + G = Y theta: {n}, without forming Y",
        "regressor_transpose": f"Y(q, dq, v, a)^T r: {p}, without forming Y (the "
                               "adaptation signal of Spong's and Slotine-Li's laws)",
        "forward_dynamics": f"ddq = M^-1 (tau - C dq - G - friction): {n}; M factored "
                            "M = L^T D L in the tree's sparsity",
        "torque_derivatives": f"d tau / d(q, dq, v, a) of tau = Y theta, each {n}x{n} "
                              "row-major; dtau_dv = C, dtau_da = M, d tau / d theta = Y "
                              "(the regressor)",
        "rnea_derivatives": f"d tau / dq, d tau / d dq and M = d tau / d ddq of tau = "
                            f"rnea(q, dq, ddq) + friction (v = dq), each {n}x{n} row-major",
        "forward_dynamics_derivatives": f"ddq ({n}) and d ddq / d(q, dq, tau), each {n}x{n} "
                                        "row-major; ddq_dtau = M^-1",
    }
    keys = api_keys(derivatives)
    loops = regressor_loops_chosen(model, regressor_form)
    parts = C_PARTS_DERIVATIVES if derivatives else C_PARTS
    header = _banner(model, name, command)
    protos, defs = [], {k: [] for k in range(1, parts + 1)}
    blocks: list[Block] = []
    for key in keys:
        args, outs = API_ARGS[key]
        part = _PART_OF[key] if derivatives else min(_PART_OF[key], C_PARTS)
        prologue = quaternion_check_c() if floating and "q" in args else ""
        if key == "forward_dynamics":
            proto, definition = _forward_dynamics_c(model, name, docs[key], prologue)
        elif key == "regressor" and loops:
            proto, definition, new_blocks = _regressor_loops_c(model, name, docs[key])
            blocks += new_blocks
        else:
            limit = (DERIVATIVE_SPLIT_INSTRUCTIONS if key in DERIVATIVE_KEYS
                     else SPLIT_INSTRUCTIONS)
            proto, definition, new_blocks = _emit(_with_cse(getattr(model, key)),
                                                  f"{name}_{key}", args, outs, docs[key],
                                                  limit, prologue)
            blocks += new_blocks
        status = (f"returns 0, -1 for a NULL pointer, {QUAT_STATUS} for a base quaternion "
                  "q[3:7] off unit norm" if prologue else "returns 0, or -1 for a NULL pointer")
        if key == "forward_dynamics":
            status += f", {NOT_PD_STATUS} for an M(q, theta) not positive definite"
        protos.append(f"/* {docs[key]}; {status}. */\n{proto};")
        defs[part].append(definition)
    for group in _block_parts(blocks):
        parts += 1
        defs[parts] = [b.definition for b in group]
    proto, definition = _batch_entry(name, n, p, nq)  # after NAME_regressor, in its part
    shapes = f"q (N, {nq}), dq, v, a (N, {n})" if floating else f"q, dq, v, a (N, {n})"
    protos.append(f"/* Y for N samples: {shapes}, Y (N, {n}, {p}) row-major; "
                  f"returns 0, or -1 for a NULL pointer (N > 0). */\n{proto};")
    defs[_PART_OF["regressor"]].append(definition)
    guard = f"{name.upper()}_ARMDYN_H"
    h_text = (f"{header}#ifndef {guard}\n#define {guard}\n\n"
              f"#define {name.upper()}_NQ {nq}\n#define {name.upper()}_NV {n}\n"
              f"#define {name.upper()}_NP {p}\n\n"
              "#include <stddef.h>\n\n"
              "#ifdef __cplusplus\nextern \"C\" {\n#endif\n\n" + "\n\n".join(protos) +
              "\n\n#ifdef __cplusplus\n}\n#endif\n\n#endif\n")
    casadi_text, casadi_symbols = casadi_entry_points(
        name, {key: (API_ARGS[key][0], [_input_size(a, n, p, nq) for a in API_ARGS[key][0]],
                     _output_shape(key, n, p))
               for key in keys if len(API_ARGS[key][1]) == 1}, derivatives=derivatives)
    defs[2].append(casadi_text)
    block_protos = ("/* Blocks of the large functions (external: compiled apart, never "
                    "inlined). */\n" + "".join(f"{b.proto};\n" for b in blocks) + "\n"
                    if blocks else "")
    c_text = (f"{header}#include <math.h>\n#include <stdint.h>\n#include <string.h>\n"
              "#if defined(__SSE2__)\n#include <emmintrin.h>\n#endif\n\n"
              f"#include \"{name}.h\"\n\n{block_protos}"
              f"{_part_note(parts)}"
              + "".join(f"\n#if !defined(ARMDYN_PART) || ARMDYN_PART == {k}\n\n"
                        + "\n".join(defs[k]) + f"\n#endif /* part {k} */\n" for k in defs))
    sources: dict[str, str | bytes] = {f"{name}.h": h_text, f"{name}.c": c_text}
    manifest = _manifest(model, name, command, urdf_label, options or {}, casadi_symbols,
                         keys, parts, split=bool(blocks), loops=loops,
                         base_parts=C_PARTS_DERIVATIVES if derivatives else C_PARTS)
    return GeneratedCode(name=name, sources=sources, manifest=manifest.with_files(sources))


C_PARTS = 2
"""Function groups of the generated C file; ``derive.load`` compiles them in parallel."""
C_PARTS_DERIVATIVES = 5
"""Function groups with ``--derivatives``: each derivative entry point is a part of its own."""
_PART_OF = {"regressor": 1, "gravity": 1, "mass_matrix": 2, "coriolis": 1, "torque": 2,
            "regressor_transpose": 2, "forward_dynamics": 2, "torque_derivatives": 3,
            "forward_dynamics_derivatives": 4, "rnea_derivatives": 5}


LOOP_INSTRUCTIONS = 10000
"""``--regressor-form auto`` emits the regressor as loops above this many CasADi instructions
of its unrolled form (docs/performance.md, "Regressor loops")."""
SPLIT_INSTRUCTIONS = 5000
"""Functions longer than this (in CasADi instructions) are emitted as blocks
(:func:`derive.cemit.emit_blocks`); arm3, UR5 and Panda stay below it."""
DERIVATIVE_SPLIT_INSTRUCTIONS = 15000
"""The split threshold of the ``--derivatives`` entry points: asked for, they may cost
compile time for speed; Panda's (6,889–13,861 instructions) stay whole functions, 10–35 %
faster than in blocks (docs/performance.md, "Exact derivatives")."""
BLOCK_INSTRUCTIONS = 150
"""Instructions per block of a split function (docs/performance.md, "Large trees")."""
LARGE_OPT = "-O1"
"""The optimization level recorded (``c_files["opt"]``) for a file with split functions."""
PART_INSTRUCTIONS = 8000
"""Least instructions per extra part holding blocks (parts compile at the same time)."""
MAX_BLOCK_PARTS = 6
"""At most about this many extra parts: each compiler run also preprocesses and parses the
whole file, so TIAGo dual's 27 parts of 8,000 instructions cost 29.2 s of compiler CPU and
its 7 larger ones 24.3 s (Talos full: the same with 11 or 7 parts). A constant, not the
machine's cores: the generated file must not depend on the machine."""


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
        raise OptionError("--regressor-form", form, "the loop form needs independent mimic "
                          "joints (their coupled Y is projected); use auto or unrolled")
    return fits and (form == "loops"
                     or model.regressor.n_instructions() > LOOP_INSTRUCTIONS)


def _regressor_loops_c(model: SymbolicModel, name: str,
                       doc: str) -> tuple[str, str, list[Block]]:
    """``NAME_regressor`` as loops: the symbolic per-body part (blocks if long) and the C
    kernel over the pairs."""
    c_name = f"{name}__rl_bodies"
    _, bodies, blocks = _emit(
        _with_cse(regressor_loops.bodies_function(model.tree)), c_name, ["q", "dq", "v", "a"],
        ["B"], "per body: pose in the parent's frame and body regressor (NAME_regressor's "
        "loops)", SPLIT_INSTRUCTIONS)
    proto, kernel = regressor_loops.kernel_c(
        model.tree, name, doc, c_name, model.friction, model.coulomb_width,
        columns=None if model.base is None else list(model.base.columns),
        prologue=quaternion_check_c() if model.tree.floating else "")
    return proto, f"{bodies}\n{kernel}", blocks


def _emit(fn: ca.Function, c_name: str, args: list[str], outs: list[str], doc: str,
          limit: int, prologue: str = "") -> tuple[str, str, list[Block]]:
    """(prototype, definition, blocks) of ``fn``: one function, or blocks above ``limit``
    CasADi instructions (``Large trees``)."""
    if fn.n_instructions() > limit:
        return emit_blocks(_sparse_outputs(fn), c_name, args, outs, doc, BLOCK_INSTRUCTIONS,
                           prologue=prologue)
    return (*emit_function(fn, c_name, args, outs, doc, prologue=prologue), [])


def _static(proto: str, definition: str) -> str:
    """An emitted definition made ``static`` (a helper of one entry point, not exported)."""
    return definition.replace(f"*/\n{proto}\n", f"*/\nstatic {proto}\n", 1)


def _sparse_outputs(fn: ca.Function) -> ca.Function:
    """The same Function with its exactly-zero outputs structural (``ca.sparsify``).

    The regressor is dense in CasADi (``SX.zeros``) but Y[j, block i] is 0 unless joint j
    is an ancestor of body i: Talos full's Y has 19,360 entries, most of them 0, each an
    output instruction. Structural zeros are written by the caller's zero-fill loops
    instead (:func:`derive.cemit.emit_blocks`), so the compiler sees far fewer statements.
    """
    ins = fn.sx_in()
    outs = [ca.sparsify(o) for o in fn.call(ins)]
    return ca.Function(fn.name(), ins, outs, fn.name_in(), fn.name_out())


def _block_parts(blocks: list[Block]) -> list[list[Block]]:
    """Blocks grouped in order into parts of at least :data:`PART_INSTRUCTIONS` instructions,
    about :data:`MAX_BLOCK_PARTS` parts at most (a deterministic function of the blocks)."""
    size = max(PART_INSTRUCTIONS, -(-sum(b.cost for b in blocks) // MAX_BLOCK_PARTS))
    groups: list[list[Block]] = []
    cost = size
    for b in blocks:
        if cost + b.cost > size:
            groups.append([])
            cost = 0
        groups[-1].append(b)
        cost += b.cost
    return groups


def _part_note(parts: int) -> str:
    return ("/* Compile this file as it is. (With -DARMDYN_PART=1 to "
            f"{parts} only one part of it\n"
            " * is compiled: armdyn's loader builds the parts at the same time.) */\n")


def _forward_dynamics_c(model: SymbolicModel, name: str, doc: str,
                        prologue: str = "") -> tuple[str, str]:
    """``NAME_forward_dynamics`` composed of M (``NAME_mass_matrix``, or a static composite-body
    M where that is ∂τ/∂a: ``SymbolicModel.factored_mass_matrix``), ``NAME_torque`` (C q̇ + G
    + friction at v = q̇, a = 0) and the tree-sparse LTDL solve, emitted as a static helper.

    The fused SX expression runs faster (UR5: 3,951 instead of about 5,700 instructions) but
    compiles in about as long as M and τ together; composed, the default pipeline's compile
    time does not grow (docs/performance.md, "Forward dynamics").
    """
    n = model.nv
    solve_proto, solve_def = emit_function(_with_cse(ltdl_solve_function(model.sparsity)),
                                           f"{name}__ltdl_solve", ["M", "b"], ["x", "D"],
                                           "x = M^-1 b, M = L^T D L in the tree's sparsity; "
                                           "D the pivots")
    solve_def = _static(solve_proto, solve_def)
    mass = f"{name}_mass_matrix"
    if model.factored_mass_matrix is not None:  # composite bodies: Panda 1,041 against 3,122
        mass = f"{name}__factored_mass_matrix"
        m_proto, m_def = emit_function(_with_cse(model.factored_mass_matrix), mass,
                                       ["q", "theta"], ["M"], "M(q, theta) by composite "
                                       "rigid bodies, for the forward dynamics")
        solve_def = _static(m_proto, m_def) + "\n" + solve_def
    args = "const double *q, const double *dq, const double *tau, const double *theta"
    proto = f"int {name}_forward_dynamics({args}, double *ddq)"
    body = (f"/* {doc} */\n{proto}\n{{\n"
            f"  double M[{n * n}], zero[{n}], b[{n}], x[{n}], D[{n}];\n  int i;\n"
            "  if (!q || !dq || !tau || !theta || !ddq) return -1;\n"
            + (f"{prologue}\n" if prologue else "") +
            f"  for (i = 0; i < {n}; ++i) zero[i] = 0.0;\n"
            f"  if ({mass}(q, theta, M) != 0 ||\n"
            f"      {name}_torque(q, dq, dq, zero, theta, b) != 0) return -1;\n"
            f"  for (i = 0; i < {n}; ++i) b[i] = tau[i] - b[i];\n"
            f"  if ({name}__ltdl_solve(M, b, x, D) != 0) return -1;\n"
            "  /* M not positive definite (a NaN pivot too): no q-double-dot */\n"
            f"  for (i = 0; i < {n}; ++i) if (!(D[i] > 0.0)) return {NOT_PD_STATUS};\n"
            f"  for (i = 0; i < {n}; ++i) ddq[i] = x[i];\n  return 0;\n}}\n")
    return proto, solve_def + "\n" + body


def _with_cse(fn: ca.Function) -> ca.Function:
    """The same Function with common subexpressions eliminated, commutative ones included."""
    def cse(f: ca.Function) -> ca.Function:
        ins = f.sx_in()
        return ca.Function(f.name(), ins, ca.cse(f.call(ins)), f.name_in(), f.name_out())

    return cse(canonicalize(cse(fn)))


def _banner(model: SymbolicModel, name: str, command: str) -> str:
    friction = f", friction {'+'.join(model.friction)}" if model.friction else ""
    return ("/* Generated by armdyn; do not edit. Regenerate with:\n"
            f" *   {sanitize_comment(command)}\n"
            f" * Input URDF sha256: {model.tree.sha256}\n"
            f" * Model {name}: {_dofs(model)}, {model.n_params} {model.params} parameters"
            f"{friction}.\n */\n")


def _dofs(model: SymbolicModel) -> str:
    """``3 joints``, ``free-flyer base + 12 joints`` (nq 19, nv 18), or ``8 joints (1
    mimic joint coupled)``."""
    if model.coupling is not None:
        return f"{model.nv} joints ({len(model.coupling.followers)} mimic joint(s) coupled)"
    if not model.tree.floating:
        return f"{model.nv} joints"
    return (f"free-flyer base + {len(model.tree.joint_bodies)} joints (nq {model.nq}, "
            f"nv {model.nv})")


def _manifest(model: SymbolicModel, name: str, command: str, urdf_label: str,
              options: dict, casadi_symbols: dict[str, str], keys: list[str],
              parts: int, split: bool = False, loops: bool = False,
              base_parts: int = C_PARTS) -> Manifest:
    tree = model.tree
    n, p = model.nv, model.n_params
    joints = [{"name": b.joint, "type": b.joint_type, "link": b.name,
               "parent": tree.bodies[b.parent].joint if b.parent >= 0 else None,
               "lower": b.lower, "upper": b.upper, "velocity": b.velocity, "effort": b.effort,
               "mimic": b.mimic} for b in (tree.bodies[i] for i in _coordinate_bodies(model))]
    layouts: dict = {key: _layout(key, n, p) for key in keys}
    nq = model.nq
    layouts.update({arg: [_input_size(arg, n, p, nq)]
                    for arg in ("q", "dq", "v", "a", "r", "tau", "theta")})
    if "rnea_derivatives" in keys:
        layouts["ddq"] = [n]
    layouts[BATCH_KEY] = {
        "symbol": f"{name}_{BATCH_KEY}", "shape": ["N", n, p], "order": "row-major",
        "inputs": ["N", "q", "dq", "v", "a"], "input_shape": ["N", n],
        "note": "size_t N samples; sample k reads q + k*nv and writes Y + k*nv*n_params"}
    if tree.floating:
        layouts[BATCH_KEY].update(
            q_shape=["N", nq],
            note="size_t N samples; sample k reads q + k*nq, dq + k*nv (v, a alike) and "
                 "writes Y + k*nv*n_params")
    return Manifest(
        name=name,
        robot_name=tree.name,
        urdf={"path": urdf_label, "sha256": tree.sha256},
        command=command,
        nv=n,
        n_params=p,
        params=model.params,
        options=options,
        gravity=[float(g) for g in tree.gravity],
        joints=joints,
        param_names=list(model.param_names),
        theta=[float(x) for x in np.asarray(model.theta)],
        standard_param_names=list(tree.param_names),
        standard_theta=[float(x) for x in tree.theta],
        base=None if model.base is None else {
            "columns": list(model.base.columns),
            "K": [[float(x) for x in row] for row in model.base.K],
            "K_exact": [list(row) for row in model.base.K_exact],
            "rank_tol": model.base.rank_tol,
            "note": "theta_base = K @ standard_theta; Y_base = Y_standard[:, columns]",
        },
        friction={"kinds": list(model.friction), "coulomb_width": model.coulomb_width,
                  "coulomb": "tanh(dq / width)" if model.coulomb_width > 0 else "sign(dq)",
                  "columns_per_joint": len(model.friction)} if model.friction else None,
        c_api={key: f"{name}_{key}" for key in keys},
        c_files={"header": f"{name}.h", "source": f"{name}.c", "parts": parts,
                 **({"opt": LARGE_OPT} if split else {}),
                 # the loops' kernel (part 1) at the default -O2; the blocks at LARGE_OPT
                 **({"opt_from_part": base_parts + 1} if split and loops else {}),
                 **({"regressor": "loops"} if loops else {})},
        layouts=layouts,
        warnings=list(tree.warnings),
        tools=tool_versions(),
        casadi_external=casadi_symbols,
        root=tree.root,
        nq=nq,
        mimic=None if model.coupling is None else model.coupling.as_dict(tree),
    )


def _coordinate_bodies(model: SymbolicModel) -> list[int]:
    """The tree's bodies listed as the manifest's joints: every body (the free-flyer base
    too), or the independent ones with coupled mimic joints."""
    if model.coupling is None:
        return list(range(len(model.tree.bodies)))
    return list(model.coupling.independent)


_LAYOUT_NOTES = {
    "torque_derivatives": "row-major n x n blocks: dtau_dq[i*n+j] = d tau_i / d q_j, ... "
                          "(dtau_ddq: d/d dq; dtau_dv = C; dtau_da = M); d tau / d theta is "
                          "Y, the regressor",
    "rnea_derivatives": "row-major n x n blocks dtau_dq[i*n+j] = d tau_i / d q_j, dtau_ddq "
                        "(d/d dq at v = dq: the whole velocity derivative), M; tau = rnea(q, "
                        "dq, ddq) + friction, Pinocchio's computeRNEADerivatives",
    "forward_dynamics_derivatives": "ddq, then row-major n x n blocks ddq_dq[i*n+j] = "
                                    "d ddq_i / d q_j, ddq_ddq (d/d dq), ddq_dtau = M^-1",
}


def _layout(key: str, n: int, p: int) -> dict:
    """The manifest's layout of one entry point: ``shape`` (single output) or ``outputs``."""
    ins, outs = API_ARGS[key]
    shapes = _output_shapes(key, n, p)
    layout: dict = {}
    if len(outs) == 1:
        layout["shape"] = list(shapes[0])
    else:
        layout["outputs"] = [{"name": o, "shape": list(s)}
                             for o, s in zip(outs, shapes, strict=True)]
    layout.update({"order": "row-major", "inputs": ins})
    if key in _LAYOUT_NOTES:
        layout["note"] = _LAYOUT_NOTES[key]
    return layout
