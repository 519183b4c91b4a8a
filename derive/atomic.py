"""Write a folder of files all at once, or not at all.

Files go to a temporary sibling folder first; a check may run on it (e.g. compiling the C);
then the temporary folder replaces the target under an exclusive lock, so an interrupted
run (SIGINT, SIGTERM, a failing check) leaves the previous target intact and two writers
never mix their files.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import signal
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

from .errors import OutputWriteError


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
                 check: Callable[[Path], None] | None = None) -> Path:
    """Atomically replace folder ``target`` with exactly ``files``.

    Args:
        target: the folder to (re)create; its parent is created if needed.
        files: file name -> text (written as UTF-8) or bytes, flat.
        check: called on the temporary folder before it replaces the target; an exception
            aborts the write and propagates.

    Returns:
        The target path.

    Raises:
        OutputWriteError: a file or folder cannot be created, written or renamed; the
            previous target is intact. Exceptions of ``check`` propagate unchanged.
    """
    target = Path(target)
    try:
        return _write_folder(target, files, check)
    except OSError as err:
        if getattr(err, "armdyn_from_check", False):
            raise
        reason = err.strerror or type(err).__name__
        raise OutputWriteError(target, f"cannot be written ({reason}); check the output "
                               "folder's permissions and free space") from err


def _write_folder(target: Path, files: dict[str, str | bytes],
                  check: Callable[[Path], None] | None) -> Path:
    target.parent.mkdir(parents=True, exist_ok=True)
    with _sigterm_as_exit():
        tmp = None
        try:
            with _signals_deferred():  # no temporary folder without its cleanup
                tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=target.parent))
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes 0700; the result is an ordinary folder
            for fname, content in files.items():
                if isinstance(content, bytes):
                    (tmp / fname).write_bytes(content)
                else:
                    (tmp / fname).write_text(content, encoding="utf-8", newline="\n")
            if check is not None:
                try:
                    check(tmp)
                except OSError as err:
                    err.armdyn_from_check = True
                    raise
            with _signals_deferred():  # the two renames of the swap happen together
                _swap(tmp, target)
        finally:
            if tmp is not None:
                with _signals_deferred():  # a second Ctrl-C must not stop the cleanup
                    shutil.rmtree(tmp, ignore_errors=True)
    return target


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


def _swap(tmp: Path, target: Path) -> None:
    lock_path = target.parent / f".{target.name}.lock"
    # O_NOFOLLOW and no truncation: a planted symlink cannot make us clobber another file.
    fd = os.open(lock_path, os.O_WRONLY | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o666)
    with os.fdopen(fd, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        # ".old-" folders exist only inside this lock: any found now is from a killed writer.
        for stale in target.parent.glob(f".{_glob_escape(target.name)}.old-*"):
            shutil.rmtree(stale, ignore_errors=True)
        old = None
        if os.path.lexists(target):
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
            os.rename(target, old / "x")
        try:
            os.rename(tmp, target)
        except BaseException:
            if old is not None:
                os.rename(old / "x", target)
            raise
        finally:
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
    # The lock file stays: unlinking it would let a third writer lock a different inode.


def _glob_escape(name: str) -> str:
    """``name`` with glob metacharacters escaped."""
    return "".join(f"[{c}]" if c in "*?[" else c for c in name)
