"""URDF -> generated folder: load, build symbolically, emit C, compile-check, write atomically."""

from __future__ import annotations

import dataclasses
import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

from .atomic import Identity, claim, ensure_replaceable, write_folder
from .codegen import GeneratedCode, c_identifier, check_name, generate
from .errors import OptionError, URDFSyntaxError
from .loader import compile_library
from .manifest import MANIFEST_FILE, Manifest
from .options import (
    FrictionKind,
    InertiaCheck,
    MimicKind,
    ParamsKind,
    RegressorForm,
    RootKind,
    check_coulomb_width,
    check_flag,
    check_friction,
    check_inertia,
    check_mimic,
    check_params,
    check_regressor_form,
    check_root,
)
from .regressor import COULOMB_WIDTH, SymbolicModel, build_model
from .tree import KinematicTree, load_tree

SOURCE_URDF = "source.urdf"
"""The URDF's bytes, kept in the generated folder so that it can be verified alone."""


def urdf_label(urdf: str | os.PathLike) -> str:
    """How generated files name their URDF: a relative path as given, never an absolute one."""
    path = Path(urdf)
    return path.name if path.is_absolute() else Path(os.path.normpath(path)).as_posix()


@dataclass(frozen=True)
class DeriveOptions:
    """What the generated regressor contains.

    Attributes:
        params: ``standard`` (10 per body, Pinocchio's order) or ``base`` (minimal).
        friction: friction kinds appended per joint, from ``viscous``, ``coulomb``.
        coulomb_width: width in rad/s (or m/s) of the smooth sign tanh(q̇ / width) of the
            Coulomb columns; 0 gives the exact sign.
        inertia: ``strict`` rejects physically impossible link inertias, ``warn`` keeps
            them with a warning (see :func:`derive.tree.load_tree`).
        derivatives: also generate the registry's derivative entry points
            (:func:`derive.entry_points.derivative_keys`; exact: CasADi's AD of τ or the
            structured recursion of :mod:`derive.torque_jacobians`, whichever is smaller);
            they multiply the compile time (docs/performance.md), so they are asked for.
        strict_urdf: reject every misspelled, misplaced and repeated URDF element instead
            of noting it. A reading option, not a property of the model: it is left out of
            :meth:`as_dict` and :meth:`command_flags`, so it never changes generated files.
        lenient_urdf: only warn about a near-miss of an element that decides the dynamics
            (``<axsi>``), an error by default; a reading option like ``strict_urdf``.
        root: ``fixed`` (the URDF's root link is the world) or ``free-flyer`` (it floats:
            nq = n + 7, nv = n + 6, Pinocchio's ``JointModelFreeFlyer``; docs/derive.md,
            "Floating base"). Not with ``derivatives`` yet.
        mimic: ``independent`` (a ``<mimic>`` joint keeps its own coordinate, with a
            warning) or ``couple`` (it follows its leader, q_f = m q_l + o: the entry points
            take the independent joints only; docs/derive.md, "Mimic joints"). Not with
            ``root`` free-flyer yet. Recorded (as_dict, command_flags) only when ``couple``,
            so that a default folder's files do not change.
        regressor_form: ``auto`` (default), ``unrolled`` or ``loops``: how
            ``NAME_regressor`` is emitted (:mod:`derive.regressor_loops`; docs/performance.md,
            "Regressor loops"). Recorded only when not ``auto``.
    """

    params: ParamsKind = "standard"
    friction: tuple[FrictionKind, ...] = ()
    coulomb_width: float = COULOMB_WIDTH
    inertia: InertiaCheck = "strict"
    strict_urdf: bool = False
    derivatives: bool = False
    lenient_urdf: bool = False
    root: RootKind = "fixed"
    mimic: MimicKind = "independent"
    regressor_form: RegressorForm = "auto"

    def __post_init__(self) -> None:
        """Checks every field (OptionError names the command-line flag) and normalizes
        ``friction`` to a tuple and ``coulomb_width`` to a float."""
        check_params(self.params, "--params")
        object.__setattr__(self, "friction", check_friction(self.friction, "--friction"))
        object.__setattr__(self, "coulomb_width",
                           check_coulomb_width(self.coulomb_width, "--coulomb-width"))
        check_inertia(self.inertia, "--inertia-check")
        check_flag(self.derivatives, "--derivatives")
        check_flag(self.strict_urdf, "--strict-urdf")
        check_flag(self.lenient_urdf, "--lenient-urdf")
        if self.strict_urdf and self.lenient_urdf:
            raise OptionError("--lenient-urdf", "with --strict-urdf", "choose one of the two")
        check_root(self.root, "--root")
        check_mimic(self.mimic, "--mimic")
        check_regressor_form(self.regressor_form, "--regressor-form")
        if self.mimic == "couple" and self.root != "fixed":
            raise OptionError("--mimic", "couple with --root free-flyer",
                              "derive a free-flyer model with --mimic independent (coupled "
                              "mimic joints under a floating base are not supported yet)")
        if self.regressor_form == "loops" and self.mimic == "couple":
            raise OptionError("--regressor-form", "loops with --mimic couple",
                              "use --regressor-form auto or unrolled (the coupled regressor is "
                              "a projection of the full one, emitted unrolled)")
        if self.derivatives and self.root != "fixed":
            raise OptionError("--derivatives", "with --root free-flyer",
                              "derive a free-flyer model without --derivatives (its "
                              "derivatives with respect to the quaternion are not generated "
                              "yet)")

    def command_flags(self) -> str:
        """The options as command-line flags (empty for the defaults)."""
        flags = "" if self.params == "standard" else f" --params {self.params}"
        if self.friction:
            flags += f" --friction {','.join(self.friction)}"
            if "coulomb" in self.friction and self.coulomb_width != COULOMB_WIDTH:
                flags += f" --coulomb-width {self.coulomb_width!r}"
        if self.inertia != "strict":
            flags += f" --inertia-check {self.inertia}"
        if self.derivatives:
            flags += " --derivatives"
        if self.root != "fixed":
            flags += f" --root {self.root}"
        if self.mimic != "independent":
            flags += f" --mimic {self.mimic}"
        if self.regressor_form != "auto":
            flags += f" --regressor-form {self.regressor_form}"
        return flags

    def as_dict(self) -> dict:
        """JSON form, as recorded in the manifest (``mimic`` and ``regressor_form`` only when
        not the default)."""
        return {"params": self.params, "friction": list(self.friction),
                "coulomb_width": self.coulomb_width, "inertia": self.inertia,
                "derivatives": self.derivatives, "root": self.root,
                **({"mimic": self.mimic} if self.mimic != "independent" else {}),
                **({"regressor_form": self.regressor_form}
                   if self.regressor_form != "auto" else {})}

    @classmethod
    def from_dict(cls, d: dict) -> DeriveOptions:
        """Inverse of :meth:`as_dict`."""
        return cls(d["params"], tuple(d["friction"]), float(d["coulomb_width"]),
                   d.get("inertia", "strict"), derivatives=d.get("derivatives", False),
                   root=d.get("root", "fixed"), mimic=d.get("mimic", "independent"),
                   regressor_form=d.get("regressor_form", "auto"))


def read_tree(urdf: str | os.PathLike, options: DeriveOptions) -> KinematicTree:
    """The URDF's kinematic tree, read with the options' checks."""
    return load_tree(urdf, inertia=options.inertia, strict_urdf=options.strict_urdf,
                     root=options.root, mimic=options.mimic, lenient_urdf=options.lenient_urdf)


def build_symbolic(tree: KinematicTree, options: DeriveOptions) -> SymbolicModel:
    """The symbolic model of a tree with the given options."""
    return build_model(tree, params=options.params, friction=options.friction,
                       coulomb_width=options.coulomb_width)


def generate_code(urdf: str | os.PathLike, name: str | None = None,
                  label: str | None = None, options: DeriveOptions | None = None,
                  model: SymbolicModel | None = None) -> GeneratedCode:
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
    code = generate(model, name, label or urdf_label(urdf), options.command_flags(),
                    options.as_dict(), derivatives=options.derivatives,
                    regressor_form=options.regressor_form)
    source = Path(urdf).read_bytes()
    if hashlib.sha256(source).hexdigest() != tree.sha256:
        raise URDFSyntaxError(urdf, "file", "changed while it was read", "run derive again")
    return code.with_file(SOURCE_URDF, source)


def stale_files(folder: str | os.PathLike, code: GeneratedCode) -> list[str]:
    """Files of ``code`` that ``folder`` lacks or holds with other bytes."""
    folder = Path(folder)
    stale = []
    for fname, content in code.files.items():
        data = content if isinstance(content, bytes) else content.encode("utf-8")
        if not (folder / fname).is_file() or (folder / fname).read_bytes() != data:
            stale.append(fname)
    return stale


def derive(urdf: str | os.PathLike, out: str | os.PathLike = "generated",
           name: str | None = None, options: DeriveOptions | None = None,
           label: str | None = None, force: bool = False) -> Manifest:
    """Write ``out/NAME/`` for a URDF, compiling the C before it replaces anything.

    ``out/NAME`` must be missing, an empty folder or a folder armdyn generated, unchanged,
    for the same robot (:func:`same_robot`) with nothing else in it
    (:func:`derive.atomic.claim`); that is checked before the model is built, and the folder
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
        ensure_replaceable(Path(out) / name, MANIFEST_FILE, force=force)  # before the URDF
    tree = read_tree(urdf, options)
    name = name if name is not None else c_identifier(tree.name)
    label = label or urdf_label(urdf)
    target = Path(out) / name
    with claim(target, MANIFEST_FILE, force=force, identity=same_robot(tree, label)) as held:
        code = generate_code(urdf, name, label=label, options=options,
                             model=build_symbolic(tree, options))
        folder = write_folder(target, code.files, check=compile_library, marker=MANIFEST_FILE,
                              held=held)
    return dataclasses.replace(code.manifest, folder=folder)


def same_robot(tree: KinematicTree, label: str) -> Identity:
    """The test of a generated folder in the way of ``tree``'s: it may be replaced when it
    is the same robot derived again, with the same robot name from a URDF of the same
    label (the robot edited: joints added or renamed) or with the same robot name and
    joints (the URDF moved). The manifest records no absolute path (generated files do not
    depend on where they were made), so the label, as :func:`urdf_label` gives it, stands
    for the path."""
    def identity(doc: dict) -> tuple[str, str] | None:
        urdf = doc.get("urdf") if isinstance(doc.get("urdf"), dict) else {}
        mimic = doc.get("mimic") if isinstance(doc.get("mimic"), dict) else {}
        joints = mimic.get("full_joints") or [j.get("name") for j in doc.get("joints", [])
                                              if isinstance(j, dict)]
        if doc.get("robot_name") == tree.name and (urdf.get("path") == label
                                                   or set(joints) == set(tree.joint_names)):
            return None
        return (f"holds another robot, {doc.get('robot_name')!r} with {len(joints)} joints "
                f"(from {urdf.get('path')}), not {tree.name!r} with {len(tree.bodies)} "
                f"(from {label})", "nothing was changed: derive with --name NAME to write it "
                "beside, or with --force to replace it")
    return identity
