"""Identified θ as the adaptive laws' θ̂(0): tracking of arm3 with an unknown 5 kg payload
from θ0 = URDF and θ0 = identified (docs/identification.md, "Identified θ and the adaptive
laws"). Prints the table of the docs.

    python examples/identified_start.py [--payload 5] [--seed 0]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from armdyn.derive import load
from armdyn.identify.adaptive import compare_starts, identified_theta
from armdyn.sim.config import RunConfig
from armdyn.sim.gamma import scaled_gamma
from armdyn.sim.plant import loaded_theta
from armdyn.sim.trajectory import Sinusoids

ROOT = Path(__file__).resolve().parents[1]


def paper_run(model, theta_true: np.ndarray, t_end: float = 10.0):
    """``config(law, theta0)``: the paper's sin trajectory and gains (tests' paper_config)."""
    traj = Sinusoids.paper("sin", 0.5, 3)
    gamma = scaled_gamma(model, traj, t_end, 1000.0)

    def config(law: str, theta0: np.ndarray) -> RunConfig:
        return RunConfig(
            model=model,
            theta_true=theta_true,
            theta0=theta0,
            traj=traj,
            t_end=t_end,
            controller=law,
            gamma=gamma,
            Kd=np.full(3, 30.0),
            Lam=np.full(3, 30.0),
            eps0=10.0,
            eps_k=1.0,
            eps_min=3.0,
            L=1.0,
            q0=traj(0.0)[0],
            dq0=np.zeros(3),
            label=f"start/{law}",
        )

    return config


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--payload", type=float, default=5.0, help="kg at the tip (default 5)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    model = load(ROOT / "generated" / "arm3")
    truth = loaded_theta(model, args.payload)
    theta_id = identified_theta(model, truth, seed=args.seed)
    rows = compare_starts(model, truth, theta_id, paper_run(model, truth))
    print(f"arm3, {args.payload:g} kg payload at the tip, paper-sin, 10 s; worst joint (rad)")
    print("| law | θ0 | ‖θ0 − θ_true‖ | RMS error | RMS, 2nd half | peak error |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        for key in ("urdf", "identified"):
            print(
                f"| {r.law} | {key} | {r.theta_error[key]:.3g} | {r.rms[key]:.3g} | "
                f"{r.rms_tail[key]:.3g} | {r.peak[key]:.3g} |"
            )


if __name__ == "__main__":
    main()
