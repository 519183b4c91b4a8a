"""A generated folder's shared library: its files checked against the manifest, its compile
flags, compiled once into the cache (:mod:`derive.cache`).

Nothing is compiled unverified: every file that the manifest lists (``NAME.c``, ``NAME.h``,
``source.urdf``) must have the sha256 that derive recorded (:func:`edited_files`), and the
cache checks its library against its build record.
"""

from __future__ import annotations

import hashlib
import os
import stat
import sys
from pathlib import Path

from . import fastcall
from .cache import Build, compile_cached_many
from .errors import GeneratedCodeError
from .manifest import MANIFEST_FILE, SOURCE_URDF, Manifest

CFLAGS = ("-std=c99", "-O1", "-fPIC", "-shared")
"""The loader's flags. -O1: the generated straight-line code runs as fast as at -O2 (within
±5 % on every entry point of UR5 and Panda, derivatives included) and compiles in 0.70-0.85×
the time (docs/performance.md, "Compiler flags of the loader"). A manifest may append an
optimization level of :data:`derive.manifest_fields.OPT_LEVELS` (the last ``-O`` wins)."""
KERNEL_OPT = ("-O2",)
"""The level of the parts before ``c_files.opt_from_part``: the regressor's loop kernel, C
loops that -O2 speeds up (docs/performance.md, "Regressor loops")."""


def edited_files(manifest: Manifest) -> dict[str, str]:
    """Files of a generated folder that differ from what derive wrote.

    Checks every file the manifest lists against its recorded sha256, that the C source
    and header are listed, and that the URDF's recorded sha256 agrees with the list.

    Args:
        manifest: the folder's manifest (``Manifest.read``; ``folder`` set).

    Returns:
        File name -> what is wrong with it, in file-name order; empty when all match.
    """
    return _checked_files(manifest)[0]


def _checked_files(manifest: Manifest) -> tuple[dict[str, str], dict[Path, str]]:
    """(problems as in :func:`edited_files`, path -> sha256 of the files that match)."""
    folder = manifest.folder_path
    problems: dict[str, str] = {}
    digests: dict[Path, str] = {}
    for name in (manifest.c_files.source, manifest.c_files.header):
        if name not in manifest.files:
            problems[name] = f"is not in the file list of {MANIFEST_FILE}"
    for name, recorded in sorted(manifest.files.items()):
        path = folder / name
        try:
            mode = os.lstat(path).st_mode
            if not stat.S_ISREG(mode):
                problems[name] = "is not a regular file"
                continue
            sha = hashlib.sha256(path.read_bytes()).hexdigest()
        except FileNotFoundError:
            problems[name] = f"is missing (listed in {MANIFEST_FILE})"
            continue
        except OSError as err:
            problems[name] = f"cannot be read ({err.strerror})"
            continue
        if sha != recorded:
            problems[name] = (
                f"differs from the sha256 that derive recorded in {MANIFEST_FILE} "
                "(edited after derive)"
            )
        else:
            digests[path] = sha
    urdf_sha = manifest.urdf.sha256
    if SOURCE_URDF in manifest.files and urdf_sha != manifest.files[SOURCE_URDF]:
        problems[MANIFEST_FILE] = (
            f"records a URDF sha256 that is not the one of its {SOURCE_URDF} (edited after derive)"
        )
    return dict(sorted(problems.items())), digests


def compile_folder(
    manifest: Manifest, extra_flags: tuple[str, ...] = (), allow_edited: bool = False
) -> Path:
    """The cached library of a read manifest's folder (see :func:`compile_library`); with
    ``allow_edited`` files that differ from the manifest are compiled anyway, with a warning
    line."""
    folder = manifest.folder_path
    problems, digests = _checked_files(manifest)
    if problems and not allow_edited:
        name, problem = next(iter(problems.items()))
        more = f" ({len(problems) - 1} more files differ too)" if len(problems) > 1 else ""
        raise GeneratedCodeError(
            folder / name,
            f"{problem}{more}; re-derive the folder (`{manifest.command}`) or restore the file",
        )
    if problems:
        verb = "differs" if len(problems) == 1 else "differ"
        print(
            f"armdyn: warning: {folder}: {', '.join(problems)} {verb} from what derive "
            f"recorded in {MANIFEST_FILE}; compiled anyway (allow_edited): the results are "
            "not what derive wrote",
            file=sys.stderr,
        )
    flags, part_flags = compile_flags(manifest, extra_flags)
    model = Build(
        [folder / manifest.c_files.source],
        [folder / manifest.c_files.header],
        folder,
        f"lib{manifest.name}.so",
        flags,
        folder,
        "regenerate the folder or check the compiler",
        parts=manifest.c_files.parts,
        digests=digests,
        part_flags=part_flags,
    )
    # the fast call path's extension (once per machine) compiles beside the model's parts,
    # sharing the cores, so that the first call of a new cache does not wait for it
    lib = compile_cached_many([model, *fastcall.companion_builds()])[0]
    if lib is None:  # pragma: no cover - the model's build is not optional: it raised
        raise GeneratedCodeError(folder, "the library was not built; check the compiler")
    return lib


def compile_flags(
    manifest: Manifest, extra_flags: tuple[str, ...] = ()
) -> tuple[tuple[str, ...], dict[int, tuple[str, ...]]]:
    """The compiler flags of a folder's library: for every part, and appended for some parts.

    ``CFLAGS``, the recorded optimization level (:func:`opt_flags`) and ``extra_flags``; with
    ``opt_from_part`` the level goes to the parts from that one on (the blocks), the others
    get :data:`KERNEL_OPT` (the regressor's loops). The manifest checked both when it was read
    (:class:`derive.manifest_fields.CFiles`: a level of ``OPT_LEVELS``, a part that exists).
    """
    c = manifest.c_files
    opt = opt_flags(manifest)
    if c.opt_from_part is None:
        return (*CFLAGS, *opt, *extra_flags), {}
    return (*CFLAGS, *extra_flags), {
        k: (*(opt if k >= c.opt_from_part else KERNEL_OPT), *extra_flags)
        for k in range(1, c.parts + 1)
    }


def opt_flags(manifest: Manifest) -> tuple[str, ...]:
    """The optimization level the manifest records for its C (none: ``CFLAGS``')."""
    return () if manifest.c_files.opt is None else (manifest.c_files.opt,)


def compile_library(folder: str | os.PathLike[str], extra_flags: tuple[str, ...] = ()) -> Path:
    """Compile a generated folder into a cached shared library.

    Raises:
        GeneratedCodeError: a file differs from the manifest (:func:`edited_files`).

    Returns:
        The path of the shared library; compiled only when not already cached.
    """
    return compile_folder(Manifest.read(folder), extra_flags)
