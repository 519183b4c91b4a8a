"""Building cache entries: the compiler commands of several libraries run together on the
cores, then recorded and renamed into place (:func:`derive.cache.compile_cached_many`)."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from .cache_entry import (
    MISSING,
    RECORD_SUFFIX,
    compiler,
    discard,
    problem,
    record_path,
    remove_leftovers,
    sha256_of,
    unwritable,
    write_file,
)
from .errors import CompilerError


@dataclass(frozen=True)
class Build:
    """One library to build in the cache (the arguments of :func:`compile_cached`).

    ``optional``: a failure of this build is not raised by :func:`compile_cached_many` (the
    caller has a fallback, as the fast call path's extension has ctypes); its result is
    then None.
    """

    sources: Sequence[Path]
    headers: Sequence[Path]
    include: Path
    lib_name: str
    flags: tuple[str, ...]
    where: Path
    hint: str
    parts: int = 1
    digests: Mapping[Path, str] | None = None
    part_flags: Mapping[int, tuple[str, ...]] | None = None
    optional: bool = False


@dataclass(frozen=True)
class Entry:
    build: Build
    key: str
    lib: Path
    part_flags: dict[int, tuple[str, ...]]


def build_many(todo: list[Entry]) -> set[str]:
    """Build the entries (their locks held): the compiles of all of them at once, then the
    links; temporary files beside each library, renamed into place, library first, record
    last. Returns the libraries of the optional builds that failed."""
    plans: list[_Plan] = []
    try:
        for e in todo:
            try:
                why = problem(e.lib, e.key)
                if why not in (None, MISSING):
                    print(f"armdyn: warning: {e.lib}: {why}; rebuilding it", file=sys.stderr)
                    discard(e.lib)
                    discard(record_path(e.lib))
                remove_leftovers(e.lib.parent, e.build.lib_name)
                plans.append(_Plan.of(e))
            except OSError as err:
                raise unwritable(e.lib.parent, err) from err
        failed: set[str] = set()
        for step in (0, 1):  # the compiles (or compile and link in one), then the links
            runs = [p for p in plans if str(p.lib) not in failed and len(p.steps) > step]
            failed |= _run_all([(p.steps[step], p.build, str(p.lib)) for p in runs])
        for p in plans:
            if str(p.lib) not in failed:
                try:
                    p.finish()
                except OSError as err:
                    raise unwritable(p.lib.parent, err) from err
        return failed
    finally:  # also on KeyboardInterrupt or SIGTERM (SystemExit): no stray temp file
        for p in plans:
            p.clean()


@dataclass(frozen=True)
class _Plan:
    """The commands and temporary files of one build."""

    build: Build
    key: str
    lib: Path
    tmp: str
    objects: tuple[str, ...]
    steps: tuple[list[list[str]], ...]

    @classmethod
    def of(cls, e: Entry) -> _Plan:
        b = e.build
        fd, tmp = tempfile.mkstemp(prefix=f".{e.lib.name}.", suffix=".tmp", dir=e.lib.parent)
        os.close(fd)
        sources = list(b.sources)
        if b.parts <= 1:
            one = [compiler(), *b.flags, f"-I{b.include}", *map(str, sources), "-o", tmp, "-lm"]
            return cls(b, e.key, e.lib, tmp, (), ([one],))
        objects = tuple(f"{tmp}.{k}.o" for k in range(len(sources) * b.parts))
        compiles = [
            [
                compiler(),
                *b.flags,
                *e.part_flags.get(part, ()),
                "-c",
                f"-DARMDYN_PART={part}",
                f"-I{b.include}",
                str(src),
                "-o",
                objects[i * b.parts + part - 1],
            ]
            for i, src in enumerate(sources)
            for part in range(1, b.parts + 1)
        ]
        link = [compiler(), *b.flags, *objects, "-o", tmp, "-lm"]
        return cls(b, e.key, e.lib, tmp, objects, (compiles, [link]))

    def finish(self) -> None:
        """Record the built library and rename both into place."""
        record_tmp = f"{self.tmp}{RECORD_SUFFIX}"
        record = {
            "key": self.key,
            "file": self.lib.name,
            "size": os.path.getsize(self.tmp),
            "sha256": sha256_of(Path(self.tmp)),
            "compiler": compiler(),
        }
        write_file(Path(record_tmp), json.dumps(record, indent=1).encode())
        os.replace(self.tmp, self.lib)  # atomic: a reader sees no half-written library
        os.replace(record_tmp, record_path(self.lib))  # last: the entry is complete

    def clean(self) -> None:
        """Remove what is left of the temporary files."""
        for path in (self.tmp, f"{self.tmp}{RECORD_SUFFIX}", *self.objects):
            if os.path.lexists(path):
                os.unlink(path)


def _cores() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _run_all(jobs: list[tuple[list[list[str]], Build, str]]) -> set[str]:
    """Run the compiler commands of several builds (commands, build, its library), as many
    at once as there are cores, started in the given order. Raise CompilerError for the
    first failure (in that order) of a build that is not optional; return the libraries of
    the optional builds that failed (the other commands still run: a model does not wait
    on an extension)."""
    commands = [(cmd, b, lib) for cmds, b, lib in jobs for cmd in cmds]
    procs: list[tuple[subprocess.Popen[bytes], typing.IO[bytes], Build, str]] = []
    with contextlib.ExitStack() as files:
        try:
            for cmd, b, lib in commands:
                while sum(p.poll() is None for p, _, _, _ in procs) >= _cores():
                    time.sleep(0.005)
                # stderr to a file, not a pipe: a full pipe would block a waiting compiler
                err_file = files.enter_context(tempfile.TemporaryFile())
                try:
                    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err_file)
                except FileNotFoundError as err:
                    raise CompilerError(
                        b.where, f"C compiler {compiler()!r} not found; install gcc or set $CC"
                    ) from err
                except OSError as err:
                    raise CompilerError(
                        b.where,
                        f"C compiler {compiler()!r} cannot be run "
                        f"({err.strerror}); install gcc or set $CC",
                    ) from err
                procs.append((proc, err_file, b, lib))
            for p, _, _, _ in procs:
                p.wait()
        finally:
            for p, _, _, _ in procs:  # an interrupt must not leave compilers running
                if p.poll() is None:
                    p.kill()
                    p.wait()
        failed: set[str] = set()
        for p, err_out, b, lib in procs:
            if p.returncode == 0:
                continue
            if b.optional:
                failed.add(lib)
                continue
            err_out.seek(0)
            stderr = err_out.read().decode("utf-8", "replace")
            tail = "\n".join(stderr.strip().splitlines()[-5:])
            raise CompilerError(
                b.where, f"{compiler()} failed (exit {p.returncode}); {b.hint}", tail
            )
        return failed
