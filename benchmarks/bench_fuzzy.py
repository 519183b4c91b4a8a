"""Microbenchmark of the fuzzy gain: Python, C (per ctypes call and in a C loop), skfuzzy.

Run from the repository root::

    python benchmarks/bench_fuzzy.py [--n N] [--skfuzzy-n M] [--points P]

Prints the time per call of each implementation and its speed-up over scikit-fuzzy's
control API, all measured in this run on the same seeded random inputs.
"""

from __future__ import annotations

import argparse
import ctypes
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import law_oracles  # noqa: E402 (the numpy oracle of the fuzzy inference)

from armdyn.sim import fuzzy  # noqa: E402


def _per_call(run: Callable[[], None], calls: int, repeat: int = 5) -> float:
    """Best of `repeat` timings of run() (which makes `calls` calls), in s per call."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - t0)
    return best / calls


def _skfuzzy_sim(points: int):
    import skfuzzy
    from skfuzzy import control as ctrl

    u = np.linspace(0.0, 1.0, points)
    x1, x2 = ctrl.Antecedent(u, "x1"), ctrl.Antecedent(u, "x2")
    out = ctrl.Consequent(u, "L", defuzzify_method="centroid")
    for var in (x1, x2, out):
        for k, name in enumerate(fuzzy.LABELS):
            p = k / 6
            var[name] = skfuzzy.trimf(u, [max(p - 1 / 6, 0.0), p, min(p + 1 / 6, 1.0)])
    table = fuzzy.load_table()
    rules = [
        ctrl.Rule(x1[a] & x2[b], out[table[i][j]])
        for i, a in enumerate(fuzzy.LABELS)
        for j, b in enumerate(fuzzy.LABELS)
    ]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=20000, help="calls for Python and ctypes")
    parser.add_argument("--c-loop-n", type=int, default=1_000_000, help="calls in the C loop")
    parser.add_argument("--skfuzzy-n", type=int, default=40, help="calls for scikit-fuzzy")
    parser.add_argument("--points", type=int, default=24001, help="skfuzzy universe points")
    args = parser.parse_args(argv)

    rng = np.random.default_rng(0)
    x1 = rng.uniform(0.0, 1.0, args.c_loop_n)
    x2 = rng.uniform(0.0, 1.0, args.c_loop_n)
    pairs = list(zip(x1[: args.n].tolist(), x2[: args.n].tolist(), strict=True))
    gain = law_oracles.FuzzyGain()
    e = rng.normal(0.0, 0.05, (args.n, 3))
    de = rng.normal(0.0, 1.5, (args.n, 3))

    results: dict[str, float] = {}

    def py_infer() -> None:
        for a, b in pairs:
            law_oracles.infer(a, b)

    def py_gain() -> None:
        for ei, dei in zip(e, de, strict=True):
            gain(ei, dei)

    results["Python infer(x1, x2)"] = _per_call(py_infer, args.n)
    results["Python FuzzyGain(e, de)"] = _per_call(py_gain, args.n)

    with tempfile.TemporaryDirectory() as tmp:
        lib = fuzzy.build_c_library(tmp, ("-O2",))
        s = fuzzy.c_struct()
        ref = ctypes.byref(s)
        c_infer = lib.armdyn_fuzzy_infer

        def c_per_call() -> None:
            for a, b in pairs:
                c_infer(ref, a, b)

        out = np.empty_like(x1)
        dptr = ctypes.POINTER(ctypes.c_double)
        p1, p2, po = (v.ctypes.data_as(dptr) for v in (x1, x2, out))

        def c_loop() -> None:
            lib.armdyn_fuzzy_infer_n(ref, x1.size, p1, p2, po)

        results["C via ctypes, per call"] = _per_call(c_per_call, args.n)
        results["C loop inside C"] = _per_call(c_loop, x1.size)
        check = max(abs(out[i] - law_oracles.infer(x1[i], x2[i])) for i in range(1000))

    sim = _skfuzzy_sim(args.points)
    sk_pairs = pairs[: args.skfuzzy_n]

    def sk() -> None:
        for a, b in sk_pairs:
            sim.input["x1"] = a
            sim.input["x2"] = b
            sim.compute()

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        results[f"scikit-fuzzy control ({args.points} pts)"] = _per_call(sk, len(sk_pairs), 1)
        sk_err = 0.0
        for a, b in sk_pairs:
            sim.input["x1"] = a
            sim.input["x2"] = b
            sim.compute()
            sk_err = max(sk_err, abs(sim.output["L"] - law_oracles.infer(a, b)))

    t_sk = results[f"scikit-fuzzy control ({args.points} pts)"]
    print(f"{'implementation':42s} {'per call':>12s} {'vs skfuzzy':>12s}")
    for name, t in results.items():
        print(f"{name:42s} {t * 1e6:10.3f} us {t_sk / t:11.0f}x")
    print(f"max |C - Python| on 1000 inputs: {check:.2e}")
    print(f"max |skfuzzy - Python| on {len(sk_pairs)} inputs: {sk_err:.2e}")


if __name__ == "__main__":
    main()
