"""Assembling the stacked regressor W for N samples: armdyn's batch call against Pinocchio.

Three ways to build W (N n, p) for N UR5 samples, in the same run:

- armdyn: ``model.regressor_batch(q, dq, v, a)``, one call into the generated
  ``NAME_regressor_batch`` (a C loop around ``NAME_regressor``) on one thread, then split
  over the available cores (``threads=None``), for the standard W and for the base W_b of
  a ``--params base`` model (the columns identification solves for);
- a C++ loop over ``pinocchio::computeJointTorqueRegressor``: the per-call time that
  benchmarks/harness.py measures (benchmarks/pinocchio_bench.cpp, against the pin wheel)
  times N, i.e. without even storing the results (a lower bound for the loop);
- a Python loop over ``pinocchio.computeJointTorqueRegressor`` writing into W.

Two rows that do not write the dense W, for what bounds the time: armdyn's batch call in
chunks of 2048 samples into one reused buffer (cache-resident: the evaluation cost without
the memory traffic of a 288 MB W), and ``identify.normal.normal_equations`` (the chunked
per-joint W_bᵀW_b, W_bᵀτ that WLS needs; numpy's BLAS for the products).

Bars (issue 11): armdyn <= 0.25x the C++ loop and <= 0.01x the Python loop.

    python benchmarks/bench_batch.py [--samples 100000] [--robot ur5] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

from armdyn.derive import derive, load  # noqa: E402
from armdyn.derive.loader import _batch_threads  # noqa: E402
from armdyn.derive.pipeline import DeriveOptions  # noqa: E402
from armdyn.identify import ident_model  # noqa: E402
from armdyn.identify.normal import CHUNK, normal_equations  # noqa: E402
from benchmarks.harness import run  # noqa: E402
from benchmarks.timing import HEADLINE  # noqa: E402
from helpers import example_robot_urdf  # noqa: E402

ROBOTS = {"ur5": "ur5_robot.urdf", "panda": "panda.urdf"}


def _best_s(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench(robot: str, samples: int, folder: Path, repeat: int = 5) -> dict:
    """Seconds to assemble W for ``samples`` samples three ways, and the ratios."""
    urdf = example_robot_urdf(ROBOTS[robot])
    model = load(derive(urdf, out=folder))
    n, p = model.nv, model.n_params
    rng = np.random.default_rng(0)
    q, dq, a = (rng.uniform(-1.0, 1.0, (samples, n)) for _ in range(3))
    W = np.empty((samples * n, p))
    t_armdyn = _best_s(lambda: model.regressor_batch(q, dq, dq, a, out=W, threads=1), repeat)
    threads = _batch_threads(None, samples)
    t_threads = _best_s(lambda: model.regressor_batch(q, dq, dq, a, out=W, threads=threads), repeat)
    base = load(derive(urdf, out=folder / "base", options=DeriveOptions(params="base")))
    W_b = np.empty((samples * n, base.n_params))
    t_base = _best_s(lambda: base.regressor_batch(q, dq, dq, a, out=W_b, threads=1), repeat)
    t_base_threads = _best_s(
        lambda: base.regressor_batch(q, dq, dq, a, out=W_b, threads=threads), repeat
    )

    pm = pin.buildModelFromUrdf(str(urdf))
    pd = pm.createData()
    W_pin = np.empty((samples * n, p))

    def python_loop() -> None:
        for k in range(samples):
            W_pin[k * n : (k + 1) * n] = pin.computeJointTorqueRegressor(pm, pd, q[k], dq[k], a[k])

    t_python = _best_s(python_loop, 1)
    chunk = CHUNK
    buf = np.empty((chunk, n, p))

    def chunked() -> None:
        for s in range(0, samples, chunk):
            e = min(samples, s + chunk)
            model.regressor_batch(q[s:e], dq[s:e], dq[s:e], a[s:e], out=buf[: e - s])

    t_chunked = _best_s(chunked, repeat)
    im = ident_model(model)
    tau = rng.standard_normal((samples, n))
    t_normal = _best_s(lambda: normal_equations(im, q, dq, a, tau, chunk), repeat)
    worst = float(np.max(np.abs(W - W_pin)) / max(1.0, float(np.max(np.abs(W_pin)))))

    cxx = run(urdf, None, callgrind=False, functions=("regressor",), blocks=21)
    t_cxx = cxx["functions"]["pinocchio_regressor"][HEADLINE] * 1e-9 * samples
    return {
        "robot": robot,
        "samples": samples,
        "nv": n,
        "n_params": p,
        "armdyn_batch_s": t_armdyn,
        "pinocchio_cxx_loop_s": t_cxx,
        "threads": threads,
        "armdyn_batch_threads_s": t_threads,
        "base_n_params": base.n_params,
        "armdyn_base_batch_s": t_base,
        "armdyn_base_batch_threads_s": t_base_threads,
        "ratio_threads_vs_cxx": t_threads / t_cxx,
        "ratio_base_vs_cxx": t_base / t_cxx,
        "ratio_base_threads_vs_cxx": t_base_threads / t_cxx,
        "ratio_base_threads_vs_python": t_base_threads / t_python,
        "pinocchio_python_loop_s": t_python,
        "armdyn_chunked_no_W_s": t_chunked,
        "normal_equations_s": t_normal,
        "base_columns": len(im.columns),
        "ratio_vs_cxx": t_armdyn / t_cxx,
        "ratio_vs_python": t_armdyn / t_python,
        "max_rel_difference_W": worst,
        "load_average": os.getloadavg()[0],
        "ratio_chunked_vs_cxx": t_chunked / t_cxx,
        "ratio_chunked_vs_python": t_chunked / t_python,
        "ratio_normal_vs_cxx": t_normal / t_cxx,
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print a table (or JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--robot", choices=sorted(ROBOTS), default="ur5")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        r = bench(args.robot, args.samples, Path(tmp))
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    print(
        f"W for {r['samples']} {r['robot']} samples ({r['samples'] * r['nv']} x "
        f"{r['n_params']}); W agrees with Pinocchio's to {r['max_rel_difference_W']:.1e}"
    )
    rows = [
        (
            "C++ loop, computeJointTorqueRegressor",
            r["pinocchio_cxx_loop_s"],
            "the per-call time x N, results not stored: a lower bound",
        ),
        (
            "armdyn regressor_batch, 1 thread",
            r["armdyn_batch_s"],
            f"ratio {r['ratio_vs_cxx']:.3f} vs C++ (bar <= 0.25), "
            f"{r['ratio_vs_python']:.4f} vs Python (bar <= 0.01)",
        ),
        (
            f"armdyn regressor_batch, {r['threads']} threads",
            r["armdyn_batch_threads_s"],
            f"ratio {r['ratio_threads_vs_cxx']:.3f} vs C++",
        ),
        (
            f"base W_b ({r['base_n_params']} columns), 1 thread",
            r["armdyn_base_batch_s"],
            f"ratio {r['ratio_base_vs_cxx']:.3f} vs C++",
        ),
        (
            f"base W_b, {r['threads']} threads",
            r["armdyn_base_batch_threads_s"],
            f"ratio {r['ratio_base_threads_vs_cxx']:.3f} vs C++, "
            f"{r['ratio_base_threads_vs_python']:.4f} vs Python",
        ),
        ("Python loop, pin.computeJointTorqueRegressor", r["pinocchio_python_loop_s"], ""),
        (
            f"armdyn in {CHUNK}-sample chunks, no W",
            r["armdyn_chunked_no_W_s"],
            f"ratio {r['ratio_chunked_vs_cxx']:.3f} vs C++, "
            f"{r['ratio_chunked_vs_python']:.4f} vs Python",
        ),
        (
            "normal equations (W_b^T W_b per joint)",
            r["normal_equations_s"],
            f"ratio {r['ratio_normal_vs_cxx']:.3f} vs C++",
        ),
    ]
    for label, seconds, note in rows:
        print(f"  {label:<46} {seconds * 1e3:9.1f} ms   {note}")
    print(f"  load average {r['load_average']:.2f} (2 cores)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
