"""The manifest of a generated folder: the one contract between derive, loader and tools.

``DIR/NAME/manifest.json`` records what the generated C computes (joints, parameters, θ,
layouts, C symbols), where it came from (URDF path and sha256, the command, tool versions)
and, in its ``armdyn_output`` block, armdyn's signature and the sha256 of every other file
of the folder (see :mod:`armdyn.outputs`). This module is the only code that knows its keys.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from ..outputs import MARKER_KEY, marker_files, output_marker
from .errors import GeneratedCodeError, OptionError
from .manifest_fields import CFiles, Joint, Layouts, Limits, UrdfSource
from .manifest_maps import BaseMap, FrictionColumns, MimicMap
from .options import DeriveOptions

MANIFEST_FILE = "manifest.json"
SOURCE_URDF = "source.urdf"
"""The URDF's bytes, kept in the generated folder so that it can be verified alone."""
FORMAT = 2
"""Format of the manifest written and read by this version (1: before the file list)."""

_REGENERATE = "regenerate the folder with `armdyn derive`"


@dataclass(frozen=True)
class Manifest:
    """What one generated folder holds (the fields of ``manifest.json``, format 2).

    Attributes:
        name: the C identifier; files ``NAME.c``, ``NAME.h``, symbols ``NAME_*``.
        robot_name: the URDF's ``<robot name>``.
        urdf: the URDF's label (as the user named it) and sha256 (:class:`UrdfSource`).
        command: the ``armdyn derive`` command that regenerates the folder.
        nv, n_params: joints (degrees of freedom) and parameters.
        params: ``standard``, ``base`` (or another label for hand-written code).
        options: the derive options (:class:`derive.options.DeriveOptions`).
        gravity: (3,) gravity vector in m/s².
        joints: per joint in q order (:class:`Joint`: name, type, link, parent, limits,
            mimic).
        param_names, theta: names and values (p,) of the parameters of the URDF.
        standard_param_names, standard_theta: the 10 n standard ones.
        base: for base parameters, the columns and K (θ_b = K θ) (:class:`BaseMap`); None.
        friction: kinds, Coulomb width and columns per joint (:class:`FrictionColumns`);
            None without friction.
        c_api: entry point -> C symbol.
        c_files: the C files and how they compile (:class:`CFiles`).
        layouts: per entry point its inputs and output shapes, per input its size
            (:class:`Layouts`).
        warnings: what the URDF reader noted, one line each, naming no file (see
            :attr:`urdf_warnings`).
        tools: library -> version.
        casadi_external: entry point -> CasADi external symbol.
        root: ``fixed`` or ``free-flyer`` (a manifest written before roots existed reads
            as ``fixed``).
        nq: configuration coordinates: nv, or nv + 1 with a free-flyer base (q = [x, y, z,
            qx, qy, qz, qw, joints]); read as nv when absent.
        mimic: with ``--mimic couple`` and mimic joints, the coupling (:class:`MimicMap`:
            per follower its leader, multiplier and offset; q_full = G q + offset);
            ``joints`` then lists the independent joints only. None (and absent from the
            file) otherwise.
        files: every other file of the folder -> sha256 of its bytes.
        folder: the folder it was read from or written to (not stored in the file).
    """

    name: str
    robot_name: str
    urdf: UrdfSource
    command: str
    nv: int
    n_params: int
    params: str
    options: DeriveOptions
    gravity: list[float]
    joints: tuple[Joint, ...]
    param_names: list[str]
    theta: list[float]
    standard_param_names: list[str]
    standard_theta: list[float]
    base: BaseMap | None
    friction: FrictionColumns | None
    c_api: dict[str, str]
    c_files: CFiles
    layouts: Layouts
    warnings: list[str]
    tools: dict[str, str]
    casadi_external: dict[str, str]
    root: str = "fixed"
    nq: int = -1
    mimic: MimicMap | None = None
    files: dict[str, str] = field(default_factory=dict)
    folder: Path | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        """nq defaults to nv (a fixed base)."""
        if self.nq < 0:
            object.__setattr__(self, "nq", self.nv)

    @property
    def folder_path(self) -> Path:
        """:attr:`folder`, which every manifest read from or written to a folder has.

        Raises:
            TypeError: the manifest was made in memory (``folder`` is None).
        """
        if self.folder is None:
            raise TypeError(f"the manifest of {self.name!r} has no folder")
        return self.folder

    @property
    def urdf_warnings(self) -> list[str]:
        """:attr:`warnings` as the user reads them, each prefixed with the URDF's path as
        given to derive (the recorded lines name no file, so that they depend only on the
        URDF's content)."""
        return [f"{self.urdf.path}: {w}" for w in self.warnings]

    @property
    def joint_names(self) -> list[str]:
        """Joint names in q order."""
        return [j.name for j in self.joints]

    @property
    def limits(self) -> list[Limits]:
        """Each joint's limits, with the defaults of :class:`Limits`."""
        return [j.limits for j in self.joints]

    def output_shapes(self, key: str) -> list[tuple[int, ...]]:
        """Shapes of the outputs of entry point ``key``, in C argument order.

        Raises:
            KeyError: the folder has no entry point ``key``.
        """
        return self.layouts.entries[key].shapes

    def with_files(self, files: dict[str, str | bytes]) -> Manifest:
        """This manifest listing ``files`` (every file of the folder but the manifest)."""
        return dataclasses.replace(self, files=output_marker("generated", files)["files"])

    def to_dict(self) -> dict[str, Any]:
        """The JSON document, in the file's key order."""
        doc: dict[str, Any] = {"format": FORMAT}
        doc[MARKER_KEY] = {**output_marker("generated", {}), "files": dict(self.files)}
        for f in dataclasses.fields(self):
            if f.name not in ("files", "folder") and not (f.name == "mimic" and self.mimic is None):
                doc[f.name] = _to_json(getattr(self, f.name))
        return doc

    def to_json(self) -> str:
        """The text of ``manifest.json`` (indented JSON, one final newline)."""
        return json.dumps(self.to_dict(), indent=2) + "\n"

    @classmethod
    def from_dict(
        cls, doc: object, path: str | os.PathLike[str] = MANIFEST_FILE, folder: Path | None = None
    ) -> Manifest:
        """Check a parsed manifest; ``path`` is named in errors.

        Raises:
            GeneratedCodeError: not an object, another format, missing or mistyped keys.
        """
        if not isinstance(doc, dict):
            raise GeneratedCodeError(path, f"is not a JSON object; {_REGENERATE}")
        if doc.get("format") != FORMAT:
            raise GeneratedCodeError(
                path,
                f"has manifest format {doc.get('format')!r}, this "
                f"armdyn reads format {FORMAT}; {_REGENERATE}",
            )
        files = marker_files(doc)
        if files is None or doc[MARKER_KEY].get("kind") != "generated":
            raise GeneratedCodeError(
                path,
                f"lacks a valid {MARKER_KEY} block (armdyn's "
                f"signature and file list); {_REGENERATE}",
            )
        fields = [f for f in dataclasses.fields(cls) if f.name not in ("files", "folder")]
        missing = [f.name for f in fields if f.name not in doc and f.name not in _OPTIONAL]
        if missing:
            raise GeneratedCodeError(
                path,
                f"lacks {', '.join(missing)} (edited, or written "
                f"by another version); {_REGENERATE}",
            )
        wrong = [
            f.name for f in fields if f.name in doc and not _typed(doc[f.name], _TYPES[f.name])
        ]
        if wrong:
            raise GeneratedCodeError(
                path, f"has {', '.join(wrong)} of the wrong type (edited?); {_REGENERATE}"
            )
        if doc.get("root", "fixed") not in ("fixed", "free-flyer"):
            raise GeneratedCodeError(
                path, f"has root {doc['root']!r}, not fixed or free-flyer (edited?); {_REGENERATE}"
            )
        try:
            values = {
                f.name: _PARSE.get(f.name, _same)(doc[f.name]) for f in fields if f.name in doc
            }
        except (ValueError, OptionError) as err:
            raise GeneratedCodeError(path, f"has {err} (edited?); {_REGENERATE}") from err
        return cls(**values, files=files, folder=folder)

    @classmethod
    def read(cls, folder: str | os.PathLike[str]) -> Manifest:
        """Read and check ``folder/manifest.json``.

        Raises:
            GeneratedCodeError: the file is missing, unreadable, not JSON, of another
                format, or lacks keys; the message says to regenerate the folder.
        """
        folder = Path(folder)
        path = folder / MANIFEST_FILE
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError as err:
            raise GeneratedCodeError(
                folder, f"has no {MANIFEST_FILE}; run `armdyn derive URDF` to generate it"
            ) from err
        except (OSError, ValueError) as err:
            raise GeneratedCodeError(
                path, f"is not a readable JSON manifest; {_REGENERATE}"
            ) from err
        try:
            doc = json.loads(text)
        except ValueError as err:
            raise GeneratedCodeError(
                path, f"is not a readable JSON manifest; {_REGENERATE}"
            ) from err
        return cls.from_dict(doc, path, folder)

    def write(self, folder: str | os.PathLike[str]) -> Path:
        """Write ``folder/manifest.json`` as it is (no atomic swap: for hand-made folders).

        Returns:
            The file's path.
        """
        path = Path(folder) / MANIFEST_FILE
        path.write_text(self.to_json(), encoding="utf-8", newline="\n")
        return path


_TYPES: dict[str, type | tuple[type, ...]] = {
    "name": str,
    "robot_name": str,
    "urdf": dict,
    "command": str,
    "nv": int,
    "n_params": int,
    "params": str,
    "options": dict,
    "gravity": list,
    "joints": list,
    "param_names": list,
    "theta": list,
    "standard_param_names": list,
    "standard_theta": list,
    "base": (dict, type(None)),
    "friction": (dict, type(None)),
    "c_api": dict,
    "c_files": dict,
    "layouts": dict,
    "warnings": list,
    "tools": dict,
    "casadi_external": dict,
    "root": str,
    "nq": int,
    "mimic": (dict, type(None)),
}
_OPTIONAL = ("root", "nq", "mimic")
"""Keys added after format 2 was fixed: absent in older manifests, read with defaults."""


def _same(value: Any) -> Any:
    return value


def _joints(doc: list[Any]) -> tuple[Joint, ...]:
    return tuple(Joint.from_json(j, f"joint {k}") for k, j in enumerate(doc))


_T = TypeVar("_T")


def _optional(parse: Callable[[Any], _T]) -> Callable[[Any], _T | None]:
    return lambda doc: None if doc is None else parse(doc)


_PARSE: dict[str, Callable[[Any], Any]] = {
    "urdf": UrdfSource.from_json,
    "options": DeriveOptions.from_dict,
    "joints": _joints,
    "base": _optional(BaseMap.from_json),
    "friction": _optional(FrictionColumns.from_json),
    "c_files": CFiles.from_json,
    "layouts": Layouts.from_json,
    "mimic": _optional(MimicMap.from_json),
}
"""Fields read into records (the others are JSON values as they are)."""


def _to_json(value: Any) -> Any:
    """A field as JSON: records by their ``to_json``, the options by ``as_dict``."""
    if isinstance(value, DeriveOptions):
        return value.as_dict()
    if isinstance(value, tuple) and value and isinstance(value[0], Joint):
        return [j.to_json() for j in value]
    return value.to_json() if hasattr(value, "to_json") else value


def _typed(value: object, kind: type | tuple[type, ...]) -> bool:
    return isinstance(value, kind) and not (kind is int and isinstance(value, bool))


def legacy_files(doc: object, entries: list[str]) -> set[str] | None:
    """The files of a format-1 generated folder, if ``entries`` are exactly those.

    Format 1 recorded no file list. Such a folder counts as armdyn's (so that re-deriving
    replaces it once) only when it holds exactly ``NAME.c``, ``NAME.h``, ``manifest.json``
    and :data:`SOURCE_URDF` with NAME from the manifest; otherwise None.
    """
    if not (
        isinstance(doc, dict)
        and doc.get("format") == 1
        and MARKER_KEY not in doc
        and isinstance(doc.get("name"), str)
    ):
        return None
    files = {f"{doc['name']}.c", f"{doc['name']}.h", SOURCE_URDF}
    return files if set(entries) == files | {MANIFEST_FILE} else None
