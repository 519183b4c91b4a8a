"""Benchmark the closed loop: 10 s runs at 1 kHz in C, for every law, on arm3 and Panda.

- arm3, paper-sin: Spong's law (fixed and fuzzy L) and the baselines, the C loop against
  the numpy reference loop (same law, same results);
- Panda (example-robot-data, 9 joints with the fingers, 90 parameters; derived into a
  temporary folder): every law in the C loop with each plant integrator (RK4, semi-implicit
  Euler) and free motion (the plant alone, RK4); the laws are the generated controllers'
  steps (armdyn.controller), the numpy reference loop is tests/reference_loop.py;
- the wall time of ``armdyn simulate --scenario paper`` (figures included).

Times are the best of ``--repeat`` calls of ``sim.simloop.run_c`` (the ctypes call, the log
arrays and the Result included), measured as the calling thread's CPU time
(``time.thread_time``): the loop is single-threaded, and on a shared 2-core machine the wall
time also counts the time other processes hold the core; the best of several, because
contention only ever adds time. Issue 9's bar: a 10 s Panda run >= 1000x real time.

Run: ``python benchmarks/bench_sim.py [--repeat N]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from reference_loop import run_reference  # noqa: E402 (the numpy oracle loop)

from armdyn.derive import derive  # noqa: E402
from armdyn.derive.loader import load  # noqa: E402
from armdyn.sim.config import INTEGRATORS, RunConfig  # noqa: E402
from armdyn.sim.gamma import scaled_gamma  # noqa: E402
from armdyn.sim.plant import loaded_theta  # noqa: E402
from armdyn.sim.scenario import load_scenario, runs  # noqa: E402
from armdyn.sim.simloop import run_c  # noqa: E402
from armdyn.sim.trajectory import Sinusoids  # noqa: E402
from helpers import example_robot_urdf  # noqa: E402

LAWS = ("robust", "slotine-li", "computed-torque", "pd-gravity")


def _time(fn, repeat: int) -> float:
    """Best CPU time of the calling thread over ``repeat`` calls of fn, s."""
    times = []
    for _ in range(repeat):
        t0 = time.thread_time()
        fn()
        times.append(time.thread_time() - t0)
    return min(times)


def _row(label: str, cfg: RunConfig, repeat: int, numpy_too: bool) -> None:
    res = run_c(cfg)  # compile and warm up
    t_c = _time(lambda: run_c(cfg), repeat)
    text = (
        f"{label:<42} C loop {t_c * 1e3:6.1f} ms ({cfg.t_end / t_c:5.0f}x real time"
        f", status {res.status})"
    )
    if numpy_too:
        t_py = _time(lambda: run_reference(cfg), 1)
        text += f"  numpy loop {t_py:5.2f} s, ratio {t_py / t_c:4.0f}x"
    print(text, flush=True)


def _arm3(repeat: int) -> None:
    model = load(ROOT / "generated" / "arm3")
    fixed = next(
        s.config for s in runs(load_scenario("paper-sin"), model) if s.controller == "fixed"
    )
    for spec in runs(load_scenario("paper-sin"), model):
        _row(f"arm3 paper-sin/{spec.controller}", spec.config, repeat, True)
    gamma = scaled_gamma(model, fixed.traj, fixed.t_end, 1000.0)
    for law in LAWS[1:]:
        _row(
            f"arm3 paper-sin/{law}",
            dataclasses.replace(fixed, controller=law, gamma=gamma),
            repeat,
            True,
        )


def panda_config(out: Path) -> RunConfig:
    """Panda (9 joints) tracking 0.2 sin t on the arm joints (fingers held at 0), 0.5 kg
    unknown at 0.1 m along the last body's z; K_D = 5, Lambda = 10, eps0 = 10, eps_min = 3,
    L = 0.01, Slotine-Li stiffness 1 N m/rad: gentle settings every law runs with. The
    divergence limits are wide (1e3 rad, 1e4 rad/s) so that free motion (``none``, the
    plant alone) runs the whole 10 s."""
    model = load(derive(example_robot_urdf("panda.urdf"), out=out).folder)
    n = model.nv
    amp = np.r_[np.full(7, 0.2), np.zeros(n - 7)]
    traj = Sinusoids(np.zeros(n), amp, np.ones(n), np.zeros(n))
    return RunConfig(
        model=model,
        theta_true=loaded_theta(model, 0.5, (0.0, 0.0, 0.1)),
        theta0=model.theta,
        traj=traj,
        t_end=10.0,
        dt=1e-3,
        Kd=np.full(n, 5.0),
        Lam=np.full(n, 10.0),
        eps0=10.0,
        eps_min=3.0,
        L=0.01,
        gamma=scaled_gamma(model, traj, 10.0, 1.0),
        q0=traj(0.0)[0],
        dq0=np.zeros(n),
        q_limit=1e3,
        dq_limit=1e4,
        label="panda",
    )


def _panda(repeat: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        cfg = panda_config(Path(tmp))
        print(f"panda: {cfg.n} joints, {cfg.model.n_params} parameters", flush=True)
        for integrator in INTEGRATORS:
            for law in ("none", *LAWS):
                if law == "none" and integrator != "rk4":
                    continue  # free motion diverges (falls) under the first-order scheme
                _row(
                    f"panda/{law}/{integrator}",
                    dataclasses.replace(cfg, controller=law, integrator=integrator),
                    repeat,
                    False,
                )


def main() -> int:
    """Prints the timings; returns 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=11, help="C-loop repetitions (best)")
    args = parser.parse_args()
    _arm3(args.repeat)
    _panda(args.repeat)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        subprocess.run(
            [
                sys.executable,
                "-m",
                "armdyn.cli",
                "simulate",
                "--scenario",
                "paper",
                "--out",
                str(Path(tmp) / "out"),
            ],
            check=True,
            capture_output=True,
        )
        print(
            f"armdyn simulate --scenario paper: {time.perf_counter() - t0:.2f} s wall "
            "(process start, 4 runs, 6 figures)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
