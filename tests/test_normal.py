"""Normal equations in chunks give the dense WLS estimate (identify/normal.py)."""

from __future__ import annotations

import numpy as np
import pytest

from armdyn.identify import consistent_estimate, ident_model, limits_of, ols, random_trajectory, wls
from armdyn.identify.normal import (
    cond_normal,
    embed,
    normal_equations,
    ols_normal,
    predict,
    weighted_factor,
    wls_normal,
)
from armdyn.identify.source import load_model
from helpers import ARM3_URDF, example_robot_urdf


@pytest.mark.parametrize("chunk", [37, 5000], ids=["chunks", "one-chunk"])
def test_wls_from_normal_equations_matches_dense(chunk):
    im = ident_model(load_model(ARM3_URDF))
    traj = random_trajectory(im, limits_of(im), harmonics=3, seed=5)
    t = np.arange(0, 20, 0.01)
    q, dq, ddq = traj.sample(t)
    rng = np.random.default_rng(9)
    theta = im.theta_urdf.copy()
    theta[im.n_standard :] = rng.uniform(0.1, 0.9, len(theta) - im.n_standard)
    W = im.stack(q, dq, ddq)
    tau = (W @ theta).reshape(-1, im.nv)
    tau += np.array([0.05, 0.5, 0.2]) * rng.standard_normal(tau.shape)  # unequal noise
    dense = wls(W[:, list(im.columns)], tau.ravel(), im.nv)
    got = wls_normal(normal_equations(im, q, dq, ddq, tau, chunk=chunk))
    scale = np.abs(dense.theta).max()
    np.testing.assert_allclose(got.theta, dense.theta, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(got.std, dense.std, rtol=1e-6, atol=0)
    np.testing.assert_allclose(got.sigma, dense.sigma, rtol=1e-8, atol=0)
    np.testing.assert_allclose(got.residual_rms, dense.residual_rms, rtol=1e-6, atol=0)
    np.testing.assert_allclose(got.noise, dense.noise, rtol=1e-6, atol=0)
    np.testing.assert_allclose(got.sigma, [0.05, 0.5, 0.2], rtol=0.1, atol=0)


@pytest.mark.parametrize(
    "robot, truth",
    [
        ("arm3", [0.5, 0.02, 0.005]),
        ("ur5", [0.3, 0.3, 0.1, 0.01, 0.005, 0.002]),
    ],
)
def test_wls_noise_is_the_known_per_joint_noise(robot, truth):
    """Noise σ per joint from the WLS residuals matches the noise put in; the OLS residuals
    (the weights) overstate it on the quiet joints, whose fit the noisy joints spoil."""
    urdf = ARM3_URDF if robot == "arm3" else example_robot_urdf("ur5_robot.urdf")
    im = ident_model(load_model(urdf))
    q, dq, ddq = random_trajectory(im, limits_of(im), harmonics=3, seed=5).sample(
        np.arange(0, 20, 0.01)
    )
    rng = np.random.default_rng(9)
    theta = im.theta_urdf.copy()
    theta[im.n_standard :] = rng.uniform(0.1, 0.9, len(theta) - im.n_standard)
    tau = (im.stack(q, dq, ddq) @ theta).reshape(-1, im.nv)
    tau += np.asarray(truth) * rng.standard_normal(tau.shape)
    est = wls_normal(normal_equations(im, q, dq, ddq, tau))
    np.testing.assert_allclose(est.noise, truth, rtol=0.05, atol=0)
    assert np.max(est.sigma / truth) > 1.5  # what the report showed before


def test_ols_factor_and_predictions_match_dense():
    im = ident_model(load_model(ARM3_URDF))
    traj = random_trajectory(im, limits_of(im), harmonics=3, seed=6)
    q, dq, ddq = traj.sample(np.arange(0, 15, 0.01))
    rng = np.random.default_rng(10)
    theta = im.theta_urdf.copy()
    theta[im.n_standard :] = rng.uniform(0.1, 0.9, len(theta) - im.n_standard)
    W = im.stack(q, dq, ddq)
    tau = (W @ theta).reshape(-1, im.nv) + 0.1 * rng.standard_normal((len(q), im.nv))
    ne = normal_equations(im, q, dq, ddq, tau, chunk=300)
    W_b = W[:, list(im.columns)]
    dense, got = ols(W_b, tau.ravel(), im.nv), ols_normal(ne)
    scale = np.abs(dense.theta).max()
    np.testing.assert_allclose(got.theta, dense.theta, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(got.std, dense.std, rtol=1e-6, atol=0)
    np.testing.assert_allclose(got.noise, dense.noise, rtol=1e-6, atol=0)
    np.testing.assert_allclose(cond_normal(ne), np.linalg.cond(W_b), rtol=1e-6, atol=0)
    np.testing.assert_allclose(
        predict(im, q, dq, ddq, theta, chunk=300),
        (W @ theta).reshape(-1, im.nv),
        rtol=0,
        atol=1e-12 * scale,
    )
    np.testing.assert_allclose(
        predict(im, q, dq, ddq, embed(im, dense.theta)),
        (W_b @ dense.theta).reshape(-1, im.nv),
        rtol=0,
        atol=1e-12 * scale,
    )
    # the consistent fit's data term from the factor equals the weighted torque residual
    # of all samples up to a constant, for any θ (checked at the truth and a perturbation)
    w = 1.0 / wls(W_b, tau.ravel(), im.nv).sigma
    R, y = weighted_factor(ne, w)
    Ww, tw = W_b * np.tile(w, len(q))[:, None], tau.ravel() * np.tile(w, len(q))
    np.testing.assert_allclose(R.T @ R, Ww.T @ Ww, rtol=0, atol=1e-9 * np.abs(Ww.T @ Ww).max())
    const = tw @ tw - y @ y
    for th in (theta, theta + rng.normal(0, 0.05, theta.shape)):
        data = np.sum((R @ (im.K @ th) - y) ** 2)
        full = np.sum((Ww @ (im.K @ th) - tw) ** 2)
        np.testing.assert_allclose(data + const, full, rtol=1e-8, atol=0)
    with np.errstate(over="ignore", invalid="ignore"):
        cons = consistent_estimate(im, factor=(R, y))
    assert (
        np.all(np.isfinite(cons.theta))
        and cons.cost <= 0.5 * np.sum((R @ (im.K @ theta) - y) ** 2) * 1.0001
    )  # at least as good as the truth
