"""Run the paper's adaptive-control study: Spong's robust adaptive law with a fixed
adaptation gain L and with L from the fuzzy controller of Table 1, on the generated 3-axis
arm carrying an unknown payload. Writes DIR/metrics.json, one .npz of trajectories per run
and PNG figures (like the paper's Figs. 4-9). The output folder is replaced as a whole,
only when every run succeeded."""

from __future__ import annotations

import argparse
import sys
import time

from .scenario import available


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Adds ``--scenario``, ``--out`` and ``--no-figures`` to the ``simulate`` parser."""
    parser.add_argument("--scenario", default="paper", metavar="NAME|paper|all",
                        help="a scenario name (" + ", ".join(available()) + "), a .json "
                        "file, 'paper' (paper-cos and paper-sin) or 'all' (adds the "
                        "sweeps); default: paper")
    parser.add_argument("--out", default="out", metavar="DIR",
                        help="output folder, replaced as a whole (default: out)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")


def run(args: argparse.Namespace) -> int:
    """Runs ``armdyn simulate``; returns the exit code (errors raise ArmdynError)."""
    from .study import write_study

    t0 = time.perf_counter()
    out, doc = write_study([args.scenario], args.out, progress=sys.stderr,
                           figures=not args.no_figures)
    for e in doc["runs"]:
        if e["sweep"] is not None:
            continue
        tail = ", ".join(f"{x:.2e}" for x in e["rms_tail"])
        L = "fuzzy" if e["L"] is None else f"L={e['L']:g}"
        print(f"{e['scenario']:<12} {e['controller']:<6} {L:<8} rms_tail [{tail}] rad  "
              f"rho_hat_final {e['rho_hat_final']:.3g}")
    print(f"wrote {out} ({len(doc['runs'])} runs, {time.perf_counter() - t0:.1f} s)")
    return 0
