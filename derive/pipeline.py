"""URDF -> generated folder: load, build symbolically, emit C, compile-check, write atomically."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from .atomic import write_folder
from .codegen import GeneratedCode, c_identifier, check_name, generate
from .errors import URDFSyntaxError
from .loader import compile_library
from .regressor import build_model
from .tree import load_tree

SOURCE_URDF = "source.urdf"
"""The URDF's bytes, kept in the generated folder so that it can be verified alone."""


def urdf_label(urdf: str | os.PathLike) -> str:
    """How generated files name their URDF: a relative path as given, never an absolute one."""
    path = Path(urdf)
    return path.name if path.is_absolute() else Path(os.path.normpath(path)).as_posix()


def generate_code(urdf: str | os.PathLike, name: str | None = None,
                  label: str | None = None) -> GeneratedCode:
    """Generate the files of a URDF in memory.

    Args:
        urdf: the URDF file.
        name: C identifier for the model; default: the robot's name made into one.
        label: how the files name the URDF; default :func:`urdf_label` of ``urdf``.
    """
    tree = load_tree(urdf)
    name = check_name(name) if name is not None else c_identifier(tree.name)
    code = generate(build_model(tree), name, label or urdf_label(urdf))
    source = Path(urdf).read_bytes()
    if hashlib.sha256(source).hexdigest() != tree.sha256:
        raise URDFSyntaxError(urdf, "file", "changed while it was read", "run derive again")
    code.files[SOURCE_URDF] = source
    return code


def derive(urdf: str | os.PathLike, out: str | os.PathLike = "generated",
           name: str | None = None) -> Path:
    """Write ``out/NAME/`` for a URDF, compiling the C before it replaces anything.

    Args:
        urdf: the URDF file.
        out: the parent folder (created if needed).
        name: C identifier; default from the robot's name.

    Returns:
        The generated folder ``out/NAME``.
    """
    if name is not None:
        check_name(name)
    code = generate_code(urdf, name)
    return write_folder(Path(out) / code.name, code.files, check=compile_library)
