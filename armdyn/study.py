"""``armdyn study``: the paper's study end to end.

1. derive ``generated/arm3`` from ``urdf/arm3.urdf`` if it is missing or stale;
2. verify it (every identity against Pinocchio);
3. simulate every scenario (the paper's two with both laws, the sweeps), with figures;
4. write ``OUT/report.md``: the verify table and the metrics of each run.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _checkout() -> Path:
    """The folder holding the packaged ``urdf/arm3.urdf`` and ``generated/arm3``."""
    from .packaged import data_root

    return data_root()


STALE_CHECK = "generated files match the URDF (not stale)"


def _verify_or_none(folder: Path) -> dict | None:
    """``armdyn verify`` of the folder, or None if it is missing, unreadable or stale."""
    from .derive.errors import GeneratedCodeError
    from .derive.verify import run_checks

    if not (folder / "manifest.json").is_file():
        return None
    try:
        report = run_checks(folder)
    except GeneratedCodeError:  # e.g. a manifest of another version: derive it anew
        return None
    fresh = next(r["pass"] for r in report["checks"] if r["check"] == STALE_CHECK)
    return report if fresh else None


def run(args: argparse.Namespace) -> int:
    """Runs the study; returns the exit code (user errors raise ArmdynError)."""
    from .derive.pipeline import derive
    from .derive.verify import format_report, run_checks
    from .sim.cli import run as simulate

    root = _checkout()
    urdf, folder = root / "urdf" / "arm3.urdf", root / "generated" / "arm3"
    report = _verify_or_none(folder)  # verify includes the staleness check
    if report is not None:
        print("[1/4] generated/arm3 is up to date")
    else:
        derive(urdf, out=folder.parent, name="arm3", label="urdf/arm3.urdf")
        print("[1/4] derived generated/arm3")
        report = run_checks(folder)
    table = format_report(report)
    print("[2/4] verify\n" + table)
    if not report["passed"]:
        return 1
    print("[3/4] simulate all scenarios", flush=True)
    code = simulate(argparse.Namespace(scenario="all", out=args.out, no_figures=False))
    if code != 0:
        return code
    out = Path(args.out)
    metrics = json.loads((out / "metrics.json").read_text())
    lines = ["# armdyn study report", "", "## Verify generated/arm3", "", "```", table, "```",
             "", "## Runs", "", "| scenario | controller | L | rms_tail (rad) | max_abs (rad) | "
             "peak torque (N m) | rho_hat final |", "|---|---|---|---|---|---|---|"]
    for r in metrics["runs"]:
        fmt = ", ".join
        head = f"| {r['scenario']} | {r['controller']} | {'fuzzy' if r['L'] is None else r['L']} |"
        if r["rms_tail"] is None:
            lines.append(f"{head} diverged at t = {r.get('diverged_at')} s | | | |")
            continue
        lines.append(f"{head} "
                     f"{fmt(f'{x:.2e}' for x in r['rms_tail'])} | "
                     f"{fmt(f'{x:.2e}' for x in r['max_abs'])} | "
                     f"{fmt(f'{x:.0f}' for x in r['peak_torque'])} | "
                     f"{r['rho_hat_final']:.3g} |")
    lines += ["", "Figures: the PNG files beside this report; discussion: docs/results.md."]
    tmp = out / ".report.md.tmp"
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(out / "report.md")  # no half-written report
    print(f"[4/4] wrote {out / 'report.md'}")
    return 0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Adds ``--out``."""
    parser.add_argument("--out", default="out", metavar="DIR",
                        help="output folder of the simulations and the report (default: out)")


if __name__ == "__main__":
    sys.exit(run(argparse.Namespace(out="out")))
