"""The excitation optimizer: exact gradients (against central differences), effort limits
on the nominal torques (checked with Pinocchio's rnea) and the multi-start."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from armdyn.identify import ident_model, limits_of, optimize, random_trajectory
from armdyn.identify.excite import _Problem, nominal_torque
from armdyn.identify.source import load_model
from helpers import ARM3_URDF

H, BASE_HZ, GRID = 3, 0.1, 60


@pytest.fixture(scope="module")
def arm3_im():
    return ident_model(load_model(ARM3_URDF))


def _x(traj) -> np.ndarray:
    return np.concatenate([traj.q0, traj.a.ravel(), traj.b.ravel()])


def test_gradients_match_central_differences(arm3_im):
    im, lim = arm3_im, limits_of(arm3_im)
    prob = _Problem(im, lim, BASE_HZ, H, np.arange(GRID) / (GRID * BASE_HZ))
    x = _x(random_trajectory(im, lim, BASE_HZ, H, seed=4, grid=GRID))
    f, g = prob.log_cond(x)
    slack, J = prob.effort(x)
    h = 1e-6
    for k in np.random.default_rng(0).choice(len(x), 6, replace=False):
        e = np.zeros_like(x)
        e[k] = h
        fd = (prob.log_cond(x + e)[0] - prob.log_cond(x - e)[0]) / (2 * h)
        np.testing.assert_allclose(g[k], fd, rtol=0, atol=1e-6 * max(1.0, abs(fd)))
        fd_eff = (prob.effort(x + e)[0] - prob.effort(x - e)[0]) / (2 * h)
        np.testing.assert_allclose(
            J[:, k], fd_eff, rtol=0, atol=1e-6 * max(1.0, np.abs(fd_eff).max())
        )
    assert np.isclose(np.exp(f), np.linalg.cond(im.stack_base(*prob.traj(x).sample(prob.t))))


def test_effort_limits_hold_at_every_sample(arm3_im):
    """Efforts tightened to 80 % of the random start's peak nominal torque: the result
    respects them on the sampled times, by Pinocchio's rnea (an independent route)."""
    im = arm3_im
    n, ns = im.nv, im.n_standard
    assert not np.any(im.theta_urdf[ns:])  # arm3's URDF: no friction, so τ = rnea
    lim = limits_of(im)
    t_grid = np.arange(GRID) / (GRID * BASE_HZ)
    start = random_trajectory(im, lim, BASE_HZ, H, seed=2, grid=GRID)
    peak = np.abs(nominal_torque(im, start, t_grid)).max(axis=0)
    lim = dataclasses.replace(lim, effort=0.8 * peak)
    times = np.arange(0, 10.0, 0.05)
    ex = optimize(im, lim, BASE_HZ, H, seed=2, grid=GRID, sample_t=times, maxiter=30)
    q, dq, ddq = ex.trajectory.sample(times)
    model = pin.buildModelFromUrdf(str(ARM3_URDF))
    data = model.createData()
    tau = np.array([pin.rnea(model, data, *s) for s in zip(q, dq, ddq, strict=True)])
    assert np.all(np.abs(tau) <= lim.effort + 1e-9 * peak)
    assert np.all(q <= lim.hi) and np.all(q >= lim.lo)
    assert np.all(np.abs(dq) <= lim.vel) and np.all(np.abs(ddq) <= lim.acc)
    assert ex.violation <= 0 and ex.cond < ex.cond_initial
    assert np.abs(tau).max(axis=0).max() > 0.3 * lim.effort.max()  # the motion is not frozen
    assert len(ex.cond_starts) == 1 and n == 3


def test_multistart_keeps_the_best(arm3_im):
    im, lim = arm3_im, limits_of(arm3_im)
    ex = optimize(im, lim, BASE_HZ, H, seed=1, grid=GRID, maxiter=10, starts=3)
    assert len(ex.cond_starts) == len(ex.cond_results) == 3
    assert ex.cond == min(ex.cond_results)
    k = ex.cond_results.index(ex.cond)
    assert ex.cond_initial == ex.cond_starts[k]
    t = np.arange(GRID) / (GRID * BASE_HZ)
    again = [
        np.linalg.cond(im.stack_base(*random_trajectory(im, lim, BASE_HZ, H, s, GRID).sample(t)))
        for s in (1, 2, 3)
    ]
    np.testing.assert_allclose(ex.cond_starts, again, rtol=1e-10, atol=0)
