"""The ``armdyn`` command: ``derive``, ``verify`` and ``simulate`` subcommands.

User errors (``ArmdynError``) end with one line on stderr and a non-zero exit code, never a
traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .derive.errors import ArmdynError


def _options(args: argparse.Namespace):
    from .derive.pipeline import DeriveOptions

    friction = tuple(k for k in (args.friction or "").split(",") if k and k != "none")
    width = {} if args.coulomb_width is None else {"coulomb_width": args.coulomb_width}
    return DeriveOptions(params=args.params, friction=friction, inertia=args.inertia_check,
                         strict_urdf=args.strict_urdf, derivatives=args.derivatives, **width)


def _derive(args: argparse.Namespace) -> int:
    from .derive.pipeline import derive

    manifest = derive(args.urdf, out=args.out, name=args.name, options=_options(args))
    for line in manifest.warnings:
        print(f"warning: {line}", file=sys.stderr)
    print(f"wrote {manifest.folder}: {manifest.nv} joints, {manifest.n_params} "
          f"{manifest.params} parameters; C API in {manifest.c_files['header']}: "
          + ", ".join(manifest.c_api.values()))
    return 0


def _verify(args: argparse.Namespace) -> int:
    from .derive.verify import format_report, run_checks

    if args.states < 1:
        from .derive.errors import OptionError

        raise OptionError("--states", args.states, "give at least 1 random state")
    from .packaged import resolve_target

    report = run_checks(resolve_target(args.target), n_states=args.states, seed=args.seed,
                        options=_options(args))
    if not args.json:
        for line in report.warnings:
            print(f"warning: {line}", file=sys.stderr)
    print(format_report(report, as_json=args.json))
    return 0 if report.passed else 1


COULOMB_WIDTH_HELP = "0.01"
"""``derive.regressor.COULOMB_WIDTH`` as the help shows it (not imported: a fast start)."""


def _add_model_options(p: argparse.ArgumentParser, note: str = "") -> None:
    p.add_argument("--params", choices=("standard", "base"), default="standard",
                   help="standard: 10 per body (Pinocchio's order); base: the minimal "
                   "identifiable combinations" + note)
    p.add_argument("--friction", default="", metavar="KINDS",
                   help="friction columns per joint: viscous, coulomb or viscous,coulomb")
    p.add_argument("--coulomb-width", type=float, default=None, metavar="W",
                   help=f"Coulomb columns use tanh(dq / W) (default {COULOMB_WIDTH_HELP} "
                   "rad/s); 0 gives the exact sign")
    p.add_argument("--inertia-check", choices=("strict", "warn"), default="strict",
                   help="strict (default): refuse link inertias no rigid body has; warn: keep "
                   "them with a warning, as Pinocchio does")
    p.add_argument("--strict-urdf", action="store_true",
                   help="refuse elements URDF parsers skip (misspelled or misplaced, e.g. "
                   "<axsi>) and repeated ones (two <mass>) instead of warning")
    p.add_argument("--derivatives", action="store_true",
                   help="also generate the exact derivatives of torque and forward dynamics "
                   "(NAME_torque_derivatives, NAME_forward_dynamics_derivatives); slower to "
                   "compile")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``armdyn``."""
    parser = argparse.ArgumentParser(
        prog="armdyn", description="URDF -> verified Slotine-Li regressor C code, and "
        "simulations of adaptive controllers on it.")
    from . import __version__

    parser.add_argument("--version", action="version", version=f"armdyn {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("derive", help="generate C code for the regressor and M, C, G",
                       description="Write OUT/NAME/{NAME.c, NAME.h, manifest.json} for URDF.")
    p.add_argument("urdf", help="the robot's URDF file")
    p.add_argument("--out", default="generated", help="parent folder (default: generated)")
    p.add_argument("--name", default=None,
                   help="C identifier for the model (default: the robot's name)")
    _add_model_options(p)
    p.set_defaults(func=_derive)

    p = sub.add_parser("verify", help="check dynamics identities and the generated code",
                       description="Check a URDF (derived in memory) or a generated folder.")
    p.add_argument("target", help="a URDF file, a generated folder DIR/NAME or a packaged "
                   "robot (arm3)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--states", type=int, default=20, help="random states per check")
    p.add_argument("--seed", type=int, default=0, help="seed of the random states")
    _add_model_options(p, " (for a URDF target; a folder records its own)")
    p.set_defaults(func=_verify)

    try:
        from .sim import cli as sim_cli
    except ImportError:  # the simulator is optional for derive and verify
        sim_cli = None
    if sim_cli is not None and hasattr(sim_cli, "add_arguments"):
        p = sub.add_parser("simulate", help="run the paper's adaptive-control study",
                           description=sim_cli.__doc__)
        sim_cli.add_arguments(p)
        p.set_defaults(func=sim_cli.run)
    from . import study

    p = sub.add_parser("study", help="the paper's study end to end: derive, verify, simulate, "
                       "report", description=study.HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    study.add_arguments(p)
    p.set_defaults(func=study.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``armdyn`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except ArmdynError as err:
        print(f"armdyn {args.command}: error: {err}", file=sys.stderr)
        for line in (getattr(err, "output", "") or "").splitlines():
            print(f"  | {line}", file=sys.stderr)  # the compiler's own last lines
        return err.exit_code
    except KeyboardInterrupt:
        print(f"armdyn {args.command}: interrupted; nothing was written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
