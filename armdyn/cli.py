"""The ``armdyn`` command: ``derive``, ``verify`` and ``simulate`` subcommands.

User errors (``ArmdynError``) end with one line on stderr and a non-zero exit code, never a
traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from types import ModuleType

from .derive.entry_points import derivative_keys
from .derive.errors import ArmdynError
from .derive.options import REGRESSOR_FORMS, DeriveOptions, check_friction
from .sim.cli import add_force_option


def _options(args: argparse.Namespace) -> DeriveOptions:
    friction = check_friction(
        (k for k in (args.friction or "").split(",") if k and k != "none"), "--friction"
    )
    width = {} if args.coulomb_width is None else {"coulomb_width": args.coulomb_width}
    return DeriveOptions(
        params=args.params,
        friction=friction,
        inertia=args.inertia_check,
        strict_urdf=args.strict_urdf,
        lenient_urdf=args.lenient_urdf,
        derivatives=args.derivatives,
        root=args.root,
        mimic=args.mimic,
        regressor_form=args.regressor_form,
        **width,
    )


def _derive(args: argparse.Namespace) -> int:
    from .derive.pipeline import derive

    manifest = derive(
        args.urdf, out=args.out, name=args.name, options=_options(args), force=args.force
    )
    for line in manifest.urdf_warnings:
        print(f"warning: {line}", file=sys.stderr)
    dofs = (
        f"{manifest.nv} joints"
        if manifest.root == "fixed"
        else f"free-flyer base + {manifest.nv - 6} joints (nq {manifest.nq}, nv {manifest.nv})"
    )
    if manifest.mimic is not None:
        dofs += f" ({len(manifest.mimic.couplings)} mimic joint(s) coupled to their leaders)"
    print(
        f"wrote {manifest.folder}: {dofs}, {manifest.n_params} "
        f"{manifest.params} parameters; C API in {manifest.c_files.header}: "
        + ", ".join(manifest.c_api.values())
    )
    return 0


def _verify(args: argparse.Namespace) -> int:
    from .derive.verify import run_checks
    from .derive.verify_report import format_report

    if args.states < 1:
        from .derive.errors import OptionError

        raise OptionError("--states", args.states, "give at least 1 random state")
    from .packaged import resolve_target

    report = run_checks(
        resolve_target(args.target), n_states=args.states, seed=args.seed, options=_options(args)
    )
    if not args.json:
        for line in report.warnings:
            print(f"warning: {line}", file=sys.stderr)
    print(format_report(report, as_json=args.json))
    return 0 if report.passed else 1


def _friction_kinds(text: str) -> tuple[str, ...]:
    return tuple(k for k in text.split(",") if k and k != "none")


def _identify(args: argparse.Namespace) -> int:
    from .identify.command import identify

    out, doc = identify(
        args.log,
        args.model,
        args.out,
        friction=_friction_kinds(args.friction),
        cutoff_hz=args.cutoff,
        validate=args.validate,
        inertia=args.inertia_check,
        force=args.force,
    )
    for line in doc["warnings"]:
        print(f"warning: {line}", file=sys.stderr)
    verdict = "verifies" if doc["verify"]["passed"] else "FAILS verify"
    print(
        f"wrote {out}: {len(doc['base']['names'])} base parameters from "
        f"{doc['log']['samples']} samples, cond(W_b) {doc['cond']:.4g}; "
        f"identified.urdf {verdict}"
    )
    return 0 if doc["verify"]["passed"] else 1


def _excite(args: argparse.Namespace) -> int:
    from .identify.command import excite

    out, doc = excite(
        args.model,
        args.out,
        harmonics=args.harmonics,
        base_hz=args.base_frequency,
        duration=args.duration,
        rate_hz=args.rate,
        seed=args.seed,
        margin=args.margin,
        maxiter=args.iterations,
        starts=args.starts,
        friction=_friction_kinds(args.friction),
        force=args.force,
    )
    print(
        f"wrote {out}: cond(W_b) {doc['cond']:.4g} at its samples (optimized on its grid: "
        f"{doc['cond_grid']:.4g}, random start {doc['cond_initial']:.4g})"
    )
    return 0


def _add_identify_commands(sub) -> None:
    model_help = (
        "a generated folder (standard parameters), a packaged robot (arm3) or a "
        "URDF (derived into the cache with --friction)"
    )
    friction_help = (
        "joint columns for a URDF MODEL: viscous, coulomb, armature (default "
        "viscous,coulomb; none for none)"
    )
    p = sub.add_parser(
        "identify",
        help="identify dynamic parameters from a motion log",
        description="Estimate base parameters (OLS, WLS), friction and a "
        "physically consistent body per link from LOG; write DIR/"
        "{estimates.json, identified.urdf, report.md, *.png}.",
    )
    p.add_argument(
        "log",
        help="CSV (t, q_<joint>, tau_<joint>, optional dq_, ddq_) or .npz "
        "(t, q, tau, optional dq, ddq)",
    )
    p.add_argument("--model", required=True, help=model_help)
    p.add_argument("--out", required=True, help="output folder (missing, or armdyn's own)")
    p.add_argument("--friction", default="viscous,coulomb", help=friction_help)
    p.add_argument(
        "--cutoff",
        type=float,
        default=10.0,
        help="low-pass cutoff (Hz) when the log has no dq/ddq (default 10)",
    )
    p.add_argument(
        "--validate",
        default=None,
        metavar="LOG",
        help="a held-out log: torque prediction errors and validation.png",
    )
    p.add_argument(
        "--inertia-check",
        choices=("strict", "warn"),
        default="strict",
        help="for a URDF MODEL: refuse (strict) or keep (warn) impossible inertias",
    )
    add_force_option(p)
    p.set_defaults(func=_identify)

    p = sub.add_parser(
        "excite",
        help="optimize an excitation trajectory for identification",
        description="Fourier excitation minimizing cond(W_b) within the joint "
        "limits; write DIR/{excitation.json, trajectory.csv}.",
    )
    p.add_argument("model", help=model_help)
    p.add_argument("--out", required=True, help="output folder (missing, or armdyn's own)")
    p.add_argument("--harmonics", type=int, default=5, help="harmonics per joint (default 5)")
    p.add_argument(
        "--base-frequency",
        type=float,
        default=0.1,
        metavar="HZ",
        help="base frequency in Hz (default 0.1: a 10 s period)",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="seconds sampled into trajectory.csv (default one period)",
    )
    p.add_argument(
        "--rate",
        type=float,
        default=100.0,
        metavar="HZ",
        help="sampling rate of trajectory.csv (default 100)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the random start")
    p.add_argument(
        "--margin", type=float, default=0.1, help="fraction of each limit kept free (default 0.1)"
    )
    p.add_argument(
        "--iterations", type=int, default=100, help="SLSQP iterations per start (default 100)"
    )
    p.add_argument(
        "--starts",
        type=int,
        default=1,
        help="random starts (seeds SEED, SEED+1, ...); the best is kept (default 1)",
    )
    p.add_argument("--friction", default="viscous,coulomb", help=friction_help)
    add_force_option(p)
    p.set_defaults(func=_excite)


COULOMB_WIDTH_HELP = "0.01"
"""``derive.options.COULOMB_WIDTH`` as the help shows it (not imported: a fast start)."""


def _add_model_options(p: argparse.ArgumentParser, note: str = "") -> None:
    p.add_argument(
        "--params",
        choices=("standard", "base"),
        default="standard",
        help="standard: 10 per body (Pinocchio's order); base: the minimal "
        "identifiable combinations" + note,
    )
    p.add_argument(
        "--friction",
        default="",
        metavar="KINDS",
        help="joint columns: viscous, coulomb, armature (comma-separated, e.g. "
        "viscous,coulomb; armature: reflected rotor inertia, --params standard)",
    )
    p.add_argument(
        "--coulomb-width",
        type=float,
        default=None,
        metavar="W",
        help=f"Coulomb columns use tanh(dq / W) (default {COULOMB_WIDTH_HELP} "
        "rad/s); 0 gives the exact sign",
    )
    p.add_argument(
        "--inertia-check",
        choices=("strict", "warn"),
        default="strict",
        help="strict (default): refuse link inertias no rigid body has; warn: keep "
        "them with a warning, as Pinocchio does",
    )
    urdf_check = p.add_mutually_exclusive_group()
    urdf_check.add_argument(
        "--strict-urdf",
        action="store_true",
        help="refuse every element URDF parsers skip (misspelled or "
        "misplaced) and repeated ones (two <mass>) instead of noting them",
    )
    urdf_check.add_argument(
        "--lenient-urdf",
        action="store_true",
        help="only warn about a misspelled element that decides the "
        "dynamics (<axsi> for <axis>, <inertail> for <inertial>), an "
        "error by default: the model then takes the default",
    )
    p.add_argument(
        "--root",
        choices=("fixed", "free-flyer"),
        default="fixed",
        help="fixed (default): the URDF's root link is bolted to the world (arms); "
        "free-flyer: it floats, q = [x y z qx qy qz qw joints] (legged robots, "
        "humanoids), as Pinocchio's JointModelFreeFlyer",
    )
    p.add_argument(
        "--mimic",
        choices=("independent", "couple"),
        default="independent",
        help="independent (default): a <mimic> joint keeps its own coordinate; "
        "couple: it follows its leader (q = multiplier q_leader + offset) and the "
        "coordinates are the independent joints only, as Pinocchio's mimic model",
    )
    p.add_argument(
        "--derivatives",
        action="store_true",
        help="also generate the exact derivatives of torque and forward dynamics "
        f"({', '.join(f'NAME_{k}' for k in derivative_keys())}); slower to "
        "compile",
    )
    p.add_argument(
        "--regressor-form",
        choices=REGRESSOR_FORMS,
        default="auto",
        help="how NAME_regressor is emitted: auto (default) loops over the tree's "
        "(ancestor, body) pairs where unrolled code would be too large for the "
        "instruction cache (humanoids), else unrolled; loops needs independent "
        "mimic joints",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``armdyn``."""
    parser = argparse.ArgumentParser(
        prog="armdyn",
        description="URDF -> verified Slotine-Li regressor C code, and "
        "simulations of adaptive controllers on it.",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"armdyn {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser(
        "derive",
        help="generate C code for the regressor and M, C, G",
        description="Write OUT/NAME/{NAME.c, NAME.h, manifest.json} for URDF.",
    )
    p.add_argument("urdf", help="the robot's URDF file")
    p.add_argument("--out", default="generated", help="parent folder (default: generated)")
    p.add_argument(
        "--name", default=None, help="C identifier for the model (default: the robot's name)"
    )
    _add_model_options(p)
    p.add_argument(
        "--force",
        action="store_true",
        help="replace OUT/NAME even if it holds another robot or files changed "
        "since armdyn wrote them (never a folder armdyn did not write)",
    )
    p.set_defaults(func=_derive)

    p = sub.add_parser(
        "verify",
        help="check dynamics identities and the generated code",
        description="Check a URDF (derived in memory) or a generated folder.",
    )
    p.add_argument(
        "target", help="a URDF file, a generated folder DIR/NAME or a packaged robot (arm3)"
    )
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--states", type=int, default=20, help="random states per check")
    p.add_argument("--seed", type=int, default=0, help="seed of the random states")
    _add_model_options(p, " (for a URDF target; a folder records its own)")
    p.set_defaults(func=_verify)

    sim_cli: ModuleType | None
    try:
        from .sim import cli as sim_cli
    except ImportError:  # the simulator is optional for derive and verify
        sim_cli = None
    if sim_cli is not None and hasattr(sim_cli, "add_arguments"):
        p = sub.add_parser(
            "simulate", help="run the paper's adaptive-control study", description=sim_cli.__doc__
        )
        sim_cli.add_arguments(p)
        p.set_defaults(func=sim_cli.run)
    from . import study
    from .controller import cli as controller_cli

    for name, module, help_text, description in (
        ("controller", controller_cli, "generate a control law as a self-contained C library",
         controller_cli.__doc__),
        ("study", study, "the paper's study end to end: derive, verify, simulate, report",
         study.HELP),
    ):  # fmt: skip
        p = sub.add_parser(
            name,
            help=help_text,
            description=description,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        module.add_arguments(p)
        p.set_defaults(func=module.run)
    _add_identify_commands(sub)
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
