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

ns per call: armdyn's kernels and Pinocchio's in one process (``pinocchio_bench``), all in
alternating blocks (``benchmarks/harness.py``'s ``measure``), the fastest block of ``--repeat``
runs; instructions per call by callgrind ((count(N2) − count(N1)) / (N2 − N1)). Both sides
``-O3 -DNDEBUG``: the shipped entry points from the loader's library (``compile_library`` with
``-O3`` appended), the candidates from a library of their own, both through armdyn's compile
cache and called through their pointers. Each is compared with the Pinocchio function the
entry-point registry names (its row's ``pinocchio``), or, for the candidates, with
:data:`PEERS`. Also printed: derive (with derivatives) + compile +
load time in this process, empty cache.
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import casadi as ca  # noqa: E402

from armdyn.derive.cemit import emit_function  # noqa: E402
from armdyn.derive.cemit import with_cse as _with_cse  # noqa: E402
from armdyn.derive.forward import torque_derivatives_function  # noqa: E402
from armdyn.derive.loader import load  # noqa: E402
from armdyn.derive.pipeline import DeriveOptions, derive  # noqa: E402
from armdyn.derive.reader import load_tree  # noqa: E402
from armdyn.derive.regressor import build_model  # noqa: E402
from benchmarks.bench_regressor import _cpu  # noqa: E402
from benchmarks.build import scratch_cache, shared_library  # noqa: E402
from benchmarks.callgrind import CALLGRIND_CALLS  # noqa: E402
from benchmarks.errors import HarnessError  # noqa: E402
from benchmarks.generated import load_generated, shipped_library  # noqa: E402
from benchmarks.harness import measure  # noqa: E402
from benchmarks.kernels import (  # noqa: E402
    PINOCCHIO_FUNCTIONS,
    Kernel,
    entry_point_kernel,
    peer,
    pinocchio_kernel,
)
from benchmarks.timing import HEADLINE  # noqa: E402
from helpers import example_robot_urdf  # noqa: E402

ROBOTS = {"arm3": ROOT / "urdf" / "arm3.urdf", "ur5": "ur5_robot.urdf", "panda": "panda.urdf"}
FLAGS = ("-O3", "-DNDEBUG")
#: The shipped entry points timed (registry keys).
SHIPPED = (
    "forward_dynamics",
    "torque_derivatives",
    "rnea_derivatives",
    "forward_dynamics_derivatives",
    "mass_matrix",
    "torque",
)
CANDIDATES = ("fd_ltl", "fd_aba", "fdd_ad", "tdd_ad", "tdd_structured")
PEERS = {
    "fd_ltl": "pinocchio_aba",
    "fd_aba": "pinocchio_aba",
    "fdd_ad": "pinocchio_aba_derivatives",
    "tdd_ad": "pinocchio_rnea_derivatives",
    "tdd_structured": "pinocchio_rnea_derivatives",
}
"""The Pinocchio kernel of each candidate form, which has no registry row."""
PIN_LABELS = (
    "pinocchio_aba",
    "pinocchio_rnea_derivatives",
    "pinocchio_aba_derivatives",
    "pinocchio_crba",
    "pinocchio_rnea",
)


def versus(key: str) -> str:
    """The Pinocchio kernel ``key`` is compared with: the registry's peer, or a candidate's
    (:data:`PEERS`)."""
    return PEERS[key] if key in CANDIDATES else peer(key) or ""


def _candidates(urdf: Path) -> list[tuple[str, ca.Function, list[str]]]:
    """The candidate forms: label, the symbolic function, its C input names."""
    tree = load_tree(urdf)
    ltl, aba = (build_model(tree, fd_method=m) for m in ("ltl", "aba"))
    q, dq, tau, theta = ltl.forward_dynamics.sx_in()
    ddq = ltl.forward_dynamics.call([q, dq, tau, theta])[0]
    plain = ca.Function(
        "fdd_ad",
        [q, dq, tau, theta],
        [ddq, *(ca.densify(ca.jacobian(ddq, x)) for x in (q, dq, tau))],
    )
    fd_in, tau_in = ["q", "dq", "tau", "theta"], ["q", "dq", "v", "a", "theta"]
    # the two routes of NAME_torque_derivatives (it ships the one of fewer SX operations, split
    # into blocks from cemit.SPLIT_INSTRUCTIONS on), each here as one function
    return [
        ("fd_ltl", ltl.forward_dynamics, fd_in),
        ("fd_aba", aba.forward_dynamics, fd_in),
        ("fdd_ad", plain, fd_in),
        ("tdd_ad", torque_derivatives_function(ltl.torque), tau_in),
        ("tdd_structured", ltl.structured_torque_derivatives, tau_in),
    ]


def _candidate_kernels(urdf: Path, name: str, out: Path) -> list[Kernel]:
    """The candidates as C, one shared library (armdyn's compile cache), as kernels."""
    defs, specs = [], []
    for label, fn, inputs in _candidates(urdf):
        outs = [f"o{k}" for k in range(fn.n_out())]
        defs.append(emit_function(_with_cse(fn), f"bench_{label}", inputs, outs, label)[1])
        sizes = tuple(fn.size1_out(k) * fn.size2_out(k) for k in range(fn.n_out()))
        shape = (fn.size1_out(0),) if fn.size2_out(0) == 1 else (fn.size1_out(0), fn.size2_out(0))
        specs.append((label, inputs, sizes, shape))
    src = out / f"candidates_{name}.c"
    src.write_text("#include <math.h>\n" + "".join(defs))
    lib = shared_library(src, f"libcandidates_{name}.so", FLAGS)
    return [
        Kernel(label, f"candidate {label}", shape, lib, f"bench_{label}", tuple(inputs), sizes)
        for label, inputs, sizes, shape in specs
    ]


def _cell(x: float | None, fmt: str = "{:.0f}") -> str:
    return "-" if x is None else fmt.format(x)


def main() -> int:
    try:
        return _main()
    except HarnessError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1


def _main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--robots", nargs="+", default=["arm3", "ur5", "panda"], choices=sorted(ROBOTS)
    )
    parser.add_argument("--no-callgrind", action="store_true")
    parser.add_argument("--no-candidates", action="store_true")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", type=Path, help="also write the results to this file")
    args = parser.parse_args()
    results = {}
    with tempfile.TemporaryDirectory(prefix="armdyn-bench-dynamics-") as tmp_s:
        tmp = Path(tmp_s)
        for robot in args.robots:
            urdf = ROBOTS[robot]
            path = urdf if isinstance(urdf, Path) else example_robot_urdf(urdf)
            with scratch_cache(tmp / f"cache-{robot}"):  # empty: the compile counts
                t0 = time.perf_counter()
                folder = derive(
                    path, out=tmp / "gen", options=DeriveOptions(derivatives=True)
                ).folder
                t1 = time.perf_counter()
                load(folder)
                t2 = time.perf_counter()
            gen = load_generated(folder)
            library = shipped_library(gen, ("-O3",))
            kernels = [entry_point_kernel(gen, key, library) for key in SHIPPED]
            if not args.no_candidates:
                kernels += _candidate_kernels(path, gen.name, tmp)
            kernels += [pinocchio_kernel(label) for label in PIN_LABELS]
            res = measure(
                kernels,
                urdf=path,
                nv=gen.nv,
                nq=gen.nq,
                n_params=gen.n_params,
                theta=gen.theta,
                flags=FLAGS,
                callgrind=not args.no_callgrind,
                repeat=args.repeat,
            )
            c_kib = (folder / f"{folder.name}.c").stat().st_size / 1024
            results[robot] = {
                "functions": res["functions"],
                "derive_compile_s": t1 - t0,
                "load_s": t2 - t1,
                "c_kib": c_kib,
            }
            print(f"{robot}: done", file=sys.stderr)
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + "\n")
    print(_table(results, args.repeat))
    return 0


def _table(results: dict, repeat: int) -> str:
    n1, n2 = CALLGRIND_CALLS
    lines = [
        f"Measured {datetime.date.today()} on {_cpu()}, -O3 -DNDEBUG on both sides, one "
        f"process per robot, all kernels in alternating blocks, the fastest block of "
        f"{repeat} runs; instructions by callgrind ({n2} - {n1} calls).",
        "",
        "| robot | armdyn | ns | instr | Pinocchio | ns | instr | time ratio | instr ratio |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for robot, r in results.items():
        f = r["functions"]
        for label, arm in f.items():
            if label.startswith("pinocchio_"):
                continue
            key = label.removeprefix("armdyn_")
            pin = f[versus(key)]
            ia, ip = arm.get("instructions_per_call"), pin.get("instructions_per_call")
            lines.append(
                f"| {robot} | {key} | {arm[HEADLINE]:.0f} | {_cell(ia)} | "
                f"{PINOCCHIO_FUNCTIONS[versus(key)]} | {pin[HEADLINE]:.0f} | "
                f"{_cell(ip)} | {arm[HEADLINE] / pin[HEADLINE]:.2f}x | "
                f"{_cell(ia / ip if ia and ip else None, '{:.2f}x')} |"
            )
    lines.append("")
    for robot, r in results.items():
        lines.append(
            f"{robot}: derive --derivatives + compile {r['derive_compile_s']:.1f} s, "
            f"load {r['load_s']:.2f} s, C {r['c_kib']:.0f} KiB"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
