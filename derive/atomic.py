"""Write a folder of files all at once, or not at all, and only where armdyn may.

Files go to a temporary sibling folder first; a check may run on it (e.g. compiling the C);
then the temporary folder replaces the target under an exclusive lock, so an interrupted
run (SIGINT, SIGTERM, a failing check) leaves the previous target intact and two writers
never mix their files. A writer that must decide from what is in the way (derive: the same
robot?) holds the lock from its check to its swap (:func:`claim`).

Only a missing path, an empty folder or a folder that armdyn wrote itself, unchanged, is
ever replaced. Every output folder carries a marker file (``manifest.json``,
``metrics.json``, ...) whose ``armdyn_output`` block holds armdyn's signature, the kind of
output and the sha256 of every other file armdyn put there (:func:`output_marker`); a
folder is armdyn's when that block is valid for the marker's kinds and every entry of the
folder is a regular file it lists. A listed file whose content differs from its recorded
sha256 is the user's: the folder is replaced only with ``force``. Anything else (a file, a
symlink, a device, a FIFO, a socket, a foreign folder, an armdyn folder with extra files,
the working folder or one of its ancestors) is refused by :func:`ensure_replaceable` before
any work starts and again under the lock right before the swap. Locks live in the cache,
never beside the output.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import hashlib
import json
import os
import shutil
import signal
import stat
import tempfile
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

from .errors import OutputInTheWayError, OutputWriteError

MARKER_KEY = "armdyn_output"
"""Key of the signature block in an output folder's marker file."""
SIGNATURE = "armdyn"
MARKER_FORMAT = 1
"""Version of the signature block (not of the file around it)."""
KINDS = ("generated", "simulation", "study", "identification", "excitation")
"""What an output folder holds: ``armdyn derive``, ``simulate``, ``study``, ``identify`` or
``excite`` output."""
_SHOWN = 3  # extra files named in a refusal


def file_hashes(files: Mapping[str, str | bytes]) -> dict[str, str]:
    """sha256 (hex) of each file's bytes as :func:`write_folder` writes them, sorted by name."""
    return {name: hashlib.sha256(_as_bytes(files[name])).hexdigest() for name in sorted(files)}


def output_marker(kind: str, files: Mapping[str, str | bytes]) -> dict:
    """The ``armdyn_output`` block of a marker file listing ``files`` (all but the marker).

    Args:
        kind: one of :data:`KINDS`.
        files: file name -> content of every other file of the folder.
    """
    if kind not in KINDS:
        raise ValueError(f"unknown output kind {kind!r}")
    return {"signature": SIGNATURE, "kind": kind, "format": MARKER_FORMAT,
            "files": file_hashes(files)}


def marker_files(data: object) -> dict[str, str] | None:
    """The files listed by a parsed marker file, or None if it lacks a valid signature block."""
    block = data.get(MARKER_KEY) if isinstance(data, dict) else None
    if not (isinstance(block, dict) and block.get("signature") == SIGNATURE
            and block.get("format") == MARKER_FORMAT and block.get("kind") in KINDS):
        return None
    files = block.get("files")
    if not (isinstance(files, dict) and all(isinstance(k, str) and isinstance(v, str)
                                            for k, v in files.items())):
        return None
    return files


MARKER_KINDS: dict[str, tuple[str, ...]] = {
    "manifest.json": ("generated",), "metrics.json": ("simulation", "study"),
    "estimates.json": ("identification",), "excitation.json": ("excitation",)}
"""The kinds an output folder with each marker file may hold: ``armdyn simulate`` may
replace a study's folder, never a generated one."""

Identity = Callable[[dict], "tuple[str, str] | None"]
"""Given the parsed marker file of an armdyn folder in the way, (what it holds, the hint)
when it may not be replaced by this command's output (another robot), else None."""


@dataclasses.dataclass(frozen=True)
class Claim:
    """An output path held by :func:`claim` from its check to the swap of
    :func:`write_folder`: no other armdyn writer can replace it meanwhile."""

    target: Path
    real: Path
    marker: str
    force: bool
    identity: Identity | None


def ensure_replaceable(target: str | os.PathLike, marker: str, *, force: bool = False,
                       identity: Identity | None = None) -> None:
    """Refuse, before any work, an output path that armdyn may not replace.

    Args:
        target: the output folder, as the user gave it.
        marker: the name of the marker file armdyn writes in it (``manifest.json``,
            ``metrics.json``, ...: :data:`MARKER_KINDS`).
        force: replace an armdyn folder even if files in it were changed since armdyn wrote
            them, or ``identity`` objects (never a foreign folder or extra files).
        identity: a further test of an armdyn folder in the way (:data:`Identity`).

    Raises:
        OutputInTheWayError: ``target`` is not missing, not an empty folder and not a
            folder armdyn wrote with only its own, unchanged files in it; nothing was
            changed or created.
    """
    _check(Path(target), _real(Path(target)), marker, force, identity)


@contextlib.contextmanager
def claim(target: str | os.PathLike, marker: str, *, force: bool = False,
          identity: Identity | None = None) -> Iterator[Claim]:
    """Hold ``target`` for a writer from the check to the swap: :func:`ensure_replaceable`
    under the output's lock, which :func:`write_folder` given the claim keeps until its
    swap. A second writer of the same path waits (after a first check, so that a refusal
    does not wait), then checks what the first one wrote: two derives of different robots
    into one folder cannot both succeed.

    Raises:
        OutputInTheWayError: as :func:`ensure_replaceable`, before or after the wait.
        OutputWriteError: the lock cannot be created (the cache is not writable).
    """
    target = Path(target)
    real = _real(target)

    def check() -> None:
        _check(target, real, marker, force, identity)

    with _locked(target, before_wait=check):
        check()
        yield Claim(target, real, marker, force, identity)


@contextlib.contextmanager
def _locked(target: Path, before_wait: Callable[[], None] | None = None) -> Iterator[None]:
    """The exclusive lock of an output path (in the cache); ``before_wait`` runs first when
    another writer holds it."""
    lock = _lock_file(target)
    try:
        # O_NOFOLLOW and no truncation: a planted symlink cannot make us clobber another file
        fd = os.open(lock, os.O_WRONLY | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o666)
    except OSError as err:
        raise OutputWriteError(lock, f"cannot be written ({err.strerror}); set ARMDYN_CACHE "
                               "to a writable folder") from err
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


def _real(target: Path) -> Path:
    """``target`` with its parent's symlinks resolved (the last component kept as it is)."""
    if target.name in ("", ".", ".."):
        return Path(os.path.realpath(target))
    return Path(os.path.realpath(target.parent)) / target.name


def _check(target: Path, real: Path, marker: str, force: bool = False,
           identity: Identity | None = None) -> None:
    found = _obstacle(real, marker, force, identity)
    if found is not None:
        raise OutputInTheWayError(target, *found)


_Obstacle = tuple[str, tuple[str, ...], tuple[str, ...], str]
"""(what is in the way, extra entries, changed files, hint) for OutputInTheWayError."""


def _obstacle(real: Path, marker: str, force: bool,
              identity: Identity | None) -> _Obstacle | None:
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
            return plain("is the working folder or one of its ancestors (give a folder "
                         "below it)")
    try:
        entries = sorted(os.listdir(real))
    except OSError as err:
        return plain(f"is a folder that cannot be read ({err.strerror})")
    if not entries:
        return None  # an empty folder: nothing can be lost
    doc = _marker_doc(real, marker)
    listed = None if doc is None else _listed(doc, marker, entries)
    if listed is None:
        return plain(f"is a folder armdyn did not write (no {marker} with armdyn's "
                     "signature)")
    extra = tuple(e for e in entries
                  if (e != marker and e not in listed) or not _is_regular(real / e))
    if extra:
        return (f"is an armdyn output folder that also holds entries armdyn did not write: "
                f"{_names(extra)}", extra, (), OutputInTheWayError.MOVE_AWAY)
    if force:
        return None
    changed = tuple(sorted(name for name, sha in listed.items()
                           if sha is not None and _sha256(real / name) != sha))
    if changed:
        return (f"is an armdyn output folder whose {_names(changed)} changed since armdyn "
                "wrote it", (), changed, "nothing was changed: move the changed files away, "
                "or pass --force to replace them")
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
    for test, name in ((stat.S_ISREG, "a regular file"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISDIR, "a folder")):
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


def _listed(doc: dict, marker: str, entries: list[str]) -> dict[str, str | None] | None:
    """File -> sha256 armdyn recorded (None where it recorded no hash), or None if the
    marker is not armdyn's for this kind of output."""
    files = marker_files(doc)
    if files is not None:
        kind = doc[MARKER_KEY].get("kind")
        return files if kind in MARKER_KINDS.get(marker, KINDS) else None
    if marker != "manifest.json":
        return None
    from .manifest import legacy_files  # the one transition rule of manifest format 1

    legacy = legacy_files(doc, entries)
    return None if legacy is None else dict.fromkeys(legacy)


def _is_regular(path: Path) -> bool:
    try:
        return stat.S_ISREG(os.lstat(path).st_mode)
    except OSError:
        return False


def _as_bytes(content: str | bytes) -> bytes:
    return content if isinstance(content, bytes) else content.encode("utf-8")


def _check_marker(files: Mapping[str, str | bytes], marker: str) -> None:
    """A programming error unless ``files[marker]`` lists exactly the other files."""
    others = {k: v for k, v in files.items() if k != marker}
    try:
        listed = marker_files(json.loads(files[marker]))
    except (KeyError, ValueError) as err:
        raise ValueError(f"write_folder: {marker} is missing or not JSON") from err
    if listed != file_hashes(others):
        raise ValueError(f"write_folder: {marker} does not list the folder's other files")


@contextlib.contextmanager
def _sigterm_as_exit() -> Iterator[None]:
    """Turn SIGTERM into SystemExit so that cleanup code runs."""
    def handler(signum, frame):  # noqa: ARG001
        raise SystemExit(128 + signum)

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not in the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def write_folder(target: str | os.PathLike, files: dict[str, str | bytes],
                 check: Callable[[Path], None] | None = None, *, marker: str,
                 force: bool = False, held: Claim | None = None) -> Path:
    """Atomically replace folder ``target`` with exactly ``files``, if armdyn may.

    Args:
        target: the folder to (re)create; its parent is created if needed.
        files: file name -> text (written as UTF-8) or bytes, flat; ``files[marker]`` is
            JSON whose ``armdyn_output`` block (:func:`output_marker`) lists all the others.
        check: called on the temporary folder before it replaces the target; an exception
            aborts the write and propagates.
        marker: the marker file's name (``manifest.json``, ``metrics.json``).
        force: as for :func:`ensure_replaceable`.
        held: the :func:`claim` of ``target`` this writer holds (its ``force`` and
            ``identity`` apply); without one the lock is taken for the swap only.

    Returns:
        The target path.

    Raises:
        OutputInTheWayError: ``target`` is in the way (see :func:`ensure_replaceable`),
            checked before anything is written and again right before the swap.
        OutputWriteError: a file or folder cannot be created, written or renamed; the
            previous target is intact. Exceptions of ``check`` propagate unchanged.
    """
    target = Path(target)
    _check_marker(files, marker)
    if held is not None and (held.target != target or held.marker != marker):
        raise ValueError(f"write_folder: {target} is not the claimed {held.target}")
    claimed = held is not None
    spec = held if held is not None else Claim(target, _real(target), marker, force, None)
    _check(target, spec.real, marker, spec.force, spec.identity)
    _lock_file(target)  # a cache that cannot hold the lock fails before the work
    try:
        _write_folder(spec, files, check, claimed)
    except OSError as err:
        if getattr(err, "armdyn_from_check", False):
            raise
        reason = err.strerror or type(err).__name__
        raise OutputWriteError(target, f"cannot be written ({reason}); check the output "
                               "folder's permissions and free space") from err
    return target


def _lock_file(target: Path) -> Path:
    """:func:`lock_path`, its folder created."""
    lock = lock_path(target)
    try:
        lock.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputWriteError(lock.parent, f"cannot be written ({err.strerror}); set "
                               "ARMDYN_CACHE to a writable folder") from err
    return lock


def lock_path(target: str | os.PathLike) -> Path:
    """The lock file of an output path: in the cache, named by the resolved path's sha256."""
    from .cache import cache_dir

    key = hashlib.sha256(os.fsencode(_real(Path(target)))).hexdigest()
    return cache_dir() / "locks" / f"{key}.lock"


def _write_folder(spec: Claim, files: dict[str, str | bytes],
                  check: Callable[[Path], None] | None, claimed: bool) -> None:
    real = spec.real
    real.parent.mkdir(parents=True, exist_ok=True)
    with _sigterm_as_exit():
        tmp = None
        try:
            with _signals_deferred():  # no temporary folder without its cleanup
                tmp = Path(tempfile.mkdtemp(prefix=f".{real.name}.tmp-", dir=real.parent))
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes 0700; the result is an ordinary folder
            for fname, content in files.items():
                (tmp / fname).write_bytes(_as_bytes(content))
            if check is not None:
                try:
                    check(tmp)
                except OSError as err:
                    err.armdyn_from_check = True
                    raise
            with _signals_deferred():  # the two renames of the swap happen together
                if claimed:
                    _swap(tmp, spec)
                else:
                    with _locked(spec.target):
                        _swap(tmp, spec)
        finally:
            if tmp is not None:
                with _signals_deferred():  # a second Ctrl-C must not stop the cleanup
                    shutil.rmtree(tmp, ignore_errors=True)


_DEFERRED = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def _signals_deferred() -> Iterator[Callable[[], bool]]:
    """Hold SIGINT and SIGTERM back during a short critical step; they act right after.

    Python runs signal handlers in the main thread whichever thread the signal hits (and
    CasADi or BLAS threads may), so the handlers are swapped for a recorder rather than
    the signals masked. Yields a function telling whether one arrived meanwhile. Outside
    the main thread signals cannot be handled there at all, and nothing is deferred.
    """
    got: list[int] = []

    def record(signum, frame):  # noqa: ARG001
        got.append(signum)

    try:
        previous = {s: signal.signal(s, record) for s in _DEFERRED}
    except ValueError:  # not in the main thread
        yield lambda: False
        return
    live = {s for s, h in previous.items() if h is not signal.SIG_IGN}
    try:
        yield lambda: any(s in live for s in got)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        for s in got:
            if callable(previous[s]):
                previous[s](s, None)  # e.g. KeyboardInterrupt, or SystemExit for SIGTERM
            elif previous[s] == signal.SIG_DFL:
                os.kill(os.getpid(), s)


def _swap(tmp: Path, spec: Claim) -> None:
    """Replace the target by ``tmp``; the caller holds the output's lock."""
    target, real = spec.target, spec.real
    # something may have appeared since the first check
    _check(target, real, spec.marker, spec.force, spec.identity)
    # ".old-" folders exist only inside the lock: any found now is from a killed writer.
    for stale in real.parent.glob(f".{_glob_escape(real.name)}.old-*"):
        shutil.rmtree(stale, ignore_errors=True)
    old = None
    if os.path.lexists(real):
        old = Path(tempfile.mkdtemp(prefix=f".{real.name}.old-", dir=real.parent))
        os.rename(real, old / "x")
    try:
        os.rename(tmp, real)
    except BaseException:
        if old is not None:
            os.rename(old / "x", real)
        raise
    finally:
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)


def _glob_escape(name: str) -> str:
    """``name`` with glob metacharacters escaped."""
    return "".join(f"[{c}]" if c in "*?[" else c for c in name)
