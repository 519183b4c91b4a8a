"""Forward dynamics and exact derivatives in the generated C against Pinocchio's C++.

Usage (prerequisites in benchmarks/README.md):

    python benchmarks/bench_dynamics.py [--robots ur5 panda] [--no-callgrind] [--repeat 3]
                                        [--no-candidates] [--json FILE]

For each robot (standard parameters, derived with ``--derivatives``), in the same run:

- ``NAME_forward_dynamics`` against ``pinocchio::aba``;
- ``NAME_torque_derivatives`` (∂τ/∂q, ∂τ/∂q̇, ∂τ/∂v, ∂τ/∂a, v ≠ q̇) and
  ``NAME_rnea_derivatives`` (∂τ/∂q, ∂τ/∂q̇, M at v = q̇: the same outputs) against
  ``pinocchio::computeRNEADerivatives`` (∂τ/∂q, ∂τ/∂v, M);
- ``NAME_forward_dynamics_derivatives`` (q̈, ∂q̈/∂q, ∂q̈/∂q̇, M⁻¹) against
  ``pinocchio::computeABADerivatives``;
- the candidates behind the choices (docs/performance.md, "Forward dynamics"): q̈ by M's sparse
  LTDL factorization (``fd_ltl``) or by articulated bodies (``fd_aba``), and the FD derivatives
  by plain AD of the q̈ expression (``fdd_ad``) instead of −M⁻¹ ∂τ/∂x, and the torque
  derivatives by CasADi's AD of the whole τ (``tdd_ad``) and by the structured recursion
  (``tdd_structured``), each unsplit (the shipped one is the smaller, split into blocks above
  ``cemit.DERIVATIVE_SPLIT_INSTRUCTIONS``: docs/performance.md, "Exact derivatives").

ns per call: median of 21 blocks, all kernels of one binary in alternating blocks, best of
``--repeat`` runs; instructions per call by callgrind ((count(N2) − count(N1)) / (N2 − N1)).
Both sides ``-O3 -DNDEBUG``; the generated files are compiled apart from the driver. Also
printed: derive (with derivatives) + compile + load time in this process, empty cache.
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import casadi as ca  # noqa: E402

from armdyn.derive.cemit import c_double, emit_function  # noqa: E402
from armdyn.derive.cemit import with_cse as _with_cse  # noqa: E402
from armdyn.derive.forward import torque_derivatives_function  # noqa: E402
from armdyn.derive.loader import load  # noqa: E402
from armdyn.derive.params import position_range  # noqa: E402
from armdyn.derive.pipeline import DeriveOptions, derive  # noqa: E402
from armdyn.derive.regressor import build_model  # noqa: E402
from armdyn.derive.tree import load_tree  # noqa: E402
from benchmarks.bench_regressor import _cpu  # noqa: E402
from benchmarks.harness import (  # noqa: E402
    CALLGRIND_CALLS,
    HarnessError,
    default_build_dir,
    instructions_per_call,
    pinocchio_cxx_config,
)
from conftest import example_robot_urdf  # noqa: E402

BENCH = Path(__file__).resolve().parent
ROBOTS = {"arm3": ROOT / "urdf" / "arm3.urdf", "ur5": "ur5_robot.urdf", "panda": "panda.urdf"}
FLAGS = ["-O3", "-DNDEBUG"]
PIN_LABELS = ("aba", "rnea_derivatives", "aba_derivatives", "crba", "rnea")
# kernel label -> (C call on q, dq, x, y, theta, out[]: x is v or tau, y is a), outputs
SHIPPED = {
    "forward_dynamics": ("{n}_forward_dynamics(q, dq, x, theta, out[0])", 1),
    "torque_derivatives": ("{n}_torque_derivatives(q, dq, x, y, theta, out[0], out[1], "
                           "out[2], out[3])", 4),
    "rnea_derivatives": ("{n}_rnea_derivatives(q, dq, y, theta, out[0], out[1], out[2])", 3),
    "forward_dynamics_derivatives": ("{n}_forward_dynamics_derivatives(q, dq, x, theta, "
                                     "out[0], out[1], out[2], out[3])", 4),
    "mass_matrix": ("{n}_mass_matrix(q, theta, out[0])", 1),
    "torque": ("{n}_torque(q, dq, x, y, theta, out[0])", 1),
}
VERSUS = {"forward_dynamics": "aba", "torque_derivatives": "rnea_derivatives",
          "rnea_derivatives": "rnea_derivatives",
          "forward_dynamics_derivatives": "aba_derivatives", "fd_ltl": "aba", "fd_aba": "aba",
          "fdd_ad": "aba_derivatives", "tdd_ad": "rnea_derivatives",
          "tdd_structured": "rnea_derivatives", "mass_matrix": "crba", "torque": "rnea"}


def _cc(cmd: list[str]) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise HarnessError(f"{cmd[0]} failed: {(proc.stderr.strip().splitlines() or ['?'])[-1]}")


def _candidates(urdf: Path) -> tuple[list[str], dict[str, tuple[str, int]]]:
    """C definitions of the candidate forms and their kernel calls."""
    tree = load_tree(urdf)
    ltl, aba = (build_model(tree, fd_method=m) for m in ("ltl", "aba"))
    q, dq, tau, theta = ltl.forward_dynamics.sx_in()
    ddq = ltl.forward_dynamics.call([q, dq, tau, theta])[0]
    plain = ca.Function("fdd_ad", [q, dq, tau, theta],
                        [ddq, *(ca.densify(ca.jacobian(ddq, x)) for x in (q, dq, tau))])
    fns = {"fd_ltl": (ltl.forward_dynamics, 1), "fd_aba": (aba.forward_dynamics, 1),
           "fdd_ad": (plain, 4)}
    defs, calls = [], {}
    # the two routes of NAME_torque_derivatives (it ships the one of fewer SX operations, split
    # into blocks from cemit.SPLIT_INSTRUCTIONS on), each here as one function
    tdd = {"tdd_ad": torque_derivatives_function(ltl.torque),
           "tdd_structured": ltl.structured_torque_derivatives}
    for label, fn in tdd.items():
        defs.append(emit_function(_with_cse(fn), f"bench_{label}", ["q", "dq", "v", "a", "theta"],
                                  [f"o{k}" for k in range(4)], label)[1])
        calls[label] = (f"bench_{label}(q, dq, x, y, theta, out[0], out[1], out[2], out[3])", 4)
    for label, (fn, n_out) in fns.items():
        outs = [f"o{k}" for k in range(n_out)]
        defs.append(emit_function(_with_cse(fn), f"bench_{label}", ["q", "dq", "tau", "theta"],
                                  outs, label)[1])
        calls[label] = (f"bench_{label}(q, dq, x, theta, "
                        + ", ".join(f"out[{k}]" for k in range(n_out)) + ")", n_out)
    return defs, calls


def _kernels_source(name: str, theta, lo, hi, defs: list[str],
                    calls: dict[str, tuple[str, int]]) -> str:
    def arr(var: str, xs) -> str:
        return f"const double {var}[] = {{{', '.join(c_double(float(x)) for x in xs)}}};\n"

    sig = ("(const double *q, const double *dq, const double *x, const double *y, "
           "const double *theta, double *const *out)")
    wrappers = "".join(f"static int k_{label}{sig}\n{{\n  (void)dq; (void)x; (void)y;\n"
                       f"  return {call};\n}}\n" for label, (call, _) in calls.items())
    table = ",\n".join(f'  {{"{label}", k_{label}, {n_out}}}'
                       for label, (_, n_out) in calls.items())
    return (f"#include <math.h>\n#include \"{name}.h\"\n"
            f"typedef int (*kernel_fn){sig};\n"
            "struct kernel { const char *name; kernel_fn fn; int n_out; };\n"
            + "".join(defs) + wrappers + arr("THETA", theta) + arr("Q_LO", lo) + arr("Q_HI", hi)
            + f"const struct kernel KERNELS[] = {{\n{table}\n}};\n"
            f"const int N_KERNELS = {len(calls)};\n")


def _build_armdyn(folder: Path, out: Path, candidates: bool, urdf: Path) -> Path:
    model = load(folder)
    name = model.manifest.name
    cc = os.environ.get("CC", "gcc")
    obj = out / f"{name}.o"
    _cc([cc, *FLAGS, f"-I{folder}", "-c", str(folder / f"{name}.c"), "-o", str(obj)])
    calls = {k: (c.format(n=name), n_out) for k, (c, n_out) in SHIPPED.items()}
    defs: list[str] = []
    if candidates:
        defs, extra = _candidates(urdf)
        calls.update(extra)
    lo, hi = position_range(load_tree(urdf))
    src = out / f"kernels_{name}.c"
    src.write_text(_kernels_source(name, model.theta, lo, hi, defs, calls))
    kobj = out / f"kernels_{name}.o"
    _cc([cc, *FLAGS, f"-I{folder}", "-c", str(src), "-o", str(kobj)])
    exe = out / f"dynamics_bench_{name}"
    _cc([cc, *FLAGS, f"-DNQ={model.nv}", f"-DNP={model.n_params}",
         str(BENCH / "dynamics_bench.c"), str(kobj), str(obj), "-lm", "-o", str(exe)])
    return exe


def _build_pinocchio() -> Path:
    """pinocchio_dynamics.cpp, cached in the harness's build folder by source and flags."""
    cfg = pinocchio_cxx_config()
    source = BENCH / "pinocchio_dynamics.cpp"
    cmd_flags = [*FLAGS, *cfg.flags()]
    key = hashlib.sha256(json.dumps([source.read_text(), (BENCH / "bench_blocks.h").read_text(),
                                     cmd_flags, cfg.link_flags()]).encode()).hexdigest()[:16]
    exe = default_build_dir() / f"pinocchio_dynamics-{key}"
    if not exe.is_file():
        exe.parent.mkdir(parents=True, exist_ok=True)
        tmp = exe.with_name(exe.name + f".tmp{os.getpid()}")
        _cc([os.environ.get("CXX", "g++"), *cmd_flags, str(source), "-o", str(tmp),
             *cfg.link_flags()])
        os.replace(tmp, exe)
    return exe


def _measure(argv: list[str], labels, repeat: int, callgrind: bool) -> dict:
    runs = []
    for _ in range(repeat):
        proc = subprocess.run(argv, capture_output=True, text=True, check=True)
        runs.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    res = {label: {"ns": min(r[label]["ns_per_call"] for r in runs)} for label in labels}
    if callgrind:
        counts = instructions_per_call({label: [*argv, "--fixed", label, "{N}"]
                                        for label in labels})
        for label in labels:
            res[label]["instr"] = counts[label]["instructions_per_call"]
    return res


def _cell(x: float | None, fmt: str = "{:.0f}") -> str:
    return "-" if x is None else fmt.format(x)


def main() -> int:
    try:
        return _main()
    except (HarnessError, subprocess.CalledProcessError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1


def _main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["arm3", "ur5", "panda"],
                        choices=sorted(ROBOTS))
    parser.add_argument("--no-callgrind", action="store_true")
    parser.add_argument("--no-candidates", action="store_true")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", type=Path, help="also write the results to this file")
    args = parser.parse_args()
    pin_exe = _build_pinocchio()
    results = {}
    with tempfile.TemporaryDirectory(prefix="armdyn-bench-dynamics-") as tmp_s:
        tmp = Path(tmp_s)
        for robot in args.robots:
            urdf = ROBOTS[robot]
            path = urdf if isinstance(urdf, Path) else example_robot_urdf(urdf)
            os.environ["ARMDYN_CACHE"] = str(tmp / f"cache-{robot}")  # empty: compile counts
            t0 = time.perf_counter()
            folder = derive(path, out=tmp / "gen", options=DeriveOptions(derivatives=True)).folder
            t1 = time.perf_counter()
            load(folder)
            t2 = time.perf_counter()
            exe = _build_armdyn(folder, tmp, not args.no_candidates, path)
            labels = [*SHIPPED, *([] if args.no_candidates else
                                  ["fd_ltl", "fd_aba", "fdd_ad", "tdd_ad", "tdd_structured"])]
            arm = _measure([str(exe)], labels, args.repeat, not args.no_callgrind)
            pin = _measure([str(pin_exe), str(path)], PIN_LABELS, args.repeat,
                           not args.no_callgrind)
            c_kib = (folder / f"{folder.name}.c").stat().st_size / 1024
            results[robot] = {"armdyn": arm, "pinocchio": pin, "derive_compile_s": t1 - t0,
                              "load_s": t2 - t1, "c_kib": c_kib}
            print(f"{robot}: {results[robot]}", file=sys.stderr)
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + "\n")
    print(_table(results, args.repeat))
    return 0


def _table(results: dict, repeat: int) -> str:
    n1, n2 = CALLGRIND_CALLS
    lines = [f"Measured {datetime.date.today()} on {_cpu()}, gcc/g++ {' '.join(FLAGS)}, median "
             f"of 21 blocks, best of {repeat} runs; instructions by callgrind "
             f"({n2} - {n1} calls).", "",
             "| robot | armdyn | ns | instr | Pinocchio | ns | instr | time ratio | "
             "instr ratio |", "|---|---|---|---|---|---|---|---|---|"]
    for robot, r in results.items():
        for label, arm in r["armdyn"].items():
            pin = r["pinocchio"][VERSUS[label]]
            t_ratio = arm["ns"] / pin["ns"]
            i_ratio = (arm["instr"] / pin["instr"]) if "instr" in arm else None
            lines.append(f"| {robot} | {label} | {arm['ns']:.0f} | {_cell(arm.get('instr'))} | "
                         f"{VERSUS[label]} | {pin['ns']:.0f} | {_cell(pin.get('instr'))} | "
                         f"{t_ratio:.2f}x | {_cell(i_ratio, '{:.2f}x')} |")
    lines.append("")
    for robot, r in results.items():
        lines.append(f"{robot}: derive --derivatives + compile {r['derive_compile_s']:.1f} s, "
                     f"load {r['load_s']:.2f} s, C {r['c_kib']:.0f} KiB")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
