"""The compile cache: C sources built once into shared libraries, verified before every use.

An entry is ``cache_dir()/KEY/LIB`` beside its build record ``KEY/LIB.json``; KEY is the
sha256 of the cache format, the compiler command, the flags and every source and header
(names and bytes). The record holds the KEY, the file name, the size and the sha256 of the
library as it was built.

A library is returned only when its record parses, names this KEY and LIB, and the library
is a regular file of the recorded size and sha256. That check runs on every call, *before*
anyone opens the library: ``dlopen`` of a truncated ELF can kill the process with SIGBUS.
A damaged, empty, foreign or unreadable entry is removed (only that entry) and rebuilt,
with one warning line on stderr; if it cannot be rebuilt the error says why.

Builds write to temporary names inside the entry's folder and rename into place, library
first, record last, under an exclusive ``flock`` of ``KEY/.LIB.lock``: processes starting
together with an empty cache build once, the others wait and then verify.
"""

from __future__ import annotations

import contextlib
import hashlib
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path

from .cache_build import Build, Entry, build_many
from .cache_entry import (
    CACHE_FORMAT,
    RECORD_SUFFIX,
    cache_dir,
    compiler,
    entry_lock,
    problem,
)
from .errors import GeneratedCodeError


def clear_cache() -> None:
    """Remove every cached library."""
    shutil.rmtree(cache_dir(), ignore_errors=True)


def compile_cached(
    sources: Sequence[Path],
    headers: Sequence[Path],
    include: Path,
    lib_name: str,
    flags: tuple[str, ...],
    where: Path,
    hint: str,
    parts: int = 1,
    digests: Mapping[Path, str] | None = None,
    part_flags: Mapping[int, tuple[str, ...]] | None = None,
) -> Path:
    """Compile C sources into a verified shared library in the cache, keyed by their hash.

    Args:
        sources, headers: the files; all of them (and the command) make the cache key.
        include: folder passed with ``-I``.
        lib_name: file name of the library, e.g. ``libarm3.so``.
        flags: compiler flags.
        where: the folder named in errors.
        hint: what the user should do when the compiler fails.
        parts: with more than 1, each source is compiled that many times at once, with
            ``-DARMDYN_PART=1..parts`` (generated files split their functions that way),
            and the objects are linked: the cores share a large file's compile time.
        digests: sha256 (hex) of sources or headers the caller has just read and checked
            (e.g. against a manifest); those files are not read again for the key.
        part_flags: flags appended for some parts only (part -> flags; with ``parts`` > 1).

    Returns:
        The library's path, checked against its build record; compiled only when no intact
        entry exists.

    Raises:
        CompilerError: the compiler is missing or fails.
        GeneratedCodeError: a source is missing, or the cache cannot be written.
    """
    build = Build(
        sources, headers, include, lib_name, flags, where, hint, parts, digests, part_flags
    )
    lib = compile_cached_many([build])[0]
    if lib is None:  # pragma: no cover - only optional builds come back as None
        raise GeneratedCodeError(where, hint)
    return lib


def compile_cached_many(builds: Sequence[Build]) -> list[Path | None]:
    """:func:`compile_cached` of several libraries, their compilers run together on the
    cores (a generated model's parts and the fast call path's extension, say).

    Returns:
        Each library's path, or None for an ``optional`` build that failed.

    Raises:
        As :func:`compile_cached`, for the first build (in order) that is not optional.
    """
    entries = []
    for b in builds:
        part_flags = dict(sorted((b.part_flags or {}).items()))
        key = _key(b.sources, b.headers, b.flags, b.parts, b.digests or {}, part_flags)
        entries.append(Entry(b, key, cache_dir() / key / b.lib_name, part_flags))
    todo = [e for e in entries if problem(e.lib, e.key) is not None]  # the hot path: none
    failed: set[str] = set()
    if todo:
        with contextlib.ExitStack() as locks:
            for e in sorted(todo, key=lambda e: str(e.lib)):  # one lock order: no deadlock
                locks.enter_context(entry_lock(e.lib.parent, e.build.lib_name))
            failed = build_many([e for e in todo if problem(e.lib, e.key) is not None])
    return [None if str(e.lib) in failed else e.lib for e in entries]


def _key(
    sources: Sequence[Path],
    headers: Sequence[Path],
    flags: tuple[str, ...],
    parts: int,
    digests: Mapping[Path, str],
    part_flags: Mapping[int, tuple[str, ...]] | None = None,
) -> str:
    """sha256 of the format, the command and each file's name and sha256, cut to 32 digits."""
    per_part = [f"part{k}:{' '.join(v)}" for k, v in (part_flags or {}).items()]
    digest = hashlib.sha256(
        " ".join(
            (f"armdyn-cache-{CACHE_FORMAT}", compiler(), *flags, f"parts={parts}", *per_part)
        ).encode()
    )
    for f in (*sources, *headers):
        sha = digests.get(f)
        if sha is None:
            try:
                sha = hashlib.sha256(f.read_bytes()).hexdigest()
            except OSError as err:
                raise GeneratedCodeError(f, "is missing; regenerate with `armdyn derive`") from err
        digest.update(f"\0{f.name}\0{sha}".encode())
    return digest.hexdigest()[:32]


__all__ = [
    "CACHE_FORMAT",
    "RECORD_SUFFIX",
    "Build",
    "cache_dir",
    "clear_cache",
    "compile_cached",
    "compile_cached_many",
    "compiler",
]
