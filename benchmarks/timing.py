"""Running a driver and reading its one result format (``bench_timing.h``).

A driver prints one JSON line: its ``driver`` name and ``sizes`` (and, for
``pinocchio_bench``, its ``pinocchio`` model), then ``kernels``: per label the ns per call of
every block (block time / calls, in time order), their median, min and max. :func:`kernel_stats`
pools the blocks of several runs of the same command: the median and min of all of them.

A ratio of two kernels of one process is :data:`HEADLINE`: the fastest block of one over the
fastest block of the other. On this shared 2-core machine a block is either undisturbed or
slowed by another job's time slice (the block times are bimodal, ~840 against ~1,400 ns for
Panda's M), and the median lands in either mode from run to run: over 8 runs of UR5 and
Panda (2026-12-22, load 1.5-2), the ratio of the medians varied by 3-17 % (coefficient of
variation), that of the fastest blocks by 0.4-4 %.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
from collections.abc import Sequence
from typing import Any

from .errors import HarnessError

#: Defaults of bench_timing.h: alternating rounds, and the target length of one block.
DEFAULT_BLOCKS = 101
DEFAULT_BLOCK_MS = 5.0
HEADLINE = "ns_per_call_min"
"""The statistic ratios and tables use: the fastest block's ns per call (noise only slows)."""


def run_driver(cmd: Sequence[str | os.PathLike[str]], what: str) -> dict[str, Any]:
    """Run a driver and parse the JSON object on the last line of its stdout."""
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
        raise HarnessError(f"{what} failed: {last}")
    lines = proc.stdout.strip().splitlines()
    try:
        result = json.loads(lines[-1])
    except (IndexError, ValueError) as exc:
        raise HarnessError(f"{what} printed no JSON line: {proc.stdout[-200:]!r}") from exc
    if not isinstance(result, dict) or "driver" not in result or "mode" not in result:
        raise HarnessError(f"{what} printed no driver result: {lines[-1][:200]!r}")
    return result


def timing_options(
    blocks: int = DEFAULT_BLOCKS, block_ms: float = DEFAULT_BLOCK_MS, seed: int = 42
) -> list[str]:
    """The drivers' timing options."""
    if blocks < 1 or block_ms <= 0:
        raise HarnessError("blocks must be >= 1 and block_ms > 0")
    return ["--blocks", str(blocks), "--block-ms", f"{block_ms:g}", "--seed", str(seed)]


def time_runs(
    cmd: Sequence[str | os.PathLike[str]], repeat: int, what: str
) -> list[dict[str, Any]]:
    """``repeat`` timing runs of one driver command (each: every kernel, alternating)."""
    if repeat < 1:
        raise HarnessError("repeat must be >= 1")
    runs = [run_driver(cmd, what) for _ in range(repeat)]
    for run in runs:
        if run["mode"] != "timing":
            raise HarnessError(f"{what} did not time (mode {run['mode']!r})")
    return runs


def kernel_stats(runs: Sequence[dict[str, Any]], label: str) -> dict[str, Any]:
    """One kernel's statistics over the blocks of all ``runs``.

    Returns ``ns_per_call`` (the median block), ``ns_per_call_min`` (the fastest block:
    :data:`HEADLINE`), ``ns_per_call_max``, ``blocks`` (how many), ``calls_per_block`` (of the
    first run) and ``run_medians``.
    """
    entries = [r["kernels"][label] for r in runs]
    blocks = [float(x) for e in entries for x in e["block_ns"]]
    return {
        "ns_per_call": statistics.median(blocks),
        "ns_per_call_min": min(blocks),
        "ns_per_call_max": max(blocks),
        "blocks": len(blocks),
        "calls_per_block": int(entries[0]["calls_per_block"]),
        "run_medians": [float(e["ns_per_call"]) for e in entries],
    }


def ratio(a: dict[str, Any], b: dict[str, Any]) -> dict[str, float]:
    """``a`` over ``b`` (two :func:`kernel_stats` of one process, with their instruction
    counts if any): :data:`HEADLINE`, the median and the instructions per call."""
    return {
        key: a[key] / b[key]
        for key in (HEADLINE, "ns_per_call", "instructions_per_call")
        if key in a and key in b
    }
