"""θ0 = identified θ versus θ0 = URDF for the adaptive laws and computed torque, arm3 with
the unknown 5 kg payload (docs/identification.md, "Identified θ and the adaptive laws")."""

from __future__ import annotations

import numpy as np
import pytest

from armdyn.identify.adaptive import compare_starts, identified_theta
from armdyn.sim.gamma import scaled_gamma
from armdyn.sim.plant import loaded_theta


@pytest.fixture(scope="module")
def comparison(arm3, paper_config):
    truth = loaded_theta(arm3, 5.0)
    theta_id = identified_theta(arm3, truth, seed=0)
    cfg = paper_config()
    gamma = scaled_gamma(arm3, cfg.traj, cfg.t_end, 1000.0)
    rows = compare_starts(
        arm3,
        truth,
        theta_id,
        lambda law, theta0: paper_config(controller=law, theta0=theta0, gamma=gamma),
    )
    return {r.law: r for r in rows}, theta_id, truth


def test_identified_theta_is_near_the_loaded_arm(comparison, arm3):
    _, theta_id, truth = comparison
    from armdyn.identify import ident_model

    im = ident_model(arm3)
    K = im.K[:, : arm3.n_params]  # the base parameters: what data can see (no offsets here)
    base_err = np.linalg.norm(K @ (theta_id - truth)) / np.linalg.norm(K @ truth)
    urdf_err = np.linalg.norm(K @ (arm3.theta - truth)) / np.linalg.norm(K @ truth)
    assert base_err < 0.005 < 0.2 < urdf_err  # measured 0.04 % and 34 %


def test_identified_start_tracks_better(comparison):
    """Measured (examples/identified_start.py): computed torque RMS 0.0151 -> 0.00047 rad,
    Spong's second-half RMS 7.3e-4 -> 1.0e-5, Slotine-Li peak 0.0256 -> 0.0109."""
    rows, _, _ = comparison
    ct, robust, sl = rows["computed-torque"], rows["robust"], rows["slotine-li"]
    assert ct.rms["identified"] < 0.1 * ct.rms["urdf"]
    assert robust.rms_tail["identified"] < 0.1 * robust.rms_tail["urdf"]
    assert sl.peak["identified"] < 0.7 * sl.peak["urdf"]
    for r in rows.values():  # and never worse
        assert r.rms["identified"] < r.rms["urdf"]
        assert r.theta_error["identified"] < 0.1 * r.theta_error["urdf"]
