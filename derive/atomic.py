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
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    with _sigterm_as_exit():
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=target.parent))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes 0700; the result is an ordinary folder
        try:
            for fname, content in files.items():
                if isinstance(content, bytes):
                    (tmp / fname).write_bytes(content)
                else:
                    (tmp / fname).write_text(content, encoding="utf-8", newline="\n")
            if check is not None:
                check(tmp)
            _swap(tmp, target)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    return target


def _swap(tmp: Path, target: Path) -> None:
    lock_path = target.parent / f".{target.name}.lock"
    with open(lock_path, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        old = None
        if target.exists():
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
