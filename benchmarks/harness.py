"""Time armdyn's generated C against Pinocchio's C++, in one process, in alternating blocks.

:func:`run` times the entry points ``NAME_<key>`` of the very library ``armdyn.derive.load``
opens (``loader.compile_library``, ``CFLAGS``; ``library_flags`` appends to them) and, beside
each, the Pinocchio function the entry-point registry names as its peer
(``armdyn.derive.entry_points``: a row's ``pinocchio``; a row without one is timed, with no
ratio). Everything runs in one driver process, the kernels in alternating blocks
(``bench_timing.h``): ``pinocchio_bench.cpp`` when Pinocchio is timed, ``library_bench.c``
otherwise, both built through armdyn's compile cache (``build.py``). Every ratio armdyn /
Pinocchio is the fastest block of one kernel over the fastest block of the other, in the same
runs (``timing.HEADLINE``; medians are reported too). With callgrind, instructions per call
(``callgrind.py``).

The layers: ``errors``, ``cxx_config`` (Pinocchio's flags from the pin wheel), ``build``,
``generated`` (a folder and its library), ``kernels`` (registry rows and Pinocchio's kernels as
driver options), ``timing`` (running a driver, its result format), ``callgrind``; this module:
:func:`measure` (any kernels), :func:`run` and the CLI::

    python benchmarks/harness.py --urdf PATH [--generated DIR/NAME] [--callgrind] [--opt -O3]
        [--functions regressor,torque] [--library-flags -O3] [--repeat 3] [--no-pinocchio]

    from benchmarks.harness import run
    result = run("urdf/arm3.urdf", "generated/arm3", callgrind=True)
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # python benchmarks/harness.py

from armdyn.derive import entry_points as registry  # noqa: E402
from benchmarks.build import (  # noqa: E402
    c_compiler,
    cxx_compiler,
    library_driver,
    pinocchio_driver,
)
from benchmarks.callgrind import (  # noqa: E402
    CALLGRIND_CALLS,
    instructions_per_call,
    require_valgrind,
)
from benchmarks.errors import HarnessError  # noqa: E402
from benchmarks.generated import library_cflags, load_generated, shipped_library  # noqa: E402
from benchmarks.kernels import (  # noqa: E402
    Kernel,
    entry_point_kernel,
    peer,
    pinocchio_kernel,
    pinocchio_shape,
    plan_argv,
)
from benchmarks.timing import (  # noqa: E402
    DEFAULT_BLOCK_MS,
    DEFAULT_BLOCKS,
    HEADLINE,
    kernel_stats,
    ratio,
    time_runs,
    timing_options,
)

DEFAULT_OPT = "-O3"
"""Optimisation of the drivers (``-DNDEBUG`` is always added)."""


def measure(
    kernels: Sequence[Kernel],
    *,
    urdf: Path | None = None,
    nv: int = 0,
    nq: int = 0,
    n_params: int = 0,
    theta: Sequence[float] | None = None,
    flags: Sequence[str] = (DEFAULT_OPT, "-DNDEBUG"),
    callgrind: bool = False,
    repeat: int = 1,
    blocks: int = DEFAULT_BLOCKS,
    block_ms: float = DEFAULT_BLOCK_MS,
    seed: int = 42,
) -> dict[str, Any]:
    """Time ``kernels`` in one driver process, alternating in their order, ``repeat`` runs.

    Args:
        kernels: library kernels and Pinocchio's (``kernels.py``); the latter need ``urdf``.
        nv, nq, n_params, theta: the sizes of the inputs, and θ (default: random).
        flags: the driver's compiler flags.
        callgrind: also count instructions per call.

    Returns:
        ``{"functions": {label: {"name", "shape", "ns_per_call" (the median block of all runs),
        "ns_per_call_min", "ns_per_call_max", "blocks", "calls_per_block", "run_medians",
        "instructions_per_call" (with callgrind)}}, "driver": path, "command": the driver's
        argv without timing options, "pinocchio": its model record or None, "runs": the
        drivers' JSON, "callgrind": raw counts or None}``.
    """
    with_pinocchio = any(k.library is None for k in kernels)
    if with_pinocchio and urdf is None:
        raise HarnessError("Pinocchio's kernels need a URDF")
    if callgrind:
        require_valgrind()
    driver = pinocchio_driver(flags) if with_pinocchio else library_driver(flags)
    cmd = [
        str(driver),
        *([str(urdf)] if with_pinocchio else []),
        *plan_argv(kernels, nv=nv, nq=nq or nv, n_params=n_params, theta=theta),
    ]
    runs = time_runs([*cmd, *timing_options(blocks, block_ms, seed)], repeat, driver.name)
    model = runs[0].get("pinocchio")
    functions = {}
    for k in kernels:
        shape = k.shape if k.shape is not None else pinocchio_shape(k.label, model)
        functions[k.label] = {"name": k.name, "shape": list(shape), **kernel_stats(runs, k.label)}
    counts = None
    if callgrind:
        counts = instructions_per_call([*cmd, "--seed", str(seed)], list(functions))
        for label, count in counts.items():
            functions[label]["instructions_per_call"] = count["instructions_per_call"]
    return {
        "functions": functions,
        "driver": str(driver),
        "command": cmd,
        "pinocchio": model,
        "runs": runs,
        "callgrind": counts,
    }


def run(
    urdf: str | os.PathLike[str],
    generated_dir: str | os.PathLike[str] | None = None,
    callgrind: bool = True,
    *,
    opt: str | Sequence[str] = DEFAULT_OPT,
    functions: Sequence[str] = ("regressor",),
    library_flags: str | Sequence[str] = (),
    pinocchio: bool = True,
    blocks: int = DEFAULT_BLOCKS,
    block_ms: float = DEFAULT_BLOCK_MS,
    repeat: int = 1,
    seed: int = 42,
) -> dict[str, Any]:
    """Build and time; return per-function results and the ratios armdyn / Pinocchio.

    Args:
        urdf: robot description, loaded by ``pinocchio::urdf::buildModel``.
        generated_dir: an armdyn-generated folder ``DIR/NAME``; ``None`` times Pinocchio only.
        callgrind: also count instructions per call with callgrind.
        opt: optimisation flags of the driver (``-DNDEBUG`` is always added); the armdyn
            library is built by the loader, see ``library_flags``.
        functions: registry keys to time (those the folder lacks are skipped; their Pinocchio
            peers are still timed).
        library_flags: flags appended to the loader's ``CFLAGS`` (e.g. ``-O3``); empty: the
            library exactly as ``load()`` builds it.
        pinocchio: also time each function's Pinocchio peer (registry), in the same process.
        blocks, block_ms: alternating blocks per kernel and the target length of one block.
        repeat: timing runs of the driver; the statistics pool the blocks of all runs.
        seed: seed of the input sets.

    Returns:
        ``{"functions": {label: {...}}, "ratios": {key: {"ns_per_call_min" (the headline:
        fastest block over fastest block), "ns_per_call" (median over median), and with
        callgrind "instructions_per_call"}}, "flags", "library", "library_flags", "driver",
        "compilers", "warnings", "pinocchio": Pinocchio's model record or None,
        "timing_runs": the drivers' JSON, "callgrind", ...}``. Labels: ``armdyn_KEY`` and the
        peers (``pinocchio_regressor``, ``pinocchio_rnea``, ``pinocchio_crba``,
        ``pinocchio_coriolis``); entries as :func:`measure` returns them.
    """
    unknown = [f for f in functions if registry.lookup(f) is None]
    if unknown:
        keys = ", ".join(ep.key for ep in registry.ENTRY_POINTS)
        raise HarnessError(f"unknown entry point {unknown[0]!r}: choose from {keys}")
    if not pinocchio and generated_dir is None:
        raise HarnessError("nothing to time: pass a generated folder or keep Pinocchio")
    urdf_path = Path(urdf).resolve()
    if not urdf_path.is_file():
        raise HarnessError(f"URDF not found: {urdf}")
    flags = [*_split(opt), "-DNDEBUG"]
    lib_extra = _split(library_flags)
    gen = load_generated(generated_dir) if generated_dir is not None else None
    library = shipped_library(gen, lib_extra) if gen is not None else None
    kernels: list[Kernel] = []
    timed: list[str] = []
    for key in (ep.key for ep in registry.ENTRY_POINTS if ep.key in functions):
        if gen is not None and library is not None and key in gen.entry_points:
            kernels.append(entry_point_kernel(gen, key, library))
            timed.append(key)
        label = peer(key)
        if pinocchio and label and all(k.label != label for k in kernels):
            kernels.append(pinocchio_kernel(label))
    if not kernels:
        raise HarnessError(f"nothing to time: {generated_dir} has none of {', '.join(functions)}")
    res = measure(
        kernels,
        urdf=urdf_path if pinocchio else None,
        nv=gen.nv if gen else 0,
        nq=gen.nq if gen else 0,
        n_params=gen.n_params if gen else 0,
        theta=gen.theta if gen else None,
        flags=flags,
        callgrind=callgrind,
        repeat=repeat,
        blocks=blocks,
        block_ms=block_ms,
        seed=seed,
    )
    out = res["functions"]
    model = res["pinocchio"]
    warnings = []
    if model is not None and gen is not None and gen.nv != model["nv"]:
        warnings.append(
            f"armdyn nv={gen.nv} but Pinocchio's model has nv={model['nv']}: "
            "the two are not for the same set of joints"
        )
    ratios = {
        key: ratio(out[f"armdyn_{key}"], out[peer(key) or ""])
        for key in timed
        if (peer(key) or "") in out
    }
    return {
        "urdf": str(urdf_path),
        "generated": str(gen.folder) if gen else None,
        "flags": flags,
        "library": str(library) if library else None,
        "library_flags": library_cflags(lib_extra, gen.folder if gen else None),
        "driver": res["driver"],
        "compilers": {"cc": c_compiler(), "c++": cxx_compiler()},
        "blocks": blocks,
        "block_ms": block_ms,
        "repeat": repeat,
        "seed": seed,
        "callgrind_calls": list(CALLGRIND_CALLS) if callgrind else None,
        "functions": out,
        "ratios": ratios,
        "warnings": warnings,
        "pinocchio": model,
        "timing_runs": res["runs"],
        "callgrind": res["callgrind"],
    }


def _split(flags: str | Sequence[str]) -> list[str]:
    return shlex.split(flags) if isinstance(flags, str) else list(flags)


def method(result: dict[str, Any]) -> str:
    """One line saying how :func:`run` timed (for the tables that print its numbers)."""
    runs = f"the blocks of {result['repeat']} runs" if result["repeat"] > 1 else "one run"
    return (
        f"one process ({Path(result['driver']).name}), the kernels in {result['blocks']} "
        f"alternating blocks of ~{result['block_ms']:g} ms, {runs}; ns per call of a block "
        "= block time / calls; ratios and ns: the fastest block"
    )


def format_table(result: dict[str, Any]) -> str:
    """Render a :func:`run` result as a plain-text table."""
    pin = result["pinocchio"]
    lines = [
        f"URDF    {result['urdf']}"
        + (
            f"  (Pinocchio {pin['version']}, model {pin['model']!r}, "
            f"nq={pin['nq']}, nv={pin['nv']})"
            if pin
            else ""
        )
    ]
    if result["library"]:
        lines.append(f"library {result['library']}  ({' '.join(result['library_flags'])})")
    lines.append(
        f"driver  {result['compilers']['c++' if pin else 'cc']} "
        f"{' '.join(result['flags'])};  time: {method(result)}"
    )
    if result["callgrind_calls"]:
        n1, n2 = result["callgrind_calls"]
        lines.append(f"instr   callgrind Ir, (count({n2}) - count({n1})) / {n2 - n1}")
    lines.append("")
    header = (
        f"{'function':<44}{'shape':>8}{'min ns':>10}{'median':>10}{'max':>10}{'instr/call':>12}"
    )
    lines += [header, "-" * len(header)]
    for entry in result["functions"].values():
        shape = "x".join(str(s) for s in entry["shape"])
        instr = entry.get("instructions_per_call")
        instr_s = f"{instr:12.1f}" if instr is not None else f"{'-':>12}"
        lines.append(
            f"{entry['name']:<44}{shape:>8}{entry[HEADLINE]:10.1f}"
            f"{entry['ns_per_call']:10.1f}{entry['ns_per_call_max']:10.1f}{instr_s}"
        )
    for fn, r in result["ratios"].items():
        instr_r = r.get("instructions_per_call")
        instr_s = f"{instr_r:11.3f}x" if instr_r is not None else f"{'-':>12}"
        label = f"ratio armdyn {fn} / {peer(fn)}"
        lines.append(f"{label:<52}{r[HEADLINE]:9.3f}x{r['ns_per_call']:9.3f}x{'':>10}{instr_s}")
    lines += [f"warning: {w}" for w in result["warnings"]]
    return "\n".join(lines)


def _join_opt_values(argv: list[str]) -> list[str]:
    """Turn ``--opt -O3`` into ``--opt=-O3`` (argparse would read ``-O3`` as an option)."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] in ("--opt", "--library-flags") and i + 1 < len(argv):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; returns the process exit status."""
    keys = ",".join(ep.key for ep in registry.ENTRY_POINTS)
    parser = argparse.ArgumentParser(
        description="Time the entry points of the library armdyn's load() opens against "
        "their Pinocchio peers (C++), in one process, in alternating blocks (optionally "
        "counting instructions with callgrind)."
    )
    parser.add_argument("--urdf", required=True, help="robot URDF")
    parser.add_argument(
        "--generated",
        metavar="DIR/NAME",
        help="generated folder with NAME.c, NAME.h, manifest.json",
    )
    parser.add_argument(
        "--callgrind",
        action="store_true",
        help="also count instructions per call with valgrind --tool=callgrind",
    )
    parser.add_argument(
        "--opt",
        default=DEFAULT_OPT,
        help=f"optimisation flags of the driver (default {DEFAULT_OPT})",
    )
    parser.add_argument(
        "--functions",
        default="regressor",
        help=f"entry points to time, comma-separated, of {keys} (default regressor)",
    )
    parser.add_argument(
        "--library-flags",
        default="",
        help="flags appended to the loader's CFLAGS, e.g. -O3 (default: none, "
        "the library as load() builds it)",
    )
    parser.add_argument(
        "--no-pinocchio",
        action="store_true",
        help="time armdyn's entry points only (library_bench, no C++ build)",
    )
    parser.add_argument(
        "--blocks",
        type=int,
        default=DEFAULT_BLOCKS,
        help=f"alternating blocks per kernel (default {DEFAULT_BLOCKS})",
    )
    parser.add_argument(
        "--block-ms",
        type=float,
        default=DEFAULT_BLOCK_MS,
        help=f"target length of one block in ms (default {DEFAULT_BLOCK_MS:g})",
    )
    parser.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="driver runs; the statistics pool their blocks (default 1)",
    )
    parser.add_argument("--seed", type=int, default=42, help="seed of the input sets")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args(_join_opt_values(list(sys.argv[1:] if argv is None else argv)))
    try:
        result = run(
            args.urdf,
            args.generated,
            args.callgrind,
            opt=args.opt,
            functions=args.functions.split(","),
            library_flags=args.library_flags,
            pinocchio=not args.no_pinocchio,
            blocks=args.blocks,
            block_ms=args.block_ms,
            repeat=args.repeat,
            seed=args.seed,
        )
    except HarnessError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(result, indent=2) if args.json else format_table(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
