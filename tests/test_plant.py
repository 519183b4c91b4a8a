"""The plant: payload parameters, accelerations against Pinocchio's ABA, energy conservation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from armdyn.sim.plant import TIP, Plant, loaded_theta, payload_theta
from armdyn.sim.simloop import run_c

ROOT = Path(__file__).resolve().parent.parent


def _pin_model(theta: np.ndarray) -> pin.Model:
    model = pin.buildModelFromUrdf(str(ROOT / "urdf" / "arm3.urdf"))
    for i in range(1, model.njoints):
        model.inertias[i] = pin.Inertia.FromDynamicParameters(theta[10 * (i - 1) : 10 * i])
    return model


def test_payload_theta_is_a_point_mass():
    m, p = 2.5, np.array([1.0, 0.2, -0.3])
    got = payload_theta(m, p)
    want = pin.Inertia(m, p, np.zeros((3, 3))).toDynamicParameters()
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)


def test_loaded_theta_adds_payload_to_last_body(arm3):
    theta = loaded_theta(arm3, 5.0)
    np.testing.assert_allclose(theta[:20], arm3.theta[:20], rtol=0, atol=0)
    np.testing.assert_allclose(
        theta[20:] - arm3.theta[20:], payload_theta(5.0, TIP), rtol=0, atol=1e-14
    )


@pytest.mark.parametrize("payload", [0.0, 5.0])
def test_accel_matches_pinocchio_aba(arm3, payload):
    theta = loaded_theta(arm3, payload)
    _assert_accel_is_aba(Plant(arm3, theta), _pin_model(theta), n=50, seed=1)


def _assert_accel_is_aba(plant: Plant, model, n: int, seed: int) -> None:
    data = model.createData()
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q, dq, tau = rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3), rng.uniform(-200, 200, 3)
        want = pin.aba(model, data, q, dq, tau)
        np.testing.assert_allclose(
            plant.accel(q, dq, tau), want, rtol=0, atol=1e-9 * (1 + np.abs(want).max())
        )


def test_free_motion_conserves_energy(arm3, paper_config):
    """tau = 0, no damping: T + V constant to 1e-6 relative over 10 s (C loop, RK4, 1 ms)."""
    theta = loaded_theta(arm3, 5.0)
    cfg = paper_config(
        controller="none",
        q0=np.array([0.3, 0.8, -0.5]),
        dq0=np.array([1.0, -0.5, 0.8]),
        t_end=10.0,
        q_limit=1e3,
        dq_limit=1e3,
    )
    res = run_c(cfg)
    assert res.status == 0 and len(res.t) == 10001
    model = _pin_model(theta)
    data = model.createData()
    plant = Plant(arm3, theta)
    energy = np.array(
        [
            plant.kinetic_energy(q, dq) + pin.computePotentialEnergy(model, data, q)
            for q, dq in zip(res.q, res.dq, strict=True)
        ]
    )
    kinetic0 = plant.kinetic_energy(res.q[0], res.dq[0])
    # Relative to the motion's energy scale: |E0| and the initial kinetic energy (V's zero is
    # arbitrary, so |E0| alone could be small by accident).
    scale = max(abs(energy[0]), kinetic0)
    assert np.max(np.abs(energy - energy[0])) / scale <= 1e-6
    assert np.ptp(res.q[:, 1]) > 1.0  # the arm really swings


def test_simulator_runs_on_base_parameters(tmp_path, arm3, paper_config):
    """A --params base folder: the same true plant (vs Pinocchio's aba), and the law runs.

    The closed loops differ on purpose: the robust term uses ‖Yᵀr‖, and Y_b has other
    columns than Y.
    """
    from armdyn.derive.loader import load
    from armdyn.derive.pipeline import DeriveOptions, derive

    base = load(derive("urdf/arm3.urdf", out=tmp_path, options=DeriveOptions(params="base")).folder)
    np.testing.assert_allclose(base.theta, base.base_map @ arm3.theta, rtol=0, atol=1e-15)
    theta_b = loaded_theta(base, 5.0)
    np.testing.assert_allclose(theta_b, base.base_map @ loaded_theta(arm3, 5.0), rtol=0, atol=1e-14)
    _assert_accel_is_aba(Plant(base, theta_b), _pin_model(loaded_theta(arm3, 5.0)), n=20, seed=2)
    res = run_c(paper_config("sin", t_end=2.0, model=base, theta_true=theta_b, theta0=base.theta))
    assert res.status == 0 and np.all(np.isfinite(res.q))
