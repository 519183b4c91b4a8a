"""URDF -> generated folder: load, build symbolically, emit C, compile-check, write atomically."""

from __future__ import annotations

import os
from pathlib import Path

from .atomic import write_folder
from .codegen import GeneratedCode, c_identifier, check_name, generate
from .loader import compile_library
from .regressor import build_model
from .tree import load_tree


def derive_command(urdf: str | os.PathLike, name: str) -> str:
    """The command line recorded in generated headers: relative paths kept, never absolute."""
    shown = Path(urdf).name if Path(urdf).is_absolute() else Path(os.path.normpath(urdf)).as_posix()
    return f"armdyn derive {shown} --name {name}"


def generate_code(urdf: str | os.PathLike, name: str | None = None) -> GeneratedCode:
    """Generate the files of a URDF in memory.

    Args:
        urdf: the URDF file.
        name: C identifier for the model; default: the robot's name made into one.
    """
    tree = load_tree(urdf)
    name = check_name(name) if name is not None else c_identifier(tree.name)
    return generate(build_model(tree), name, derive_command(urdf, name))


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
