"""Which output folders armdyn may replace: the ownership of every command's output.

Only a missing path, an empty folder or a folder that armdyn wrote itself, unchanged, is
ever replaced. Every output folder carries a marker file (``manifest.json``,
``metrics.json``, ...) whose ``armdyn_output`` block holds armdyn's signature, the kind of
output and the sha256 of every other file armdyn put there (:func:`output_marker`); a
folder is armdyn's when that block is valid for the marker's kinds and every entry of the
folder is a regular file it lists. A listed file whose content differs from its recorded
sha256 is the user's: the folder is replaced only with ``force``. Anything else (a file, a
symlink, a device, a FIFO, a socket, a foreign folder, an armdyn folder with extra files,
the working folder or one of its ancestors) is refused by :func:`ensure_replaceable` before
any work starts, and again under the output's lock right before the swap of
:func:`armdyn.atomic_write.write_folder`. A writer that must decide from what is in the way
(derive: the same robot?) holds the lock from its check to its swap (:func:`claim`). Locks
live in the cache, never beside the output.

An application-level module: derive, sim and identify call it; it knows none of them (a
format-1 manifest's rule comes in as ``legacy``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import hashlib
import json
import os
import stat
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

from .derive.cache import cache_dir
from .derive.errors import OutputInTheWayError, OutputWriteError

MARKER_KEY = "armdyn_output"
"""Key of the signature block in an output folder's marker file."""
SIGNATURE = "armdyn"
MARKER_FORMAT = 1
"""Version of the signature block (not of the file around it)."""
KINDS = ("generated", "simulation", "study", "identification", "excitation", "controller")
"""What an output folder holds: ``armdyn derive``, ``simulate``, ``study``, ``identify``,
``excite`` or ``controller`` output."""
_SHOWN = 3  # extra files named in a refusal


def file_hashes(files: Mapping[str, str | bytes]) -> dict[str, str]:
    """sha256 (hex) of each file's bytes as :func:`write_folder` writes them, sorted by name."""
    return {name: hashlib.sha256(as_bytes(files[name])).hexdigest() for name in sorted(files)}


def output_marker(kind: str, files: Mapping[str, str | bytes]) -> dict:
    """The ``armdyn_output`` block of a marker file listing ``files`` (all but the marker).

    Args:
        kind: one of :data:`KINDS`.
        files: file name -> content of every other file of the folder.
    """
    if kind not in KINDS:
        raise ValueError(f"unknown output kind {kind!r}")
    return {
        "signature": SIGNATURE,
        "kind": kind,
        "format": MARKER_FORMAT,
        "files": file_hashes(files),
    }


def marker_files(data: object) -> dict[str, str] | None:
    """The files listed by a parsed marker file, or None if it lacks a valid signature block."""
    block = data.get(MARKER_KEY) if isinstance(data, dict) else None
    if not (
        isinstance(block, dict)
        and block.get("signature") == SIGNATURE
        and block.get("format") == MARKER_FORMAT
        and block.get("kind") in KINDS
    ):
        return None
    files = block.get("files")
    if not (
        isinstance(files, dict)
        and all(isinstance(k, str) and isinstance(v, str) for k, v in files.items())
    ):
        return None
    return files


MARKER_KINDS: dict[str, tuple[str, ...]] = {
    "manifest.json": ("generated",),
    "metrics.json": ("simulation", "study"),
    "estimates.json": ("identification",),
    "excitation.json": ("excitation",),
    "controller.json": ("controller",),
}
"""The kinds an output folder with each marker file may hold: ``armdyn simulate`` may
replace a study's folder, never a generated one."""

Identity = Callable[[dict], "tuple[str, str] | None"]
"""Given the parsed marker file of an armdyn folder in the way, (what it holds, the hint)
when it may not be replaced by this command's output (another robot), else None."""


Legacy = Callable[[dict, list[str]], "set[str] | None"]
"""Given a marker file without a signature block and the folder's entries, the files of an
older armdyn's output it stands for (then the folder counts as armdyn's), else None."""


@dataclasses.dataclass(frozen=True)
class Claim:
    """An output path held by :func:`claim` from its check to the swap of
    :func:`armdyn.atomic_write.write_folder`: no other armdyn writer can replace it
    meanwhile."""

    target: Path
    real: Path
    marker: str
    force: bool = False
    identity: Identity | None = None
    legacy: Legacy | None = None

    def check(self) -> None:
        """:func:`ensure_replaceable` with this claim's settings."""
        found = _obstacle(self.real, self.marker, self.force, self.identity, self.legacy)
        if found is not None:
            raise OutputInTheWayError(self.target, *found)


def ensure_replaceable(
    target: str | os.PathLike[str],
    marker: str,
    *,
    force: bool = False,
    identity: Identity | None = None,
    legacy: Legacy | None = None,
) -> None:
    """Refuse, before any work, an output path that armdyn may not replace.

    Args:
        target: the output folder, as the user gave it.
        marker: the name of the marker file armdyn writes in it (``manifest.json``,
            ``metrics.json``, ...: :data:`MARKER_KINDS`).
        force: replace an armdyn folder even if files in it were changed since armdyn wrote
            them, or ``identity`` objects (never a foreign folder or extra files).
        identity: a further test of an armdyn folder in the way (:data:`Identity`).
        legacy: the files of an older format's output (:data:`Legacy`).

    Raises:
        OutputInTheWayError: ``target`` is not missing, not an empty folder and not a
            folder armdyn wrote with only its own, unchanged files in it; nothing was
            changed or created.
    """
    Claim(Path(target), real_path(Path(target)), marker, force, identity, legacy).check()


@contextlib.contextmanager
def claim(
    target: str | os.PathLike[str],
    marker: str,
    *,
    force: bool = False,
    identity: Identity | None = None,
    legacy: Legacy | None = None,
) -> Iterator[Claim]:
    """Hold ``target`` for a writer from the check to the swap: :func:`ensure_replaceable`
    under the output's lock, which :func:`write_folder` given the claim keeps until its
    swap. A second writer of the same path waits (after a first check, so that a refusal
    does not wait), then checks what the first one wrote: two derives of different robots
    into one folder cannot both succeed.

    Raises:
        OutputInTheWayError: as :func:`ensure_replaceable`, before or after the wait.
        OutputWriteError: the lock cannot be created (the cache is not writable).
    """
    held = Claim(Path(target), real_path(Path(target)), marker, force, identity, legacy)
    with locked(held.target, before_wait=held.check):
        held.check()
        yield held


@contextlib.contextmanager
def locked(target: Path, before_wait: Callable[[], None] | None = None) -> Iterator[None]:
    """The exclusive lock of an output path (in the cache); ``before_wait`` runs first when
    another writer holds it."""
    lock = lock_file(target)
    try:
        # O_NOFOLLOW and no truncation: a planted symlink cannot make us clobber another file
        fd = os.open(lock, os.O_WRONLY | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o666)
    except OSError as err:
        raise OutputWriteError(
            lock, f"cannot be written ({err.strerror}); set ARMDYN_CACHE to a writable folder"
        ) from err
    with os.fdopen(fd, "w") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            if before_wait is not None:
                before_wait()
            fcntl.flock(fh, fcntl.LOCK_EX)
        yield
    # The lock file stays (in the cache): unlinking it would let a third writer lock a
    # different inode.


def real_path(target: Path) -> Path:
    """``target`` with its parent's symlinks resolved (the last component kept as it is)."""
    if target.name in ("", ".", ".."):
        return Path(os.path.realpath(target))
    return Path(os.path.realpath(target.parent)) / target.name


_Obstacle = tuple[str, tuple[str, ...], tuple[str, ...], str]
"""(what is in the way, extra entries, changed files, hint) for OutputInTheWayError."""


def _obstacle(
    real: Path, marker: str, force: bool, identity: Identity | None, legacy: Legacy | None
) -> _Obstacle | None:
    """What makes ``real`` unreplaceable, or None."""

    def plain(text: str) -> _Obstacle:
        return text, (), (), OutputInTheWayError.MOVE_AWAY

    try:
        st = os.lstat(real)
    except (FileNotFoundError, NotADirectoryError):
        parent = _parent_obstacle(real)
        return None if parent is None else plain(parent)
    except OSError as err:
        return plain(f"cannot be examined ({err.strerror})")
    if stat.S_ISLNK(st.st_mode):
        return plain(f"is a symbolic link (to {os.readlink(real)})")
    if not stat.S_ISDIR(st.st_mode):
        return plain(f"is {_type_name(st.st_mode)}, not an armdyn output folder")
    with contextlib.suppress(OSError):
        cwd = Path.cwd().resolve()
        if real == cwd or real in cwd.parents:
            return plain("is the working folder or one of its ancestors (give a folder below it)")
    try:
        entries = sorted(os.listdir(real))
    except OSError as err:
        return plain(f"is a folder that cannot be read ({err.strerror})")
    if not entries:
        return None  # an empty folder: nothing can be lost
    doc = _marker_doc(real, marker)
    listed = None if doc is None else _listed(doc, marker, entries, legacy)
    if doc is None or listed is None:
        return plain(f"is a folder armdyn did not write (no {marker} with armdyn's signature)")
    extra = tuple(
        e for e in entries if (e != marker and e not in listed) or not _is_regular(real / e)
    )
    if extra:
        return (
            f"is an armdyn output folder that also holds entries armdyn did not write: "
            f"{_names(extra)}",
            extra,
            (),
            OutputInTheWayError.MOVE_AWAY,
        )
    if force:
        return None
    changed = tuple(
        sorted(
            name for name, sha in listed.items() if sha is not None and _sha256(real / name) != sha
        )
    )
    if changed:
        return (
            f"is an armdyn output folder whose {_names(changed)} changed since armdyn wrote it",
            (),
            changed,
            "nothing was changed: move the changed files away, or pass --force to replace them",
        )
    found = identity(doc) if identity is not None else None
    if found is not None:
        return found[0], (), (), found[1]
    return None


def _names(names: tuple[str, ...]) -> str:
    more = f" and {len(names) - _SHOWN} more" if len(names) > _SHOWN else ""
    return ", ".join(names[:_SHOWN]) + more


def _sha256(path: Path) -> str | None:
    h = hashlib.sha256()
    try:
        with path.open("rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return None
    return h.hexdigest()


def _parent_obstacle(real: Path) -> str | None:
    """A missing target is fine unless its first existing ancestor is not a folder."""
    for parent in real.parents:
        try:
            st = os.stat(parent)
        except (FileNotFoundError, NotADirectoryError):
            continue
        except OSError as err:
            return f"cannot be examined ({err.strerror})"
        if not stat.S_ISDIR(st.st_mode):
            return f"cannot be created: {parent} is {_type_name(st.st_mode)}, not a folder"
        return None
    return None


def _type_name(mode: int) -> str:
    for test, name in (
        (stat.S_ISREG, "a regular file"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISDIR, "a folder"),
    ):
        if test(mode):
            return name
    return "a special file"


def _marker_doc(folder: Path, marker: str) -> dict | None:
    """The folder's parsed marker file, or None if it is not a readable JSON object."""
    path = folder / marker
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode) or os.lstat(path).st_size > 64 << 20:
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _listed(
    doc: dict, marker: str, entries: list[str], legacy: Legacy | None
) -> Mapping[str, str | None] | None:
    """File -> sha256 armdyn recorded (None where it recorded no hash), or None if the
    marker is not armdyn's for this kind of output."""
    files = marker_files(doc)
    if files is not None:
        kind = doc[MARKER_KEY].get("kind")
        return files if kind in MARKER_KINDS.get(marker, KINDS) else None
    old = None if legacy is None else legacy(doc, entries)
    return None if old is None else dict.fromkeys(old)


def _is_regular(path: Path) -> bool:
    try:
        return stat.S_ISREG(os.lstat(path).st_mode)
    except OSError:
        return False


def lock_file(target: Path) -> Path:
    """:func:`lock_path`, its folder created."""
    lock = lock_path(target)
    try:
        lock.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputWriteError(
            lock.parent,
            f"cannot be written ({err.strerror}); set ARMDYN_CACHE to a writable folder",
        ) from err
    return lock


def lock_path(target: str | os.PathLike[str]) -> Path:
    """The lock file of an output path: in the cache, named by the resolved path's sha256."""
    key = hashlib.sha256(os.fsencode(real_path(Path(target)))).hexdigest()
    return cache_dir() / "locks" / f"{key}.lock"


def as_bytes(content: str | bytes) -> bytes:
    """A file's content as written: text as UTF-8."""
    return content if isinstance(content, bytes) else content.encode("utf-8")
