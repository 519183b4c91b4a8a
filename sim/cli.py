"""Run the paper's adaptive-control study: Spong's robust adaptive law with a fixed
adaptation gain L and with L from the fuzzy controller of Table 1, on the generated 3-axis
arm carrying an unknown payload. Writes DIR/metrics.json, one .npz of trajectories per run
and PNG figures (like the paper's Figs. 4-9). The output folder is replaced as a whole. A
run that diverges is kept (its .npz up to the divergence, its metrics entry with the
diagnosed cause, its curves in the figures). Exit code: 0 when the output was written (the
count of diverged runs is printed), 3 with --fail-on-diverge when a run diverged, 2 for an
error (nothing written)."""

from __future__ import annotations

import argparse
import sys
import time

from .law_names import ROBUST_NAMES
from .scenario_names import available


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Adds ``--scenario``, ``--out`` and ``--no-figures`` to the ``simulate`` parser."""
    parser.add_argument(
        "--scenario",
        default=None,
        metavar="NAME|paper|all|arms",
        help="a scenario name (" + ", ".join(available()) + "), a .json "
        "file, 'paper' (paper-cos and paper-sin, the paper's 3-joint arm), 'all' (adds the "
        "sweeps) or 'arms' (every law with a 20 %% payload at the tip and settings derived "
        "from the robot: on UR5, Panda, Kinova and Z1, or on --model); default: paper, "
        "or any-arm on --model",
    )
    parser.add_argument(
        "--out",
        default="out",
        metavar="DIR",
        help="output folder, replaced as a whole (default: out)",
    )
    parser.add_argument(
        "--model",
        default=None,
        metavar="DIR|URDF",
        help="the robot, in place of each scenario's model: a generated "
        "folder, a URDF (derived into the cache, not beside it), "
        "example-robot-data:FILE.urdf or a packaged robot",
    )
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    add_run_options(parser)


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: give a whole number of processes >= 1")
    return value


def add_run_options(parser: argparse.ArgumentParser) -> None:
    """Adds ``--jobs``, ``--force``, ``--fail-on-diverge`` and ``--full-resolution``
    (``simulate`` and ``study``)."""
    parser.add_argument(
        "--jobs",
        type=_jobs,
        default=None,
        metavar="N",
        help="run the simulations on N processes (1: in this process; "
        "default: one per core when the runs would take more than 2 s in "
        "process, judged by the first run); the output does not depend on it",
    )
    add_force_option(parser)
    parser.add_argument(
        "--fail-on-diverge",
        action="store_true",
        help="exit with code 3 when a run diverged (the output is written "
        "all the same); without it the exit code is 0",
    )
    parser.add_argument(
        "--full-resolution",
        action="store_true",
        help="keep every sample of every run in the .npz files, as float64 "
        "(default: at most 2000 samples a run, the first and the last among "
        "them, as float32; the metrics and figures use every sample either way)",
    )


def add_force_option(parser: argparse.ArgumentParser) -> None:
    """Adds ``--force`` (every command that writes an output folder)."""
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace an armdyn output folder even if files in it were "
        "changed since armdyn wrote them (never a folder armdyn did not write)",
    )


def jobs(args: argparse.Namespace) -> int | None:
    """``--jobs``, or None (auto: :func:`sim.pool.run_many`)."""
    value = getattr(args, "jobs", None)
    return None if value is None else int(value)


def report_divergence(doc: dict) -> None:
    """Prints the count of diverged runs and one line per run with its cause (stdout)."""
    from .study import divergence_lines

    lines = divergence_lines(doc)
    if lines:
        print(f"{len(lines)} of {len(doc['runs'])} runs diverged (kept in the output):")
        print("\n".join(lines))


def _print_derived(doc: dict) -> None:
    """The settings derived for each scenario (stdout) and their warnings (stderr)."""
    from .derived import summaries

    lines, warnings = summaries(doc)
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    if lines:
        print("\n".join(lines))


def summary_line(e: dict) -> str:
    """One finished or diverged run of a metrics document, named by its own law: the
    scenario, the law (``fixed`` with its L, ``fuzzy``, ``slotine-li``, ``computed-torque``,
    ``pd-gravity``), rms_tail per joint (rad) and peak |tau| (N m); rho_hat's final value
    for Spong's laws only (the baselines have none); last, the joints that do not track
    (``tracking`` of :mod:`sim.metrics`), if any."""
    law = f"fixed L={e['L']:g}" if e["controller"] == "fixed" else e["controller"]
    head = f"{e['scenario']:<12} {law:<15}"
    if e["status"] == "diverged":
        return f"{head} diverged at t = {e['diverged_at']:.4f} s ({e['cause']['cause']})"
    tail = ", ".join(f"{x:.2e}" for x in e["rms_tail"])
    line = f"{head} rms_tail [{tail}] rad  peak |tau| {max(e['peak_torque']):.3g} N m"
    if e["controller"] in ROBUST_NAMES:
        line += f"  rho_hat_final {e['rho_hat_final']:.3g}"
    flag = e.get("tracking")
    if flag and flag["not_tracking"]:
        line += (
            f"  NOT TRACKING: {', '.join(flag['not_tracking'])} "
            f"(rms_tail > {100 * flag['fraction']:g} % of the reference amplitude)"
        )
    return line


def run(args: argparse.Namespace) -> int:
    """Runs ``armdyn simulate``; returns the exit code (errors raise ArmdynError)."""
    from .study import write_study

    t0 = time.perf_counter()
    from .study import diverged, exit_code

    out, doc = write_study(
        [args.scenario],
        args.out,
        progress=sys.stderr,
        figures=not args.no_figures,
        jobs=jobs(args),
        model=getattr(args, "model", None),
        force=getattr(args, "force", False),
        full_resolution=getattr(args, "full_resolution", False),
    )
    _print_derived(doc)
    for e in doc["runs"]:
        if e["sweep"] is not None:
            continue
        print(summary_line(e))
    report_divergence(doc)
    bad = len(diverged(doc))
    print(
        f"wrote {out} ({len(doc['runs'])} runs, {bad} diverged, {time.perf_counter() - t0:.1f} s)"
    )
    code = exit_code(doc, args.fail_on_diverge)
    if code:
        print(
            f"armdyn simulate: {bad} run(s) diverged and --fail-on-diverge was given: exit {code}",
            file=sys.stderr,
        )
    return code
