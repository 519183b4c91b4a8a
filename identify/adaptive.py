"""Identified parameters as the adaptive laws' starting θ̂ (issue 11, item 5).

The adaptive laws (Slotine–Li, Spong's robust law) and computed torque all take a nominal
θ0 in the model's parameterization. Identification gives one: the physically consistent
θ_full (standard parameters of every body, then the model's friction) minus the offsets.
:func:`compare_starts` identifies the loaded arm from a synthetic excitation log and runs
the same closed loop from θ0 = URDF (the payload unknown) and from θ0 = identified.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..derive.arrays import FloatArray
from ..derive.loader import CompiledModel
from ..sim.config import RunConfig
from .consistent import consistent_estimate
from .estimate import wls
from .excite import limits_of, optimize
from .regression import ident_model

LAWS = ("slotine-li", "robust", "computed-torque")
"""The laws compared: both adaptive laws and the non-adaptive computed torque."""


@dataclass(frozen=True)
class StartComparison:
    """Tracking from two starting θ̂ (worst joint, rad).

    Attributes:
        law: the RunConfig controller.
        rms: {"urdf", "identified"}: worst-joint RMS of q - q_d over the run.
        rms_tail: the same over the run's second half.
        peak: {"urdf", "identified"}: max |q - q_d| over the run.
        theta_error: {"urdf", "identified"}: ‖θ0 - θ_true‖ (model's parameterization).
    """

    law: str
    rms: dict[str, float]
    rms_tail: dict[str, float]
    peak: dict[str, float]
    theta_error: dict[str, float]


def identified_theta(
    model: CompiledModel,
    theta_true: FloatArray,
    seed: int = 0,
    noise: float = 0.01,
    duration: float = 30.0,
    rate_hz: float = 100.0,
    harmonics: int = 3,
    iterations: int = 30,
) -> FloatArray:
    """θ0 (n_params,) identified from a synthetic log of the arm with ``theta_true``.

    An excitation trajectory of ``model``'s limits (seed ``seed``), τ = W θ_true plus
    Gaussian noise of ``noise`` × each joint's RMS torque, WLS on the base parameters, then
    the physically consistent estimate; its standard parameters and friction are θ0.
    """
    im = ident_model(model)
    ex = optimize(im, limits_of(im), 0.1, harmonics, seed=seed, maxiter=iterations)
    t = np.arange(int(round(duration * rate_hz))) / rate_hz
    W = im.stack(*ex.trajectory.sample(t))
    n, P = im.nv, model.n_params
    tau = (W @ np.concatenate([theta_true, np.zeros(n)])).reshape(-1, n)
    sigma = noise * np.sqrt(np.mean(tau**2, axis=0))
    tau = (tau + sigma * np.random.default_rng(seed + 1).standard_normal(tau.shape)).ravel()
    W_b = W[:, list(im.columns)]
    est = wls(W_b, tau, n)
    with np.errstate(over="ignore", invalid="ignore"):  # the solver's rejected trial steps
        cons = consistent_estimate(im, W_b, tau, np.tile(1.0 / est.sigma, len(t)))
    return cons.theta[:P]


def compare_starts(
    model: CompiledModel,
    theta_true: FloatArray,
    theta_identified: FloatArray,
    config: Callable[[str, FloatArray], RunConfig],
    laws: tuple[str, ...] = LAWS,
) -> list[StartComparison]:
    """Run each law from θ0 = ``model.theta`` (URDF) and θ0 = ``theta_identified``.

    Args:
        model: the generated model.
        theta_true: (p,) the simulated arm (e.g. with a payload).
        theta_identified: (p,) from :func:`identified_theta`.
        config: ``config(law, theta0) -> RunConfig`` (gains, trajectory, horizon).

    A run that stops early (status ≠ 0) is compared on the samples it logged.
    """
    from ..sim.simloop import run_c

    out: list[StartComparison] = []
    for law in laws:
        rms: dict[str, float] = {}
        tail: dict[str, float] = {}
        peak: dict[str, float] = {}
        err: dict[str, float] = {}
        for key, theta0 in (("urdf", model.theta), ("identified", theta_identified)):
            res = run_c(config(law, np.asarray(theta0, dtype=float)))
            e = res.error
            rms[key] = float(np.max(np.sqrt(np.mean(e**2, axis=0))))
            tail[key] = float(np.max(np.sqrt(np.mean(e[len(e) // 2 :] ** 2, axis=0))))
            peak[key] = float(np.abs(e).max())
            err[key] = float(np.linalg.norm(np.asarray(theta0) - theta_true))
        out.append(StartComparison(law, rms, tail, peak, err))
    return out
