"""``armdyn study``: the paper's study end to end.

1. refuse an ``--out`` that armdyn did not write, before any work;
2. verify the packaged ``generated/arm3``; if its ``stale`` check fails (or it is missing or
   unreadable), derive it anew: in place in a checkout, into a temporary folder for an
   installed armdyn (whose package folder is never written);
3. simulate every scenario (the paper's two with both laws, the sweeps) as a library call;
4. write ``OUT/``: metrics.json, one .npz per run, the figures and report.md (the verify
   table and the metrics of each run, a diverged run with its time and cause), all in one
   all-or-nothing folder write. Exit code as for ``armdyn simulate`` (0 when written;
   3 with ``--fail-on-diverge`` when a run diverged; the sweep over L diverges by design).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import tempfile
from pathlib import Path
from typing import Any

from . import packaged

HELP = """\
The paper's study end to end:
  1. verify the packaged generated/arm3 and derive it again if it is stale (in place in a
     checkout; into a temporary folder for an installed armdyn);
  2. simulate every scenario: paper-cos and paper-sin with the fixed-L and the fuzzy-L
     law, and the sweeps over L, payload and eps_min;
  3. write OUT/ as a whole, or nothing: metrics.json, one .npz per run, the PNG figures and
     report.md (the verify table and one row per run).
OUT must be missing or a folder armdyn wrote; anything else is refused before any work.
Exit code: 0 when OUT was written (diverged runs are kept and counted; sweep-L diverges at
large L by design), 3 with --fail-on-diverge when a run diverged, 1 when verify fails,
2 for an error."""
"""``armdyn study --help`` text (plain: argparse shows it as it is)."""

STALE = "stale"
"""Id of verify's staleness check (``derive.verify.CHECKS``)."""


def _verify_or_none(folder: Path):
    """The verify report of the folder, or None if it is missing, unreadable or stale."""
    from .derive.errors import GeneratedCodeError
    from .derive.verify import run_checks

    if not (folder / "manifest.json").is_file():
        return None
    try:
        report = run_checks(folder)
    except GeneratedCodeError:  # e.g. a manifest of another version: derive it anew
        return None
    return report if report.check(STALE).passed else None


def _fresh_model(stack: contextlib.ExitStack, force: bool = False) -> tuple[Path, Any, str]:
    """The folder of an up-to-date arm3, its verify report, and what was done (one line).

    In a checkout a stale ``generated/arm3`` is derived in place, as ``armdyn derive`` would
    (refused if a file in it was edited, unless ``force``)."""
    from .derive.pipeline import derive
    from .derive.verify import run_checks

    name = packaged.PAPER_ROBOT
    folder = packaged.packaged_generated(name)
    report = _verify_or_none(folder)
    if report is not None:
        return folder, report, f"generated/{name} is up to date"
    urdf, label = packaged.packaged_urdf(name), f"urdf/{name}.urdf"
    if packaged.is_checkout():
        derive(urdf, out=folder.parent, name=name, label=label, force=force)
        note = f"derived generated/{name}"
    else:  # site-packages is not ours to write: a private copy for this run
        tmp = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="armdyn-study-")))
        folder = derive(urdf, out=tmp, name=name, label=label).folder_path
        note = (
            f"the installed generated/{name} is stale; derived a fresh copy into {folder} "
            "for this run (the installation is left as it is)"
        )
    return folder, run_checks(folder), note


def run(args: argparse.Namespace) -> int:
    """Runs the study; returns the exit code (user errors raise ArmdynError)."""
    from .derive.loader import load
    from .derive.verify_report import format_report
    from .sim import cli as sim_cli
    from .sim.scenario import resolve
    from .sim.study import diverged, ensure_output, exit_code, run_study, write_outputs

    out = Path(args.out)
    force = getattr(args, "force", False)
    ensure_output(out, force)  # refuses what armdyn did not write, before any derive or run
    with contextlib.ExitStack() as stack:
        folder, report, note = _fresh_model(stack, force)
        print(f"[1/4] {note}")
        table = format_report(report)
        print("[2/4] verify\n" + table)
        if not report.passed:
            return 1
        print("[3/4] simulate all scenarios", flush=True)
        stand_in = {str(packaged.packaged_generated(packaged.PAPER_ROBOT)): load(folder)}
        files, doc = run_study(
            resolve("all"),
            progress=sys.stderr,
            figures=True,
            models=stand_in,
            jobs=sim_cli.jobs(args),
            full_resolution=getattr(args, "full_resolution", False),
        )
    files["report.md"] = report_markdown(table, doc, files, note)
    write_outputs(out, files, doc, kind="study", force=force)  # metrics.json signs report.md
    sim_cli.report_divergence(doc)
    print(
        f"[4/4] wrote {out}: report.md, metrics.json, {len(doc['runs'])} runs "
        f"({len(diverged(doc))} diverged)"
    )
    return exit_code(doc, getattr(args, "fail_on_diverge", False))


def _cells(values: list[float] | None, fmt: str) -> str:
    return "" if values is None else ", ".join(format(x, fmt) for x in values)


def _swept(run: dict) -> str:
    """The swept setting of a metrics entry, e.g. ``payload = 2.5 kg``; ``-`` outside a sweep."""
    sweep = run.get("sweep")
    if sweep is None:
        return "-"
    if sweep["value"] is None:  # an L sweep's fuzzy law: it has no single L
        return f"{sweep['key']}: fuzzy reference"
    unit = {"payload": " kg", "eps_min": " W"}.get(sweep["key"], "")
    return f"{sweep['key']} = {sweep['value']:g}{unit}"


def _tracks(run: dict) -> str:
    """The tracking cell of a finished run: ``yes``, or ``no:`` and the joints that do not."""
    flag = run.get("tracking")
    if flag is None:
        return ""
    return ("no: " + ", ".join(flag["not_tracking"])) if flag["not_tracking"] else "yes"


def report_markdown(table: str, doc: dict, files: dict[str, bytes | str], note: str) -> str:
    """``report.md``: the verify table, one row per run, the figures (links into OUT only)."""
    from .sim.metrics import TRACKING_FRACTION

    lines = [
        "# armdyn study report",
        "",
        f"## Verify generated/{packaged.PAPER_ROBOT}",
        "",
        note + ".",
        "",
        "```",
        table,
        "```",
        "",
        "## Runs",
        "",
        "Errors in rad per joint (rms_tail: RMS over the last half of the run); peak "
        "torque in N m per joint; tracks: no, with the joints whose rms_tail exceeds "
        f"{100 * TRACKING_FRACTION:g} % of their reference amplitude (a held joint: of the "
        "largest amplitude of its kind). The metrics use every sample; each run's "
        "trajectories are in the .npz named (its samples and dtype in metrics.json).",
        "",
        "| scenario | controller | swept | L | rms_tail (rad) | max_abs (rad) | "
        "peak torque (N m) | rho_hat final | tracks | file |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in doc["runs"]:
        gain = "fuzzy" if r["L"] is None else f"{r['L']:g}"
        head = f"| {r['scenario']} | {r['controller']} | {_swept(r)} | {gain} |"
        link = f"[{r['file']}]({r['file']})"
        if r["rms_tail"] is None:
            cause = r.get("cause") or {}
            lines.append(
                f"{head} diverged at t = {r['diverged_at']:.3f} s "
                f"({cause.get('cause', 'unknown')}) | | | | | {link} |"
            )
            continue
        lines.append(
            f"{head} {_cells(r['rms_tail'], '.2e')} | {_cells(r['max_abs'], '.2e')} | "
            f"{_cells(r['peak_torque'], '.0f')} | {r['rho_hat_final']:.3g} | {_tracks(r)} | "
            f"{link} |"
        )
    figures = sorted(f for f in files if f.endswith(".png"))
    if figures:
        lines += ["", "## Figures", ""]
        for f in figures:
            lines += [f"![{f[:-4]}]({f})", ""]
        lines.pop()
    lines += [
        "",
        "Settings and discussion: docs/controller.md and docs/results.md of armdyn's "
        "source repository (not installed with the package).",
    ]
    return "\n".join(lines) + "\n"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Adds ``--out`` and the run options (``--jobs``, ``--force``, ``--fail-on-diverge``,
    ``--full-resolution``)."""
    from .sim.cli import add_run_options

    parser.add_argument(
        "--out",
        default="out",
        metavar="DIR",
        help="output folder, replaced as a whole (default: out)",
    )
    add_run_options(parser)


if __name__ == "__main__":
    sys.exit(run(argparse.Namespace(out="out", jobs=None, fail_on_diverge=False)))
