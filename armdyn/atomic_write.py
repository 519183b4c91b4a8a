"""Write a folder of files all at once, or not at all, and only where armdyn may.

Files go to a temporary sibling folder first; a check may run on it (e.g. compiling the C);
then the temporary folder replaces the target under the output's exclusive lock, so an
interrupted run (SIGINT, SIGTERM, a failing check) leaves the previous target intact and two
writers never mix their files. What may be replaced is :mod:`armdyn.outputs`' decision,
checked before anything is written and again under the lock right before the swap.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import tempfile
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

from .derive.errors import OutputWriteError
from .outputs import Claim, as_bytes, file_hashes, lock_file, locked, marker_files, real_path

_FROM_CHECK = "armdyn_from_check"
"""Attribute marking an OSError of the check, which write_folder lets through unchanged."""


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


def write_folder(
    target: str | os.PathLike[str],
    files: dict[str, str | bytes],
    check: Callable[[Path], object] | None = None,
    *,
    marker: str,
    force: bool = False,
    held: Claim | None = None,
) -> Path:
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
    spec = held if held is not None else Claim(target, real_path(target), marker, force)
    spec.check()
    lock_file(target)  # a cache that cannot hold the lock fails before the work
    try:
        _write_folder(spec, files, check, claimed)
    except OSError as err:
        if getattr(err, _FROM_CHECK, False):
            raise
        reason = err.strerror or type(err).__name__
        raise OutputWriteError(
            target,
            f"cannot be written ({reason}); check the output folder's permissions and free space",
        ) from err
    return target


def _write_folder(
    spec: Claim,
    files: dict[str, str | bytes],
    check: Callable[[Path], object] | None,
    claimed: bool,
) -> None:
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
                (tmp / fname).write_bytes(as_bytes(content))
            if check is not None:
                try:
                    check(tmp)
                except OSError as err:
                    setattr(err, _FROM_CHECK, True)
                    raise
            with _signals_deferred():  # the two renames of the swap happen together
                if claimed:
                    _swap(tmp, spec)
                else:
                    with locked(spec.target):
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
        for signum in got:
            handler = previous[signal.Signals(signum)]
            if callable(handler):
                handler(signum, None)  # e.g. KeyboardInterrupt, or SystemExit for SIGTERM
            elif handler == signal.SIG_DFL:
                os.kill(os.getpid(), signum)


def _swap(tmp: Path, spec: Claim) -> None:
    """Replace the target by ``tmp``; the caller holds the output's lock."""
    real = spec.real
    spec.check()  # something may have appeared since the first check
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
