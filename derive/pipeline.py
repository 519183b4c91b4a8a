"""URDF -> generated folder: load, build symbolically, emit C, compile-check, write atomically."""

from __future__ import annotations

import dataclasses
import hashlib
import os
from pathlib import Path
from typing import Any

from ..atomic_write import write_folder
from ..outputs import Identity, claim, ensure_replaceable
from .codegen import GeneratedCode, c_identifier, check_name, generate
from .errors import URDFSyntaxError
from .library import compile_library
from .manifest import MANIFEST_FILE, SOURCE_URDF, Manifest, legacy_files
from .options import DeriveOptions
from .reader import load_tree
from .regressor import SymbolicModel, build_model
from .tree import KinematicTree


def urdf_label(urdf: str | os.PathLike[str]) -> str:
    """How generated files name their URDF: a relative path as given, never an absolute one."""
    path = Path(urdf)
    return path.name if path.is_absolute() else Path(os.path.normpath(path)).as_posix()


def read_tree(
    urdf: str | os.PathLike[str], options: DeriveOptions, label: str | None = None
) -> KinematicTree:
    """The URDF's kinematic tree, read with the options' checks (``label``: how the user
    named the file, see :func:`derive.tree.load_tree`)."""
    return load_tree(urdf, options, label=label)


def folder_model(manifest: Manifest, urdf: str | os.PathLike[str] | None = None) -> SymbolicModel:
    """The symbolic model a generated folder was emitted from: its URDF (default its
    ``source.urdf``) read as derive read it (leniently: the folder was accepted then; its
    notes are in the manifest) with the manifest's options and label."""
    urdf = manifest.folder_path / SOURCE_URDF if urdf is None else urdf
    options = dataclasses.replace(manifest.options, strict_urdf=False, lenient_urdf=True)
    return build_symbolic(read_tree(urdf, options, label=manifest.urdf.path), options)


def build_symbolic(tree: KinematicTree, options: DeriveOptions) -> SymbolicModel:
    """The symbolic model of a tree with the given options."""
    return build_model(
        tree, params=options.params, friction=options.friction, coulomb_width=options.coulomb_width
    )


def generate_code(
    urdf: str | os.PathLike[str],
    name: str | None = None,
    label: str | None = None,
    options: DeriveOptions | None = None,
    model: SymbolicModel | None = None,
) -> GeneratedCode:
    """Generate the files of a URDF in memory.

    Args:
        urdf: the URDF file.
        name: C identifier for the model; default: the robot's name made into one.
        label: how the files name the URDF; default :func:`urdf_label` of ``urdf``.
        options: parameterization and friction; default standard parameters, no friction.
        model: the symbolic model of this URDF with these options, if the caller has it
            already (it is then not built again).
    """
    options = options or DeriveOptions()
    if name is not None:
        check_name(name)  # before reading the URDF: a bad option costs nothing
    if model is None:
        tree = read_tree(urdf, options)
        model = build_symbolic(tree, options)
    tree = model.tree
    name = name if name is not None else c_identifier(tree.name)
    code = generate(model, name, label or urdf_label(urdf), options)
    source = Path(urdf).read_bytes()
    if hashlib.sha256(source).hexdigest() != tree.sha256:
        raise URDFSyntaxError(urdf, "file", "changed while it was read", "run derive again")
    return code.with_file(SOURCE_URDF, source)


def stale_files(folder: str | os.PathLike[str], code: GeneratedCode) -> list[str]:
    """Files of ``code`` that ``folder`` lacks or holds with other bytes."""
    folder = Path(folder)
    stale = []
    for fname, content in code.files.items():
        data = content if isinstance(content, bytes) else content.encode("utf-8")
        if not (folder / fname).is_file() or (folder / fname).read_bytes() != data:
            stale.append(fname)
    return stale


def derive(
    urdf: str | os.PathLike[str],
    out: str | os.PathLike[str] = "generated",
    name: str | None = None,
    options: DeriveOptions | None = None,
    label: str | None = None,
    force: bool = False,
) -> Manifest:
    """Write ``out/NAME/`` for a URDF, compiling the C before it replaces anything.

    ``out/NAME`` must be missing, an empty folder or a folder armdyn generated, unchanged,
    for the same robot (:func:`same_robot`) with nothing else in it
    (:func:`armdyn.outputs.claim`); that is checked before the model is built, and the folder
    is held from that check to the swap, so that concurrent derives cannot overwrite each
    other's robot unseen.

    Args:
        urdf: the URDF file.
        out: the parent folder (created if needed).
        name: C identifier; default from the robot's name.
        options: parameterization and friction (default: standard, none).
        label: how the files name the URDF; default :func:`urdf_label` of ``urdf``.
        force: replace an armdyn folder of another robot, or with files changed since
            armdyn wrote them (never a foreign folder).

    Returns:
        The manifest written, with ``folder`` the generated folder ``out/NAME``.

    Raises:
        OutputInTheWayError: ``out/NAME`` is something armdyn may not replace.
    """
    options = options or DeriveOptions()
    if name is not None:
        check_name(name)
        ensure_replaceable(
            Path(out) / name, MANIFEST_FILE, force=force, legacy=legacy_files
        )  # before reading the URDF
    tree = read_tree(urdf, options)
    name = name if name is not None else c_identifier(tree.name)
    label = label or urdf_label(urdf)
    target = Path(out) / name
    with claim(
        target, MANIFEST_FILE, force=force, identity=same_robot(tree, label), legacy=legacy_files
    ) as held:
        code = generate_code(
            urdf, name, label=label, options=options, model=build_symbolic(tree, options)
        )
        folder = write_folder(
            target, code.files, check=compile_library, marker=MANIFEST_FILE, held=held
        )
    return dataclasses.replace(code.manifest, folder=folder)


def same_robot(tree: KinematicTree, label: str) -> Identity:
    """The test of a generated folder in the way of ``tree``'s: it may be replaced when it
    is the same robot derived again, with the same robot name from a URDF of the same
    label (the robot edited: joints added or renamed) or with the same robot name and
    joints (the URDF moved). The manifest records no absolute path (generated files do not
    depend on where they were made), so the label, as :func:`urdf_label` gives it, stands
    for the path."""

    def identity(doc: dict[str, Any]) -> tuple[str, str] | None:
        urdf, mimic = doc.get("urdf"), doc.get("mimic")
        urdf = urdf if isinstance(urdf, dict) else {}
        mimic = mimic if isinstance(mimic, dict) else {}
        joints = mimic.get("full_joints") or [
            j.get("name") for j in doc.get("joints", []) if isinstance(j, dict)
        ]
        if doc.get("robot_name") == tree.name and (
            urdf.get("path") == label or set(joints) == set(tree.joint_names)
        ):
            return None
        return (
            f"holds another robot, {doc.get('robot_name')!r} with {len(joints)} joints "
            f"(from {urdf.get('path')}), not {tree.name!r} with {len(tree.bodies)} "
            f"(from {label})",
            "nothing was changed: derive with --name NAME to write it "
            "beside, or with --force to replace it",
        )

    return identity
