"""Generated C files and manifest for one robot.

``DIR/NAME/`` holds ``NAME.h`` (the plain C API), ``NAME.c`` (self-contained C99) and
``manifest.json`` (a :class:`derive.manifest.Manifest`: joints, parameters, layouts, input
hash, tool versions, the sha256 of every other file). Identifiers in the C come only from
NAME; URDF names appear only in the manifest. The files are a pure function of the URDF's
bytes and the options: no timestamps, no absolute paths.

This module only emits: every entry point is a row of :mod:`derive.entry_points` and every
Function it prints was built by the symbolic stage (:class:`derive.regressor.SymbolicModel`).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Sequence
from dataclasses import dataclass

from . import cemit
from .batch_c import batch_entry
from .casadi_api import casadi_entry_points
from .cemit import Block, emit, with_cse
from .composed_c import forward_dynamics_c, regressor_loops_c, regressor_loops_chosen
from .entry_points import EntryPoint, entry_points
from .errors import OptionError
from .floating import QUAT_STATUS, quaternion_check_c
from .forward import NOT_PD_STATUS
from .manifest import MANIFEST_FILE, Manifest
from .manifest_fields import CFiles
from .manifest_of import manifest_of
from .options import DeriveOptions
from .regressor import SymbolicModel

_C_KEYWORDS = frozenset(
    (
        "auto",
        "break",
        "case",
        "char",
        "const",
        "continue",
        "default",
        "do",
        "double",
        "else",
        "enum",
        "extern",
        "float",
        "for",
        "goto",
        "if",
        "inline",
        "int",
        "long",
        "register",
        "restrict",
        "return",
        "short",
        "signed",
        "sizeof",
        "static",
        "struct",
        "switch",
        "typedef",
        "union",
        "unsigned",
        "void",
        "volatile",
        "while",
        "_Bool",
        "_Complex",
        "_Imaginary",
    )
)
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,62}")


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
        return dataclasses.replace(
            self, sources=sources, manifest=self.manifest.with_files(sources)
        )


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
        raise OptionError(
            "--name",
            name,
            "NAME must be a C identifier: a letter or _ then "
            "letters, digits or _, at most 63 characters, not a C keyword",
        )
    return name


def sanitize_comment(text: str) -> str:
    """Printable ASCII without comment delimiters, for a C comment."""
    safe = re.sub(r"[^A-Za-z0-9_.,:=+/\- ]", "_", text)  # no "*": no "*/" or "/*"
    return safe.replace("*/", "__")[:120]


def generate(
    model: SymbolicModel,
    name: str,
    urdf_label: str,
    options: DeriveOptions | None = None,
    registry: Sequence[EntryPoint] | None = None,
) -> GeneratedCode:
    """Generate the C sources and the manifest of a symbolic model.

    Args:
        model: from :func:`derive.regressor.build_model` with these options.
        name: C identifier used as prefix of every symbol and as file stem.
        urdf_label: the URDF as the user named it (relative path or file name, never an
            absolute path), recorded in the manifest and in the regeneration command.
        options: the derive options, recorded in the manifest and the regeneration command;
            ``derivatives`` adds the registry's derivative entry points, ``regressor_form``
            decides the regressor's form (:func:`regressor_loops_chosen`).
        registry: the entry points (default :data:`derive.entry_points.ENTRY_POINTS`).

    Raises:
        OptionError: ``regressor_form`` is ``loops`` for a model the loop form cannot serve.
    """
    options = options or DeriveOptions()
    derivatives = options.derivatives
    command = f"armdyn derive {urdf_label} --name {name}{options.command_flags()}"
    n, p, nq = model.nv, model.n_params, model.nq
    floating = model.tree.floating
    eps = entry_points(derivatives, registry)
    loops = regressor_loops_chosen(model, options.regressor_form)
    parts = C_PARTS_DERIVATIVES if derivatives else C_PARTS
    header = _banner(model, name, command)
    protos: list[str] = []
    defs: dict[int, list[str]] = {k: [] for k in range(1, parts + 1)}
    blocks: list[Block] = []
    batch_part = 1
    for ep in eps:
        args, doc = list(ep.inputs), ep.doc_line(n, p)
        part = ep.part if derivatives else min(ep.part, C_PARTS)
        prologue = quaternion_check_c() if floating and "q" in args else ""
        if ep.emit == "forward_dynamics":
            proto, definition = forward_dynamics_c(model, name, ep.key, doc, prologue)
        elif ep.emit == "regressor" and loops:
            proto, definition, new_blocks = regressor_loops_c(model, name, ep.key, args, doc)
            blocks += new_blocks
        else:
            limit = (
                cemit.DERIVATIVE_SPLIT_INSTRUCTIONS if ep.derivatives else cemit.SPLIT_INSTRUCTIONS
            )
            proto, definition, new_blocks = emit(
                with_cse(getattr(model, ep.key)),
                f"{name}_{ep.key}",
                args,
                ep.output_names,
                doc,
                limit,
                prologue,
            )
            blocks += new_blocks
        if ep.emit == "regressor":
            batch_part = part
        status = (
            f"returns 0, -1 for a NULL pointer, {QUAT_STATUS} for a base quaternion "
            "q[3:7] off unit norm"
            if prologue
            else "returns 0, or -1 for a NULL pointer"
        )
        if ep.emit == "forward_dynamics":
            status += f", {NOT_PD_STATUS} for an M(q, theta) not positive definite"
        protos.append(f"/* {doc}; {status}. */\n{proto};")
        defs[part].append(definition)
    for group in _block_parts(blocks):
        parts += 1
        defs[parts] = [b.definition for b in group]
    proto, definition = batch_entry(name, n, p, nq)  # after NAME_regressor, in its part
    shapes = f"q (N, {nq}), dq, v, a (N, {n})" if floating else f"q, dq, v, a (N, {n})"
    protos.append(
        f"/* Y for N samples: {shapes}, Y (N, {n}, {p}) row-major; "
        f"returns 0, or -1 for a NULL pointer (N > 0). */\n{proto};"
    )
    defs[batch_part].append(definition)
    guard = f"{name.upper()}_ARMDYN_H"
    h_text = (
        f"{header}#ifndef {guard}\n#define {guard}\n\n"
        f"#define {name.upper()}_NQ {nq}\n#define {name.upper()}_NV {n}\n"
        f"#define {name.upper()}_NP {p}\n\n"
        "#include <stddef.h>\n\n"
        '#ifdef __cplusplus\nextern "C" {\n#endif\n\n'
        + "\n\n".join(protos)
        + "\n\n#ifdef __cplusplus\n}\n#endif\n\n#endif\n"
    )
    singles = [ep for ep in eps if ep.single]
    casadi_text, casadi_symbols = casadi_entry_points(
        name,
        {ep.key: (list(ep.inputs), ep.input_sizes(n, p, nq), _matrix(ep, n, p)) for ep in singles},
        jacobians={ep.key for ep in singles if ep.jacobian} if derivatives else set(),
    )
    defs[2].append(casadi_text)
    block_protos = (
        "/* Blocks of the large functions (external: compiled apart, never "
        "inlined). */\n" + "".join(f"{b.proto};\n" for b in blocks) + "\n"
        if blocks
        else ""
    )
    c_text = (
        f"{header}#include <math.h>\n#include <stdint.h>\n#include <string.h>\n"
        "#if defined(__SSE2__)\n#include <emmintrin.h>\n#endif\n\n"
        f'#include "{name}.h"\n\n{block_protos}'
        f"{_part_note(parts)}"
        + "".join(
            f"\n#if !defined(ARMDYN_PART) || ARMDYN_PART == {k}\n\n"
            + "\n".join(defs[k])
            + f"\n#endif /* part {k} */\n"
            for k in defs
        )
    )
    sources: dict[str, str | bytes] = {f"{name}.h": h_text, f"{name}.c": c_text}
    split = bool(blocks)
    base_parts = C_PARTS_DERIVATIVES if derivatives else C_PARTS
    c_files = CFiles(
        f"{name}.h",
        f"{name}.c",
        parts,
        LARGE_OPT if split else None,
        # the loops' kernel (part 1) at the default -O2; the blocks at LARGE_OPT
        base_parts + 1 if split and loops else None,
        "loops" if loops else None,
    )
    manifest = manifest_of(model, name, command, urdf_label, options, casadi_symbols, eps, c_files)
    return GeneratedCode(name=name, sources=sources, manifest=manifest.with_files(sources))


def _matrix(ep: EntryPoint, n: int, p: int) -> tuple[int, int]:
    """(rows, cols) of a single-output entry point; a vector is (k, 1)."""
    shape = ep.output_shapes(n, p)[0]
    return (shape[0], shape[1] if len(shape) > 1 else 1)


C_PARTS = 2
"""Function groups of the generated C file; ``derive.load`` compiles them in parallel."""
C_PARTS_DERIVATIVES = 5
"""Function groups with ``--derivatives``: each derivative entry point is a part of its own."""


LARGE_OPT = "-O1"
"""The optimization level recorded (``c_files["opt"]``) for a file with split functions."""
PART_INSTRUCTIONS = 8000
"""Least instructions per extra part holding blocks (parts compile at the same time)."""
MAX_BLOCK_PARTS = 6
"""At most about this many extra parts: each compiler run also preprocesses and parses the
whole file, so TIAGo dual's 27 parts of 8,000 instructions cost 29.2 s of compiler CPU and
its 7 larger ones 24.3 s (Talos full: the same with 11 or 7 parts). A constant, not the
machine's cores: the generated file must not depend on the machine."""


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
    return (
        "/* Compile this file as it is. (With -DARMDYN_PART=1 to "
        f"{parts} only one part of it\n"
        " * is compiled: armdyn's loader builds the parts at the same time.) */\n"
    )


def _banner(model: SymbolicModel, name: str, command: str) -> str:
    friction = f", friction {'+'.join(model.friction)}" if model.friction else ""
    return (
        "/* Generated by armdyn; do not edit. Regenerate with:\n"
        f" *   {sanitize_comment(command)}\n"
        f" * Input URDF sha256: {model.tree.sha256}\n"
        f" * Model {name}: {_dofs(model)}, {model.n_params} {model.params} parameters"
        f"{friction}.\n */\n"
    )


def _dofs(model: SymbolicModel) -> str:
    """``3 joints``, ``free-flyer base + 12 joints`` (nq 19, nv 18), or ``8 joints (1
    mimic joint coupled)``."""
    if model.coupling is not None:
        return f"{model.nv} joints ({len(model.coupling.followers)} mimic joint(s) coupled)"
    if not model.tree.floating:
        return f"{model.nv} joints"
    return f"free-flyer base + {len(model.tree.joint_bodies)} joints (nq {model.nq}, nv {model.nv})"
