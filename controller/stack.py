"""Stack bounds of generated C from GCC's own accounting (``-fstack-usage`` and
``-fcallgraph-info=su``): each function's frame, and an entry point's worst case as its
frame plus the deepest callee inside the file (a recursion is refused)."""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..derive.errors import CompilerError

STACK_FLAGS = ("-std=c99", "-O1", "-fstack-usage", "-fcallgraph-info=su")
"""The flags the bounds are measured with (the loader's optimization level)."""

_NODE = re.compile(r'node: \{ title: "([^"]+)" label: "[^"]*\\n(\d+) bytes \(([^)]+)\)"')
_EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')


def callgraph(ci_text: str) -> tuple[dict[str, tuple[int, str]], dict[str, set[str]]]:
    """GCC's ``.ci`` file: {function: (frame bytes, qualifier)}, {caller: callees}."""
    frames: dict[str, tuple[int, str]] = {}
    calls: dict[str, set[str]] = {}
    for line in ci_text.splitlines():
        if m := _NODE.match(line):
            frames[m[1]] = (int(m[2]), m[3])
        elif m := _EDGE.match(line):
            calls.setdefault(m[1], set()).add(m[2])
    return frames, calls


def worst_case(
    fn: str,
    frames: dict[str, tuple[int, str]],
    calls: dict[str, set[str]],
    path: tuple[str, ...] = (),
) -> int:
    """The deepest stack of ``fn`` over the file's call graph, bytes (functions outside the
    file, libm's, count 0).

    Raises:
        ValueError: a recursion (the stack is unbounded).
    """
    if fn in path:
        raise ValueError(f"recursion {' -> '.join((*path, fn))}: the stack is unbounded")
    inner = [worst_case(g, frames, calls, (*path, fn)) for g in calls.get(fn, ()) if g in frames]
    return frames[fn][0] + max(inner, default=0)


def stack_bounds(source: Path, entry_points: list[str]) -> dict[str, dict[str, object]]:
    """Compile ``source`` with :data:`STACK_FLAGS` in a temporary folder and bound each
    entry point's stack.

    Returns:
        Per entry point: ``frame_bytes``, ``qualifier`` (``static``: fixed at compile time)
        and ``bound_bytes``.

    Raises:
        CompilerError: no GCC, or the compile fails.
    """
    cc = shutil.which("gcc")
    if cc is None:
        raise CompilerError(source, "the stack bound needs GCC (gcc) on the PATH")
    with tempfile.TemporaryDirectory(prefix="armdyn-stack-") as tmp:
        obj = Path(tmp) / "unit.o"
        cmd = [cc, *STACK_FLAGS, "-I", str(source.parent), "-c", str(source), "-o", str(obj)]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        if proc.returncode != 0:
            raise CompilerError(source, f"does not compile: {proc.stderr.strip()[:400]}")
        frames, calls = callgraph(obj.with_suffix(".ci").read_text())
    out: dict[str, dict[str, object]] = {}
    for fn in entry_points:
        size, qualifier = frames[fn]
        out[fn] = {
            "frame_bytes": size,
            "qualifier": qualifier,
            "bound_bytes": worst_case(fn, frames, calls),
        }
    return out
