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
import fcntl
import hashlib
import json
import os
import shutil
import stat
import subprocess
import sys
import tempfile
import time
import typing
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

from .errors import CompilerError, GeneratedCodeError

CACHE_FORMAT = 2
"""Version of the entry layout; part of every key, so older entries are never read."""
RECORD_SUFFIX = ".json"
"""The build record of ``LIB`` is ``LIB.json``."""
_MISSING = "missing"  # no library and no record: an ordinary first build, no warning
_CHUNK = 1 << 20


def cache_dir() -> Path:
    """The folder holding compiled libraries."""
    if os.environ.get("ARMDYN_CACHE"):
        return Path(os.environ["ARMDYN_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "armdyn"


def compiler() -> str:
    """The C compiler: ``$CC``, else ``cc``."""
    return os.environ.get("CC", "cc")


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
    part_flags = dict(sorted((part_flags or {}).items()))
    key = _key(sources, headers, flags, parts, digests or {}, part_flags)
    entry = cache_dir() / key
    lib = entry / lib_name
    if _problem(lib, key) is None:  # the hot path: one stat, one small read, one hash
        return lib
    with _entry_lock(entry, lib_name):
        problem = _problem(lib, key)
        if problem is None:  # built by another process while this one waited
            return lib
        try:
            if problem != _MISSING:
                print(f"armdyn: warning: {lib}: {problem}; rebuilding it", file=sys.stderr)
                _discard(lib)
                _discard(_record_path(lib))
            _remove_leftovers(entry, lib_name)
            _build(lib, key, list(sources), include, flags, where, hint, parts, part_flags)
        except OSError as err:
            raise _unwritable(entry, err) from err
    return lib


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


def _record_path(lib: Path) -> Path:
    return lib.with_name(lib.name + RECORD_SUFFIX)


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def _problem(lib: Path, key: str) -> str | None:
    """Why the entry cannot be used (:data:`_MISSING` when it was never built), or None."""
    try:
        lib_stat = os.lstat(lib)
    except FileNotFoundError:
        lib_stat = None
    except OSError as err:
        return f"cannot be read ({err.strerror})"
    try:
        raw = _read_record(_record_path(lib))
    except OSError as err:
        return f"its build record cannot be read ({err.strerror or err})"
    if lib_stat is None:
        return _MISSING if raw is None else "the library is missing beside its build record"
    if not stat.S_ISREG(lib_stat.st_mode):
        return f"is {_type_name(lib_stat.st_mode)}, not a library file"
    if raw is None:
        return "has no build record (an interrupted build or a copied file)"
    try:
        record = json.loads(raw)
        size, sha = int(record["size"]), str(record["sha256"])
        owner = (record["key"], record["file"])
    except (ValueError, TypeError, KeyError):
        return "its build record is not valid"
    if owner != (key, lib.name):
        return "its build record belongs to another entry (a copied file)"
    if lib_stat.st_size != size:
        return f"is {lib_stat.st_size} bytes, its build record says {size} (truncated or replaced)"
    try:
        actual = _sha256(lib)
    except OSError as err:
        return f"cannot be read ({err.strerror})"
    if actual != sha:
        return "its content differs from its build record (damaged or replaced)"
    return None


def _read_record(path: Path) -> bytes | None:
    """The record's bytes, None when absent; OSError for anything but a regular file."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return None
    if not stat.S_ISREG(mode):  # never open a FIFO (it would block) or follow a link
        raise OSError(f"it is {_type_name(mode)}")
    return path.read_bytes()


def _type_name(mode: int) -> str:
    for test, name in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISLNK, "a symbolic link"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "a special file"


@contextlib.contextmanager
def _entry_lock(entry: Path, lib_name: str) -> Iterator[None]:
    """Hold the exclusive lock of one entry (created with its folder if needed)."""
    try:
        if not entry.is_dir() or entry.is_symlink():
            if os.path.lexists(entry):
                print(
                    f"armdyn: warning: {entry}: is not a cache folder; replacing it",
                    file=sys.stderr,
                )
                _discard(entry)
            entry.mkdir(parents=True, exist_ok=True)
        # O_NOFOLLOW: a planted symlink cannot make us create or lock another file.
        fd = os.open(
            entry / f".{lib_name}.lock",
            os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0),
            0o666,
        )
    except OSError as err:
        raise _unwritable(entry, err) from err
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # the lock file stays: unlinking it would let a third process lock
        # a different inode


def _discard(path: Path) -> None:
    """Remove a file or folder atomically (renamed aside first); absent is fine."""
    if not os.path.lexists(path):
        return
    aside = Path(tempfile.mkdtemp(prefix=f".{path.name}.bad-", dir=path.parent))
    try:
        os.rename(path, aside / "x")
    except FileNotFoundError:  # removed meanwhile by another process
        pass
    finally:
        shutil.rmtree(aside, ignore_errors=True)


def _remove_leftovers(entry: Path, lib_name: str) -> None:
    """Remove temporary files of builds killed with SIGKILL (under the lock: none is live)."""
    lock = f".{lib_name}.lock"
    for path in entry.iterdir():
        if path.name.startswith(f".{lib_name}.") and path.name != lock:
            _discard(path)


def _write_file(path: Path, data: bytes) -> None:
    """Write ``data`` to a new file ``path`` (a temporary name; renamed by the caller)."""
    with open(path, "xb") as f:
        f.write(data)


def _build(
    lib: Path,
    key: str,
    sources: list[Path],
    include: Path,
    flags: tuple[str, ...],
    where: Path,
    hint: str,
    parts: int,
    part_flags: Mapping[int, tuple[str, ...]] | None = None,
) -> None:
    """Compile into temporary files beside ``lib``, then rename library and record in."""
    fd, tmp = tempfile.mkstemp(prefix=f".{lib.name}.", suffix=".tmp", dir=lib.parent)
    os.close(fd)
    record_tmp = f"{tmp}{RECORD_SUFFIX}"
    objects = [f"{tmp}.{k}.o" for k in range(len(sources) * parts)] if parts > 1 else []
    if parts > 1:
        extra = part_flags or {}
        steps = [
            [
                [
                    compiler(),
                    *flags,
                    *extra.get(part, ()),
                    "-c",
                    f"-DARMDYN_PART={part}",
                    f"-I{include}",
                    str(src),
                    "-o",
                    objects[i * parts + part - 1],
                ]
                for i, src in enumerate(sources)
                for part in range(1, parts + 1)
            ],
            [[compiler(), *flags, *objects, "-o", tmp, "-lm"]],
        ]
    else:
        steps = [[[compiler(), *flags, f"-I{include}", *map(str, sources), "-o", tmp, "-lm"]]]
    try:
        for commands in steps:
            _run_all(commands, where, hint)
        record = {
            "key": key,
            "file": lib.name,
            "size": os.path.getsize(tmp),
            "sha256": _sha256(Path(tmp)),
            "compiler": compiler(),
        }
        _write_file(Path(record_tmp), json.dumps(record, indent=1).encode())
        os.replace(tmp, lib)  # atomic: a reader sees no half-written library
        os.replace(record_tmp, _record_path(lib))  # last: the entry is complete
    finally:  # also on KeyboardInterrupt or SIGTERM (SystemExit): no stray temp file
        for path in (tmp, record_tmp, *objects):
            if os.path.lexists(path):
                os.unlink(path)


def _unwritable(entry: Path, err: OSError) -> GeneratedCodeError:
    return GeneratedCodeError(
        entry,
        f"the compile cache cannot be written "
        f"({err.strerror or err}); free space or set ARMDYN_CACHE to a "
        "writable folder",
    )


def _cores() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _run_all(commands: list[list[str]], where: Path, hint: str) -> None:
    """Run compiler commands, as many at once as there are cores, started in the given
    order; raise CompilerError for the first failure (in that order)."""
    procs: list[tuple[subprocess.Popen[bytes], typing.IO[bytes]]] = []
    with contextlib.ExitStack() as files:
        try:
            for cmd in commands:
                while sum(p.poll() is None for p, _ in procs) >= _cores():
                    time.sleep(0.005)
                # stderr to a file, not a pipe: a full pipe would block a waiting compiler
                err_file = files.enter_context(tempfile.TemporaryFile())
                try:
                    procs.append(
                        (
                            subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err_file),
                            err_file,
                        )
                    )
                except FileNotFoundError as err:
                    raise CompilerError(
                        where, f"C compiler {compiler()!r} not found; install gcc or set $CC"
                    ) from err
                except OSError as err:
                    raise CompilerError(
                        where,
                        f"C compiler {compiler()!r} cannot be run "
                        f"({err.strerror}); install gcc or set $CC",
                    ) from err
            for p, _ in procs:
                p.wait()
        finally:
            for p, _ in procs:  # an interrupt must not leave compilers running
                if p.poll() is None:
                    p.kill()
                    p.wait()
        for p, err_out in procs:
            if p.returncode != 0:
                err_out.seek(0)
                stderr = err_out.read().decode("utf-8", "replace")
                tail = "\n".join(stderr.strip().splitlines()[-5:])
                raise CompilerError(
                    where, f"{compiler()} failed (exit {p.returncode}); {hint}", tail
                )
