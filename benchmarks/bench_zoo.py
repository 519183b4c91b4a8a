"""Every URDF of example-robot-data that Pinocchio loads, through ``armdyn verify``.

Usage (prerequisites in benchmarks/README.md):

    python benchmarks/bench_zoo.py [--only NAME,...] [--timeout S] [--out FILE]

For each URDF under example-robot-data's ``robots/`` folder that
``pinocchio.buildModelFromUrdf`` loads (fixed root: floating-base robots count with their
root fixed, ``--root fixed``, the default), runs ``armdyn verify URDF --json`` in a new
process with an empty compile cache: derive, compile, load and every check against
Pinocchio. A URDF refused under ``--inertia-check strict`` because of a placeholder inertia
is run again with ``--inertia-check warn``; one refused for having no movable joint (a
free-flying body alone) again with ``--root free-flyer``. Each row: the file, the joints, the result
(``verified``, ``verified (warn)``, ``verified (n/a: ...)`` when checks of q̈ do not apply
because joints move only massless links, ``refused: <the one error line>``, or ``FAILED`` for a
failing check, a traceback, a crash or a timeout) and the wall time. The bar (issue 12):
at least 95 % verified, the rest refused with one clear line, nothing failed.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.machine import machine_line  # noqa: E402

BAR = 0.95


def zoo_urdfs() -> list[Path]:
    """Every ``*.urdf`` under example-robot-data's ``robots/`` folder, sorted by path."""
    dist = importlib.metadata.distribution("example-robot-data")
    files = {
        Path(dist.locate_file(f))
        for f in dist.files or []
        if f.name.endswith(".urdf") and "robots" in f.parts
    }
    return sorted(files)


def label(path: Path) -> str:
    """The path below example-robot-data's ``robots/`` (two files are named anymal.urdf)."""
    parts = path.parts
    if "example-robot-data" in parts:
        return "/".join(parts[parts.index("example-robot-data") + 2 :])
    return path.name


def pinocchio_joints(path: Path) -> int | None:
    """Pinocchio's nv for the URDF with a fixed root, or None when it does not load it."""
    import pinocchio as pin

    try:
        return int(pin.buildModelFromUrdf(str(path)).nv)
    except Exception:  # noqa: BLE001 - any failure means "Pinocchio does not load it"
        return None


def verify(path: Path, timeout: float) -> dict:
    """``armdyn verify URDF --json`` in a new process with an empty compile cache; again with
    ``--inertia-check warn`` for placeholder inertias, and with ``--root free-flyer`` for a
    file without a movable joint (a free-flying body alone, e.g. a quadrotor)."""
    start = time.perf_counter()
    row: dict = {}
    attempts = [
        ("strict", "fixed"),
        ("warn", "fixed"),
        ("strict", "free-flyer"),
        ("warn", "free-flyer"),
    ]
    k = 0
    while k < len(attempts):
        inertia, root = attempts[k]
        k += 1
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "ARMDYN_CACHE": cache}
            cmd = [
                sys.executable,
                "-m",
                "armdyn",
                "verify",
                str(path),
                "--json",
                "--inertia-check",
                inertia,
                "--root",
                root,
            ]
            try:
                proc = subprocess.run(
                    cmd, capture_output=True, text=True, timeout=timeout, env=env, cwd=cache
                )
            except subprocess.TimeoutExpired:
                return {
                    "result": f"FAILED: timeout after {timeout:.0f} s",
                    "seconds": time.perf_counter() - start,
                }
        err_lines = [s for s in proc.stderr.splitlines() if not s.startswith("warning:")]
        if proc.returncode == 0:
            n_a = _check_ids(proc.stdout, "skipped")
            notes = [
                n
                for n, on in (
                    ("warn", inertia == "warn"),
                    ("free-flyer", root == "free-flyer"),
                    (f"n/a: {', '.join(n_a)}", bool(n_a)),
                )
                if on
            ]
            row = {"result": "verified" + (f" ({', '.join(notes)})" if notes else "")}
            break
        failed = _check_ids(proc.stdout, "failed")
        if failed:
            row = {"result": f"FAILED checks: {', '.join(failed)}"}
            break
        if proc.returncode == 2 and len(err_lines) == 1 and "error:" in err_lines[0]:
            line = err_lines[0].split("error: ", 1)[1].replace(str(path), label(path))
            row = {"result": f"refused: {line}"}
            if inertia == "strict" and "--inertia-check warn" in line:
                continue  # the same root with warn
            if root == "fixed" and "has no movable joint" in line:
                k = 2  # free-flyer, strict then warn
                continue
            break
        tail = (err_lines or proc.stdout.splitlines() or ["no output"])[-1]
        row = {"result": f"FAILED (exit {proc.returncode}): {tail[:200]}"}
        break
    return {**row, "seconds": time.perf_counter() - start}


def _check_ids(stdout: str, which: str) -> list[str]:
    """The ids of a ``--json`` report's checks that failed (``which="failed"``) or do not
    apply (``"skipped"``: M singular by design); empty if the output is no report."""
    try:
        report = json.loads(stdout)
    except ValueError:
        return []
    return [
        c["id"]
        for c in report.get("checks", [])
        if (c.get("skipped") if which == "skipped" else not c.get("pass"))
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", default="", help="comma-separated file names to run")
    parser.add_argument(
        "--timeout", type=float, default=900.0, help="seconds per verify process (default 900)"
    )
    parser.add_argument("--out", default=None, help="also write the table to this file")
    args = parser.parse_args()
    only = {s for s in args.only.split(",") if s}
    rows, skipped = [], []
    print(machine_line(), flush=True)
    for path in zoo_urdfs():
        if only and path.name not in only:
            continue
        nv = pinocchio_joints(path)
        if nv is None:
            skipped.append(label(path))
            continue
        res = verify(path, args.timeout)
        rows.append((label(path), nv, res["result"], res["seconds"]))
        print(f"| {rows[-1][0]} | {nv} | {res['result']} | {res['seconds']:.1f} |", flush=True)
    n_ok = sum(r[2].startswith("verified") for r in rows)
    n_failed = sum(r[2].startswith("FAILED") for r in rows)
    lines = [
        "| URDF (below robots/) | joints (Pinocchio nv) | result | wall s |",
        "|---|---|---|---|",
    ]
    lines += [f"| {r[0]} | {r[1]} | {r[2]} | {r[3]:.1f} |" for r in rows]
    share = n_ok / len(rows) if rows else 0.0
    lines.append("")
    lines.append(
        f"{n_ok} of {len(rows)} verified ({100 * share:.1f} %; bar {100 * BAR:.0f} %), "
        f"{len(rows) - n_ok - n_failed} refused with one line, {n_failed} failed; "
        f"not loaded by Pinocchio: {', '.join(skipped) or 'none'}. "
        f"Load average at the end: {os.getloadavg()[0]:.1f}."
    )
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        Path(args.out).write_text(text)
    return 0 if share >= BAR and n_failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
