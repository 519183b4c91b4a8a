"""Each generated law against its numpy oracle (tests/law_oracles.py), at random states.

The symbolic kernel (controller/laws.py, evaluated by CasADi) and the compiled C step
(controller/emit.py, through the loader) are compared with the oracles, which form Y and
multiply, on arm3, Panda and UR5: τ, the monitor (L, ρ̂, ε used, ‖Yᵀr‖) and the next state,
for every law and structure, with both regimes of Eq. 9 taken.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from law_oracles import LAWS, FuzzyGain, RobustAdaptive, infer

from armdyn.controller.cached import law_controller
from armdyn.controller.law_spec import Structure
from armdyn.controller.laws import build_law
from armdyn.controller.params import run_law, run_params
from armdyn.derive.loader import load
from armdyn.derive.pipeline import folder_model
from armdyn.sim.config import RunConfig
from armdyn.sim.fuzzy import AXES_MODES, FuzzyConfig
from armdyn.sim.trajectory import Sinusoids

STATES = 12  # random states per law and robot
TAU_ATOL = 1e-10  # relative to the torque scale 1 + max |tau|

# (controller, gain, kd_mass > 0, layer guard)
CASES = {
    "fixed": ("robust", "fixed", False, False),
    "fixed-mass-guard": ("robust", "fixed", True, True),
    "fuzzy-mass-guard": ("robust", "fuzzy", True, True),
    "fuzzy": ("robust", "fuzzy", False, False),
    "slotine-li-mass": ("slotine-li", "fixed", True, False),
    "slotine-li": ("slotine-li", "fixed", False, False),
    "computed-torque": ("computed-torque", "fixed", False, False),
    "pd-gravity-mass": ("pd-gravity", "fixed", True, False),
}


@pytest.fixture(scope="module")
def models(derived):
    """The compiled model and its symbolic model (one robot of the session's three)."""
    model = load(derived)
    return model, folder_model(model.manifest)


def _config(model, rng, case: str, axes: str = "error-rate") -> RunConfig:
    controller, gain, mass, guard = CASES[case]
    n, p = model.nv, model.n_params
    A = rng.normal(size=(n, n))
    traj = Sinusoids(
        c=rng.uniform(-0.5, 0.5, n),
        A=rng.uniform(0.1, 0.5, n),
        w=rng.uniform(0.5, 3.0, n),
        phi=rng.uniform(-np.pi, np.pi, n),
    )
    return RunConfig(
        model=model,
        theta_true=model.theta,
        theta0=model.theta,
        traj=traj,
        dt=1e-3,
        controller=controller,
        gain=gain,
        Kd=A @ A.T + n * np.eye(n),
        Lam=rng.uniform(5.0, 40.0, n),
        kd_mass=float(rng.uniform(10.0, 100.0)) if mass else 0.0,
        rho0=float(rng.uniform(0.1, 5.0)),
        eps0=float(10.0 ** rng.uniform(-3.0, 2.0)),
        eps_k=float(rng.uniform(0.5, 2.0)),
        eps_min=0.01,
        layer_room=float(rng.uniform(1e2, 1e4)) if guard else 0.0,
        L=float(rng.uniform(0.1, 3.0)),
        fuzzy=FuzzyConfig(axes=axes, e_max=0.05, de_max=0.5, lam=20.0, L_min=0.1, L_max=1.9),
        gamma=rng.uniform(0.0, 1e-3, p),
    )


def _oracle(cfg: RunConfig):
    return RobustAdaptive(cfg) if cfg.controller == "robust" else LAWS[cfg.controller](cfg)


def _state(rng, cfg: RunConfig) -> tuple[float, np.ndarray, np.ndarray]:
    """A time and a measured state near the reference (errors of 0.001-0.1 rad)."""
    t = float(rng.uniform(0.0, 10.0))
    qd, dqd, _ = cfg.traj(t)
    scale = 10.0 ** rng.uniform(-3.0, -1.0)
    return t, qd + scale * rng.normal(size=cfg.n), dqd + 10 * scale * rng.normal(size=cfg.n)


def _w_norm(oracle, nw: float) -> float:
    """|Y^T r| of the oracle's last sample (Slotine-Li keeps w; Spong returns its norm)."""
    return float(np.linalg.norm(oracle._w)) if hasattr(oracle, "_w") else nw


def _x0(spec, cfg: RunConfig) -> np.ndarray:
    if spec.name in ("fixed", "fuzzy"):
        return np.array([cfg.rho0, cfg.eps0])
    return np.asarray(cfg.theta0, float) if spec.name == "slotine-li" else np.zeros(0)


@pytest.mark.parametrize("case", sorted(CASES))
def test_kernel_equals_oracle(models, rng, case):
    """τ, the monitor and the next state of the SX kernel equal the oracle's at random
    states; Spong's law takes both regimes of Eq. 9 over the states."""
    model, symbolic = models
    regimes = set()
    for _ in range(STATES):
        cfg = _config(model, rng, case)
        law, structure = run_law(cfg)
        lf = build_law(symbolic, law, structure)
        spec = lf.spec
        P = lf.context_params(np.concatenate(list(run_params(spec, cfg).values())))
        t, q, dq = _state(rng, cfg)
        qd, dqd, ddqd = cfg.traj(t)
        args = [q, dq, qd, dqd, ddqd]
        if spec.n_state:
            args.append(_x0(spec, cfg))
        args.append(P)
        oracle = _oracle(cfg)
        tau_ref, L_ref, nw_ref = oracle.control(t, q, dq)
        if spec.fuzzy:
            x1, x2 = FuzzyGain(cfg.fuzzy).axes(q - qd, dq - dqd)
            xf = np.asarray(lf.features(q, dq, qd, dqd, P)).ravel()
            np.testing.assert_allclose(xf, [x1, x2], rtol=0, atol=1e-13)
            args.append(infer(x1, x2))
        outs = [np.asarray(o).ravel() for o in lf.kernel(*args)]
        tau, mon = outs[0], outs[-1]
        scale = 1.0 + np.max(np.abs(tau_ref))
        np.testing.assert_allclose(tau, tau_ref, rtol=0, atol=TAU_ATOL * scale)
        np.testing.assert_allclose(mon[3], _w_norm(oracle, nw_ref), rtol=1e-11, atol=1e-12)
        oracle.advance(L_ref, nw_ref)
        if spec.name in ("fixed", "fuzzy"):
            np.testing.assert_allclose(mon[0], L_ref, rtol=1e-13, atol=0)
            np.testing.assert_allclose(mon[1:3], [cfg.rho0, oracle.eps_used], rtol=1e-12, atol=0)
            np.testing.assert_allclose(outs[1], [oracle.rho_hat, oracle.eps], rtol=1e-12, atol=0)
            regimes.add(bool(cfg.rho0 * nw_ref > oracle.eps_used))
        elif spec.name == "slotine-li":
            np.testing.assert_allclose(outs[1], oracle.theta_hat, rtol=0, atol=1e-12)
    if CASES[case][0] == "robust":
        assert regimes == {True, False}, f"only one regime of Eq. 9 taken: {regimes}"


@pytest.mark.parametrize("axes", AXES_MODES)
def test_fuzzy_features_in_every_axes_mode(models, rng, axes):
    """The kernel's fuzzy inputs equal the oracle's in each axes mode (x clipped to 1)."""
    model, symbolic = models
    if axes == "e1-e2" and model.nv < 2:
        pytest.skip("e1-e2 needs two joints")
    cfg = _config(model, rng, "fuzzy", axes)
    lf = build_law(symbolic, "fuzzy", Structure(fuzzy_axes=axes))
    P = lf.context_params(np.concatenate(list(run_params(lf.spec, cfg).values())))
    seen_clip = False
    for _ in range(STATES):
        t, q, dq = _state(rng, cfg)
        qd, dqd, _ = cfg.traj(t)
        ref = FuzzyGain(cfg.fuzzy).axes(q - qd, dq - dqd)
        got = np.asarray(lf.features(q, dq, qd, dqd, P)).ravel()
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-13)
        seen_clip |= 1.0 in ref
    assert seen_clip or axes == "e1-e2", "no state saturated an axis"


@pytest.mark.parametrize(
    "case",
    [
        "fixed-mass-guard",
        "fuzzy-mass-guard",
        "slotine-li-mass",
        "computed-torque",
        "pd-gravity-mass",
    ],
)
def test_compiled_step_equals_oracle_over_steps(models, rng, case):
    """The compiled C step, run for 50 periods along the reference, equals the oracle stepped
    alongside (τ, monitor, state), with torque limits that clamp some samples (status 1)."""
    model, _ = models
    cfg = _config(model, rng, case)
    law, structure = run_law(cfg)
    ctrl = law_controller(model, law, structure)
    states = []
    for k in range(50):
        qd, dqd, ddqd = cfg.traj(k * cfg.dt)
        _, q, dq = _state(rng, cfg)
        states.append((k * cfg.dt, qd + 0.1 * (q - qd), dqd + 0.1 * (dq - dqd)))
    probe = _oracle(cfg)
    tau_free = np.array([probe.control(t, q, dq)[0] for t, q, dq in states])
    share = 0.5 ** (1.0 / cfg.n)  # each joint's quantile: about half the samples clamp none
    limit = np.quantile(np.abs(tau_free), share, axis=0) + 1e-9
    cfg = dataclasses.replace(cfg, tau_max=limit)
    ctrl.init(run_params(ctrl.spec, cfg))
    oracle = _oracle(cfg)
    statuses = set()
    for t, q, dq in states:
        qd, dqd, ddqd = cfg.traj(t)
        tau_ref, L_ref, nw_ref = oracle.control(t, q, dq)
        tau, status = ctrl.step(q, dq, qd, dqd, ddqd)
        statuses.add(status)
        scale = 1.0 + np.max(np.abs(tau_ref))
        np.testing.assert_allclose(tau, tau_ref, rtol=0, atol=TAU_ATOL * scale)
        assert status == int(np.any(np.abs(tau) >= cfg.tau_max))
        mon = ctrl.monitor()
        np.testing.assert_allclose(mon["w_norm"], _w_norm(oracle, nw_ref), rtol=1e-11, atol=1e-12)
        oracle.advance(L_ref, nw_ref)
        if law in ("fixed", "fuzzy"):
            np.testing.assert_allclose(mon["L"], L_ref, rtol=1e-12, atol=0)
            np.testing.assert_allclose(mon["eps_used"], oracle.eps_used, rtol=1e-12, atol=0)
            np.testing.assert_allclose(ctrl.state(), [oracle.rho_hat, oracle.eps], rtol=1e-12)
        elif law == "slotine-li":
            np.testing.assert_allclose(ctrl.state(), oracle.theta_hat, rtol=0, atol=1e-12)
    assert statuses == {0, 1}, statuses
