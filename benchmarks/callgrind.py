"""Instructions per call, counted by callgrind in the drivers' fixed mode (``--fixed LABEL N``).

Each kernel runs under ``valgrind --tool=callgrind`` for N1 and N2 calls after the same start-up
(URDF parsing, dlopen, one call of every kernel); instructions per call are
``(count(N2) - count(N1)) / (N2 - N1)``, so the start-up cancels. The counts do not depend on
the machine's load, unlike times.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from .errors import HarnessError

#: Call counts of the two fixed-count runs (multiples of the drivers' 16 input sets).
CALLGRIND_CALLS = (160, 1760)


def require_valgrind() -> str:
    """The path of ``valgrind``, or a one-line error saying how to install it."""
    path = shutil.which("valgrind")
    if path is None:
        raise HarnessError("valgrind not found: apt-get install valgrind")
    return path


def parse_callgrind_total(path: str | os.PathLike[str]) -> int:
    """Return the total of the first event (Ir, instructions) from a callgrind output file."""
    summary = totals = None
    for line in Path(path).read_text(errors="replace").splitlines():
        if line.startswith("summary:"):
            summary = int(line.split()[1])
        elif line.startswith("totals:"):
            totals = int(line.split()[1])
    if summary is None and totals is None:
        raise HarnessError(f"no summary:/totals: line in callgrind output {path}")
    return summary if summary is not None else totals  # type: ignore[return-value]


def instructions_per_call(
    cmd: Sequence[str | os.PathLike[str]],
    labels: Sequence[str],
    calls: tuple[int, int] = CALLGRIND_CALLS,
) -> dict[str, dict[str, Any]]:
    """Instructions per call of each kernel of a driver command, from two callgrind runs each.

    The runs are independent of timing and of each other, so they run in parallel.
    """
    n1, n2 = calls
    with tempfile.TemporaryDirectory(prefix="armdyn-callgrind-") as tmp:
        jobs = [(label, n) for label in labels for n in (n1, n2)]
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            futures = {
                job: pool.submit(
                    _count, [*cmd, "--fixed", job[0], str(job[1])], Path(tmp) / f"cg.{i}.out"
                )
                for i, job in enumerate(jobs)
            }
            counts = {job: f.result() for job, f in futures.items()}
    return {
        label: {
            "instructions_per_call": (counts[label, n2] - counts[label, n1]) / (n2 - n1),
            "total_instructions": {str(n1): counts[label, n1], str(n2): counts[label, n2]},
        }
        for label in labels
    }


def _count(cmd: Sequence[str | os.PathLike[str]], out_file: Path) -> int:
    """Run ``cmd`` under callgrind and return its total instruction count."""
    full = [
        require_valgrind(),
        "--tool=callgrind",
        f"--callgrind-out-file={out_file}",
        *map(str, cmd),
    ]
    proc = subprocess.run(full, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
        raise HarnessError(f"callgrind run {shlex.join(full[3:])} failed: {last}")
    return parse_callgrind_total(out_file)
