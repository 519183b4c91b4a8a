"""A generated folder ``DIR/NAME`` as the benchmarks see it, and the library ``load()`` opens."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from armdyn.derive import entry_points as registry
from armdyn.derive.errors import ArmdynError, GeneratedCodeError
from armdyn.derive.loader import CFLAGS, compile_flags, compile_library
from armdyn.derive.manifest import Manifest

from .errors import HarnessError


@dataclass(frozen=True)
class GeneratedCode:
    """An armdyn-generated folder and what its ``manifest.json`` says.

    Attributes:
        folder, name: ``DIR/NAME`` and NAME.
        nv, nq, n_params: velocities, positions, parameters.
        theta: the URDF's parameters (SI units), the manifest's order.
        entry_points: keys of the registry (:data:`armdyn.derive.entry_points.ENTRY_POINTS`)
            the folder's C API has as ``NAME_<key>``, in the registry's order.
    """

    folder: Path
    name: str
    nv: int
    nq: int
    n_params: int
    theta: tuple[float, ...]
    entry_points: tuple[str, ...]


def load_generated(folder: str | os.PathLike[str]) -> GeneratedCode:
    """Read ``DIR/NAME/manifest.json`` (:class:`armdyn.derive.manifest.Manifest`)."""
    folder = Path(folder).resolve()
    try:
        manifest = Manifest.read(folder)
    except GeneratedCodeError as exc:
        raise HarnessError(f"{exc} (expected a generated folder DIR/NAME)") from exc
    for path in (folder / manifest.c_files.source, folder / manifest.c_files.header):
        if not path.is_file():
            raise HarnessError(f"{path} not found (manifest name is {manifest.name!r})")
    keys = tuple(
        ep.key
        for ep in registry.ENTRY_POINTS
        if manifest.c_api.get(ep.key) == f"{manifest.name}_{ep.key}"
    )
    if manifest.nv < 1 or manifest.n_params < 1 or not keys:
        raise HarnessError(
            f"{folder / 'manifest.json'}: nv={manifest.nv}, "
            f"n_params={manifest.n_params}, no entry point NAME_<key>"
        )
    return GeneratedCode(
        folder,
        manifest.name,
        manifest.nv,
        manifest.nq,
        manifest.n_params,
        tuple(float(x) for x in manifest.theta),
        keys,
    )


def shipped_library(gen: GeneratedCode, library_flags: Sequence[str] = ()) -> Path:
    """The shared library ``load()`` opens for ``gen`` (compiled into the cache if needed).

    ``library_flags`` are appended to the loader's ``CFLAGS`` (the last ``-O`` wins), through
    the same :func:`armdyn.derive.loader.compile_library`, under another cache key.
    """
    try:
        return compile_library(gen.folder, tuple(library_flags))
    except ArmdynError as exc:
        raise HarnessError(f"compiling the library of {gen.folder}: {exc}") from exc


def library_cflags(
    library_flags: Sequence[str] = (), folder: str | os.PathLike[str] | None = None
) -> list[str]:
    """The compiler flags of the library: the loader's ``CFLAGS``, the optimization level
    the folder's manifest records (very large files: ``-O1``) and ``library_flags``."""
    if folder is None:
        return [*CFLAGS, *library_flags]
    flags, part_flags = compile_flags(Manifest.read(folder), tuple(library_flags))
    parts = sorted(part_flags)
    return [
        *flags,
        *([f"(parts {parts[0]}-{parts[-1]}: {' '.join(part_flags[parts[0]])})"] if parts else []),
    ]
