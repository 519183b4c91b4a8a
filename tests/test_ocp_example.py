"""examples/ur5_min_effort.py, short: ipopt converges over the generated forward dynamics,
the optimal torques re-simulated with the C forward dynamics reproduce the optimizer's
states, and the URDF's limits hold at every knot."""

from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pytest

from armdyn.derive.loader import load
from armdyn.derive.pipeline import DeriveOptions, derive
from helpers import ROOT, example_robot_urdf

KNOTS, HORIZON = 20, 1.5  # s; h = 75 ms


@pytest.fixture(scope="module")
def example():
    spec = importlib.util.spec_from_file_location(
        "ur5_min_effort", ROOT / "examples" / "ur5_min_effort.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclass looks its module up there
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        del sys.modules[spec.name]


@pytest.fixture(scope="module")
def ur5(tmp_path_factory):
    return load(
        derive(
            example_robot_urdf("ur5_robot.urdf"),
            out=tmp_path_factory.mktemp("ocp"),
            options=DeriveOptions(derivatives=True),
        )
    )


def _rk4_numpy(model, q, dq, tau, h):
    """One RK4 step on the compiled NAME_forward_dynamics (independent of the example's)."""

    def f(x):
        return np.concatenate(
            [x[model.nv :], model.forward_dynamics(x[: model.nv], x[model.nv :], tau)]
        )

    x = np.concatenate([q, dq])
    k1 = f(x)
    k2 = f(x + h / 2 * k1)
    k3 = f(x + h / 2 * k2)
    k4 = f(x + h * k3)
    x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x[: model.nv], x[model.nv :]


def test_min_effort_motion_converges_and_the_dynamics_hold(example, ur5):
    lim = example.limits(ur5.manifest)
    sol = example.solve_min_effort(
        ur5.casadi("forward_dynamics"),
        ur5.theta,
        lim,
        example.Q_START,
        example.Q_GOAL,
        HORIZON,
        KNOTS,
    )
    assert sol.status == "Solve_Succeeded", sol.status
    assert sol.q.shape == sol.dq.shape == (KNOTS + 1, ur5.nv) and sol.tau.shape == (KNOTS, 6)
    # rest to rest, start and goal (equality constraints: ipopt's tolerance)
    np.testing.assert_allclose(sol.q[[0, -1]], [example.Q_START, example.Q_GOAL], rtol=0, atol=1e-8)
    np.testing.assert_allclose(sol.dq[[0, -1]], 0.0, rtol=0, atol=1e-8)
    # re-simulate the optimal torques from the start with the C forward dynamics: the
    # shooting constraints hold to ~1e-9 per interval, so over 20 intervals the states
    # agree to 1e-6 rad and 1e-6 rad/s (measured: 1.3e-9 rad, 5.5e-9 rad/s)
    h = HORIZON / KNOTS
    q, dq = example.Q_START.astype(float), np.zeros(ur5.nv)
    for k in range(KNOTS):
        q, dq = _rk4_numpy(ur5, q, dq, sol.tau[k], h)
        np.testing.assert_allclose(q, sol.q[k + 1], rtol=0, atol=1e-6, err_msg=f"q, knot {k}")
        np.testing.assert_allclose(dq, sol.dq[k + 1], rtol=0, atol=1e-6, err_msg=f"dq, knot {k}")
    # the URDF's limits at every knot; ipopt may relax bounds by 1e-8 relative
    slack = 1e-7
    assert np.all(sol.q >= lim["lower"] - slack) and np.all(sol.q <= lim["upper"] + slack)
    assert np.all(np.abs(sol.dq) <= lim["velocity"] * (1 + slack))
    assert np.all(np.abs(sol.tau) <= lim["effort"] * (1 + slack))
    # the velocity limit is active: the bounds shaped the motion, not only held by chance
    assert np.max(np.abs(sol.dq) / lim["velocity"]) > 0.99


def test_example_leaves_nothing_in_the_temporary_folder(example, tmp_path, monkeypatch, capsys):
    """It derives UR5 into a temporary folder of its own and removes it when done."""
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    example.main(["--knots", "6", "--horizon", "1.0"])
    assert "iterations" in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []
