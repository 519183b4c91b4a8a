"""Identification on synthetic data with a known θ: the bars of issue 11.

τ = W_full θ exactly along an analytic Fourier trajectory (q, q̇, q̈ exact), for UR5 and the
Panda's seven arm joints (fingers fixed), with viscous and Coulomb friction and offsets.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from armdyn.derive import derive, load
from armdyn.derive.pipeline import DeriveOptions
from armdyn.identify import consistent_estimate, ident_model, limits_of, ols, random_trajectory, wls
from armdyn.identify.consistent import is_physical, phi_of_theta, theta_of_phi
from helpers import example_robot_urdf

FRICTION = DeriveOptions(friction=("viscous", "coulomb"))


def _arm_urdf(name: str, tmp_path_factory) -> object:
    if name == "ur5":
        return example_robot_urdf("ur5_robot.urdf")
    text = example_robot_urdf("panda.urdf").read_text()
    text = re.sub(r'(<joint name="panda_finger_joint\d" type=)"prismatic"', r'\1"fixed"', text)
    path = tmp_path_factory.mktemp("panda_arm") / "panda_arm.urdf"
    path.write_text(text)
    return path


_cache: dict = {}


def _setup(name: str, tmp_path_factory, seed: int = 3):
    """(identification model, true θ_full, excitation, held-out trajectory)."""
    if name not in _cache:
        out = tmp_path_factory.mktemp(f"ident_{name}")
        im = ident_model(load(derive(_arm_urdf(name, tmp_path_factory), out=out, options=FRICTION)))
        rng = np.random.default_rng(seed)
        n, ns = im.nv, im.n_standard
        theta = im.theta_urdf.copy()
        theta[ns : ns + 2 * n] = np.tile([0.5, 0.8], n) * rng.uniform(0.5, 1.5, 2 * n)
        theta[ns + 2 * n :] = rng.uniform(-0.3, 0.3, n)
        lim = limits_of(im)
        train = random_trajectory(im, lim, harmonics=4, seed=seed)
        held = random_trajectory(im, lim, harmonics=4, seed=seed + 100)
        _cache[name] = (im, theta, train, held)
    return _cache[name]


def _data(im, theta, traj, T: float = 20.0, dt: float = 0.01):
    t = np.arange(0.0, T, dt)
    q, dq, ddq = traj.sample(t)
    W = im.stack(q, dq, ddq)
    return W, W @ theta


@pytest.mark.parametrize("name", ["ur5", pytest.param("panda", marks=pytest.mark.slow)])
def test_noise_free_base_parameters_recovered(name, tmp_path_factory):
    im, theta, train, _ = _setup(name, tmp_path_factory)
    W, tau = _data(im, theta, train)
    W_b, truth = W[:, list(im.columns)], im.K @ theta
    for est in (ols(W_b, tau, im.nv), wls(W_b, tau, im.nv)):
        scale = np.max(np.abs(truth))
        np.testing.assert_allclose(est.theta, truth, rtol=1e-6, atol=1e-6 * scale)
        big = np.abs(truth) > 1e-3 * scale
        assert np.max(np.abs(est.theta - truth)[big] / np.abs(truth[big])) <= 1e-6


@pytest.mark.parametrize("name", ["ur5", pytest.param("panda", marks=pytest.mark.slow)])
def test_one_percent_torque_noise_within_three_sigma(name, tmp_path_factory):
    im, theta, train, held = _setup(name, tmp_path_factory)
    rng = np.random.default_rng(11)
    W, tau = _data(im, theta, train)
    sigma = 0.01 * np.sqrt(np.mean(tau.reshape(-1, im.nv) ** 2, axis=0))  # 1 % RMS per joint
    noisy = tau + np.tile(sigma, len(tau) // im.nv) * rng.standard_normal(len(tau))
    W_b, truth = W[:, list(im.columns)], im.K @ theta
    est = wls(W_b, noisy, im.nv)
    inside = np.abs(est.theta - truth) <= 3 * est.std
    assert inside.mean() >= 0.95, np.flatnonzero(~inside)
    # held-out trajectory: RMS prediction error against the same-size noise
    W_h, tau_h = _data(im, theta, held, T=10.0)
    noise_h = np.tile(sigma, len(tau_h) // im.nv) * rng.standard_normal(len(tau_h))
    err = (tau_h + noise_h - W_h[:, list(im.columns)] @ est.theta).reshape(-1, im.nv)
    rms_err = np.sqrt(np.mean(err**2, axis=0))
    rms_noise = np.sqrt(np.mean(noise_h.reshape(-1, im.nv) ** 2, axis=0))
    assert np.all(rms_err <= 1.1 * rms_noise), rms_err / rms_noise


def test_log_cholesky_round_trip(rng):
    for _ in range(20):
        phi = rng.standard_normal(10)
        theta = theta_of_phi(phi)
        assert is_physical(theta)
        np.testing.assert_allclose(
            theta_of_phi(phi_of_theta(theta)), theta, rtol=0, atol=1e-9 * np.max(np.abs(theta))
        )


def test_consistent_estimate_fits_physical_data(tmp_path_factory):
    im, theta, train, _ = _setup("ur5", tmp_path_factory)
    W, tau = _data(im, theta, train)
    W_b, truth = W[:, list(im.columns)], im.K @ theta
    c = consistent_estimate(im, W_b, tau)
    assert all(is_physical(c.theta[10 * b : 10 * b + 10]) for b in range(im.nv))
    np.testing.assert_allclose(c.theta_base, truth, rtol=0, atol=1e-6 * np.max(np.abs(truth)))


@pytest.mark.slow  # ~85 s: the solver walks from an impossible prior (500 evaluations at most)
def test_impossible_link_ols_impossible_consistent_physical(tmp_path_factory, capsys):
    """Data from a UR5 whose forearm has Izz > Ixx + Iyy (no rigid body has it)."""
    text = example_robot_urdf("ur5_robot.urdf").read_text()
    bad = 'ixx="0.049443313556" ixy="0.0" ixz="0.0" iyy="0.049443313556" iyz="0.0" izz="0.004095"'
    assert bad in text
    text = text.replace(bad, bad.replace('izz="0.004095"', 'izz="0.2"'), 1)
    path = tmp_path_factory.mktemp("bad_ur5") / "ur5_bad.urdf"
    path.write_text(text)
    out = tmp_path_factory.mktemp("ident_bad")
    im = ident_model(
        load(
            derive(
                path,
                out=out,
                options=DeriveOptions(friction=("viscous", "coulomb"), inertia="warn"),
            )
        )
    )
    theta = im.theta_urdf
    forearm = im.model.joint_names.index("elbow_joint")
    assert not is_physical(theta[10 * forearm : 10 * forearm + 10])
    traj = random_trajectory(im, limits_of(im), harmonics=4, seed=5)
    W, tau = _data(im, theta, traj)
    W_b = W[:, list(im.columns)]
    est = ols(W_b, tau, im.nv)
    # OLS's standard parameters: the prior completed along K's null space (minimum norm)
    prior = im.theta_urdf.copy()
    prior[: im.n_standard] = 0.0
    std = prior + np.linalg.pinv(im.K) @ (est.theta - im.K @ prior)
    bodies = [std[10 * b : 10 * b + 10] for b in range(im.nv)]
    assert not all(is_physical(b) for b in bodies)
    c = consistent_estimate(im, W_b, tau)
    assert all(is_physical(c.theta[10 * b : 10 * b + 10]) for b in range(im.nv))
    # it still explains the torques better than 5 % of their RMS
    rms = np.sqrt(np.mean((W_b @ c.theta_base - tau) ** 2)) / np.sqrt(np.mean(tau**2))
    assert rms < 0.05, rms
