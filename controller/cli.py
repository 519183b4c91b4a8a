"""``armdyn controller MODEL --law LAW --out DIR``: a law as a self-contained C library.

Writes ``NAME_LAW.h`` and ``NAME_LAW.c`` (the law, its context and parameter structs,
init and step), ``NAME_LAW_defaults.c`` (the parameters the simulator derives for this
robot: gains, eps, rho, Gamma, effort limits) and ``controller.json`` (the manifest: the
parameter layout, the state, the status codes, the stack bound of init and step). The
parameters come from a scenario's run of the law on the model: by default ``any-arm``, the
robot-aware settings; ``--scenario paper-cos`` takes the paper's (on its 3-joint arm).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..derive.errors import OptionError
from ..sim.cli import add_force_option
from .law_spec import LAW_NAMES

if TYPE_CHECKING:
    from ..sim.config import RunConfig


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``controller`` subcommand's options."""
    parser.add_argument(
        "model",
        metavar="DIR|URDF",
        help="the robot: a generated folder, a URDF (derived into the cache), "
        "example-robot-data:FILE.urdf or a packaged robot (arm3)",
    )
    parser.add_argument("--law", required=True, choices=LAW_NAMES, help="the control law")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder (replaced)")
    parser.add_argument(
        "--scenario",
        default=None,
        metavar="NAME|FILE",
        help="where the parameters come from (default any-arm: derived from the robot)",
    )
    parser.add_argument(
        "--tau-max",
        choices=("urdf", "scenario"),
        default="urdf",
        help="torque limits: the URDF's effort (default; none where it gives none) or the "
        "scenario's tau_max",
    )
    add_force_option(parser)


def _run_of(scenario: str, model: str, law: str) -> RunConfig:
    """The scenario's run of ``law`` on ``model`` (the first, outside a sweep)."""
    from ..sim.scenario import load_scenario, runs

    sc = load_scenario(scenario, model=model)
    specs = runs(sc)
    for spec in specs:
        if spec.controller == law and spec.sweep_value is None:
            return spec.config
    names = sorted({s.controller for s in specs})
    raise OptionError("--law", law, f"scenario {scenario} runs {', '.join(names)}; pick one")


def _effort(cfg: RunConfig) -> np.ndarray:
    """The URDF's effort limits per joint, N m (inf where it gives none)."""
    limits = [j.limits.effort for j in cfg.model.manifest.joints]
    return np.array([np.inf if e is None else float(e) for e in limits])


def run(args: argparse.Namespace) -> int:
    """Runs ``armdyn controller``; returns the exit code (errors raise ArmdynError)."""
    import dataclasses

    from ..atomic_write import write_folder
    from ..outputs import ensure_replaceable
    from .generate import MANIFEST, controller_files
    from .loader import load

    out = Path(args.out)
    ensure_replaceable(out, MANIFEST, force=args.force)
    scenario = args.scenario or "any-arm"
    cfg = _run_of(scenario, args.model, args.law)
    if args.tau_max == "urdf":
        cfg = dataclasses.replace(cfg, tau_max=_effort(cfg))
    command = "armdyn controller " + " ".join(
        shlex.quote(a) for a in (args.model, "--law", args.law, "--out", str(out))
    )
    if args.scenario:
        command += f" --scenario {shlex.quote(args.scenario)}"
    if args.tau_max != "urdf":
        command += f" --tau-max {args.tau_max}"
    files = controller_files(cfg.model, cfg, command, scenario)
    write_folder(out, dict[str, str | bytes](files), check=load, marker=MANIFEST, force=args.force)
    ctrl = load(out)
    stack = ctrl.manifest["stack"]
    step = stack[f"{ctrl.prefix}_step"]["bound_bytes"]
    print(
        f"wrote {out}: {ctrl.prefix}.h/.c ({ctrl.manifest['title']}; {ctrl.n} joints, "
        f"{ctrl.p} parameters), {ctrl.prefix}_defaults.c ({scenario}), {MANIFEST}; "
        f"step stack {step} B",
        file=sys.stdout,
    )
    return 0
