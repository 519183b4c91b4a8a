"""One entry of the compile cache: where it lives, its build record, its lock, and why it
cannot be used (:func:`problem`); :mod:`derive.cache` builds and returns entries."""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import shutil
import stat
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .errors import GeneratedCodeError

CACHE_FORMAT = 2
"""Version of the entry layout; part of every key, so older entries are never read."""
RECORD_SUFFIX = ".json"
"""The build record of ``LIB`` is ``LIB.json``."""
MISSING = "missing"  # no library and no record: an ordinary first build, no warning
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


def record_path(lib: Path) -> Path:
    return lib.with_name(lib.name + RECORD_SUFFIX)


def sha256_of(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def problem(lib: Path, key: str) -> str | None:
    """Why the entry cannot be used (:data:`MISSING` when it was never built), or None."""
    try:
        lib_stat = os.lstat(lib)
    except FileNotFoundError:
        lib_stat = None
    except OSError as err:
        return f"cannot be read ({err.strerror})"
    try:
        raw = _read_record(record_path(lib))
    except OSError as err:
        return f"its build record cannot be read ({err.strerror or err})"
    if lib_stat is None:
        return MISSING if raw is None else "the library is missing beside its build record"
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
        actual = sha256_of(lib)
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
def entry_lock(entry: Path, lib_name: str) -> Iterator[None]:
    """Hold the exclusive lock of one entry (created with its folder if needed)."""
    try:
        if not entry.is_dir() or entry.is_symlink():
            if os.path.lexists(entry):
                print(
                    f"armdyn: warning: {entry}: is not a cache folder; replacing it",
                    file=sys.stderr,
                )
                discard(entry)
            entry.mkdir(parents=True, exist_ok=True)
        # O_NOFOLLOW: a planted symlink cannot make us create or lock another file.
        fd = os.open(
            entry / f".{lib_name}.lock",
            os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0),
            0o666,
        )
    except OSError as err:
        raise unwritable(entry, err) from err
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # the lock file stays: unlinking it would let a third process lock
        # a different inode


def discard(path: Path) -> None:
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


def remove_leftovers(entry: Path, lib_name: str) -> None:
    """Remove temporary files of builds killed with SIGKILL (under the lock: none is live)."""
    lock = f".{lib_name}.lock"
    for path in entry.iterdir():
        if path.name.startswith(f".{lib_name}.") and path.name != lock:
            discard(path)


def write_file(path: Path, data: bytes) -> None:
    """Write ``data`` to a new file ``path`` (a temporary name; renamed by the caller)."""
    with open(path, "xb") as f:
        f.write(data)


def unwritable(entry: Path, err: OSError) -> GeneratedCodeError:
    return GeneratedCodeError(
        entry,
        f"the compile cache cannot be written "
        f"({err.strerror or err}); free space or set ARMDYN_CACHE to a "
        "writable folder",
    )
