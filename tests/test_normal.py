"""Normal equations in chunks give the dense WLS estimate (identify/normal.py)."""

from __future__ import annotations

import numpy as np
import pytest

from armdyn.identify import ident_model, limits_of, random_trajectory, wls
from armdyn.identify.normal import normal_equations, wls_normal
from armdyn.identify.source import load_model
from conftest import ARM3_URDF


@pytest.mark.parametrize("chunk", [37, 5000], ids=["chunks", "one-chunk"])
def test_wls_from_normal_equations_matches_dense(chunk):
    im = ident_model(load_model(ARM3_URDF))
    traj = random_trajectory(im, limits_of(im), harmonics=3, seed=5)
    t = np.arange(0, 20, 0.01)
    q, dq, ddq = traj.sample(t)
    rng = np.random.default_rng(9)
    theta = im.theta_urdf.copy()
    theta[im.n_standard:] = rng.uniform(0.1, 0.9, len(theta) - im.n_standard)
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
    np.testing.assert_allclose(got.cond, dense.cond, rtol=1e-6, atol=0)
    np.testing.assert_allclose(got.sigma, [0.05, 0.5, 0.2], rtol=0.1, atol=0)
