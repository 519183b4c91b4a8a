"""The C loop equals the numpy loop; divergence stops; any generated NAME works."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil

import numpy as np
import pytest
from law_oracles import sliding_errors
from reference_loop import run_reference

from armdyn.derive.errors import OptionError
from armdyn.derive.loader import load
from armdyn.sim.fuzzy import FuzzyConfig
from armdyn.sim.simloop import run_c

FIELDS = ("q", "dq", "tau", "L", "rho_hat", "eps", "qd", "dqd")

CASES = {
    "fixed": {},
    "fuzzy": {"gain": "fuzzy", "fuzzy": FuzzyConfig(e_max=0.02, de_max=0.6)},
    "fuzzy-error-r": {"gain": "fuzzy", "fuzzy": FuzzyConfig(axes="error-r", e_max=0.02)},
    "fuzzy-max-mean": {"gain": "fuzzy", "fuzzy": FuzzyConfig(axes="max-mean", e_max=0.02)},
    "noise-limits-substeps": {
        "noise_q": 1e-4,
        "noise_dq": 1e-3,
        "seed": 7,
        "tau_max": np.array([200.0, 400.0, 150.0]),
        "substeps": 2,
    },
    "free": {"controller": "none", "q0": np.array([0.3, 0.5, -0.4])},
    "semi-implicit-euler": {"integrator": "semi-implicit-euler", "substeps": 3},
    "free-semi-implicit-euler": {
        "controller": "none",
        "integrator": "semi-implicit-euler",
        "q0": np.array([0.3, 0.5, -0.4]),
    },
}


def _same_logs(got, ref, rel: float = 1e-9) -> None:
    """Every logged field of two runs equal to ``rel`` of the reference field's scale."""
    for name in FIELDS:
        a, b = getattr(got, name), getattr(ref, name)
        scale = 1.0 + np.max(np.abs(b))
        np.testing.assert_allclose(a, b, rtol=0, atol=rel * scale, err_msg=name)


@pytest.mark.parametrize("case", sorted(CASES))
def test_c_loop_equals_numpy_loop(paper_config, case):
    options = {"q0": np.array([0.05, -0.05, 0.1]), **CASES[case]}
    cfg = paper_config(kind="sin", t_end=0.3, **options)
    got, ref = run_c(cfg), run_reference(cfg)
    assert got.status == ref.status == 0
    _same_logs(got, ref)


def test_divergence_stops_at_first_bad_sample(paper_config):
    cfg = paper_config(kind="cos", L=30.0, t_end=3.0)
    got = run_c(cfg)
    assert got.status == 1
    assert 0.1 < got.t[-1] < 3.0
    assert np.all(np.isfinite(got.q)) and np.all(np.isfinite(got.tau))
    assert np.max(np.abs(got.q[-1])) > cfg.q_limit or np.max(np.abs(got.dq[-1])) > cfg.dq_limit


def test_loop_works_for_another_generated_name(tmp_path, arm3, paper_config):
    """The loop takes its dynamics by function pointer: a model named 'robotx' runs too."""
    src = arm3.folder
    dst = tmp_path / "robotx"
    dst.mkdir()
    for f in ("arm3.c", "arm3.h"):
        text = (src / f).read_text(encoding="utf-8").replace("arm3", "robotx")
        (dst / f.replace("arm3", "robotx")).write_text(text.replace("ARM3", "ROBOTX"))
    shutil.copy(src / "source.urdf", dst / "source.urdf")  # the laws are generated from it
    manifest = json.loads((src / "manifest.json").read_text(encoding="utf-8"))
    manifest = json.loads(json.dumps(manifest).replace("arm3", "robotx"))
    manifest["armdyn_output"]["files"] = {  # load checks the files it compiles
        f: hashlib.sha256((dst / f).read_bytes()).hexdigest()
        for f in ("robotx.c", "robotx.h", "source.urdf")
    }
    (dst / "manifest.json").write_text(json.dumps(manifest))
    other = load(dst)
    assert other.manifest.c_api["regressor"] == "robotx_regressor"
    cfg = paper_config(t_end=0.5)
    a = run_c(cfg)
    b = run_c(dataclasses.replace(cfg, model=other))
    for name in FIELDS:
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0, atol=0)
    shutil.rmtree(dst)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("theta_true", np.zeros(5)),
        ("theta0", np.zeros(50)),
        ("q0", np.zeros(2)),
        ("dq0", np.zeros(4)),
        ("Kd", np.full(2, 30.0)),
        ("Lam", np.full(4, 30.0)),
        ("tau_max", np.full(2, 100.0)),
    ],
)
def test_run_c_checks_array_sizes(paper_config, field, value):
    """A wrong-size array is one clear OptionError, never a read past its end in C."""
    cfg = paper_config(t_end=0.01, **{field: value})
    with pytest.raises(OptionError) as info:
        run_c(cfg)
    assert "\n" not in str(info.value) and field in str(info.value)


def test_run_c_checks_trajectory_size(paper_config):
    from armdyn.sim.trajectory import Sinusoids

    with pytest.raises(OptionError, match="traj"):
        run_c(paper_config(t_end=0.01, traj=Sinusoids.paper("sin", 0.5, 2)))


def test_non_positive_definite_mass_matrix_is_status_3_in_both_loops(paper_config, arm3):
    """theta = -theta0: M = -M0 is invertible but not positive definite."""
    cfg = paper_config(t_end=0.05, controller="none", theta_true=-arm3.theta)
    got, ref = run_c(cfg), run_reference(cfg)
    assert got.status == ref.status == 3
    assert len(got.t) == len(ref.t) == 1


def test_reference_by_rotation_equals_sin_over_long_runs(paper_config):
    """The C loop's q_d, dq_d (rotation by w dt, re-anchored every 512 periods) equal
    c + A sin(w t + phi) and A w cos(w t + phi) computed afresh at every sample."""
    cfg = paper_config(kind="sin", controller="none", t_end=40.0, q_limit=1e9, dq_limit=1e9)
    got = run_c(cfg)
    qd, dqd, _ = cfg.traj.sample(got.t)
    assert len(got.t) == 40_001
    np.testing.assert_allclose(got.qd, qd, rtol=0, atol=1e-13)
    np.testing.assert_allclose(got.dqd, dqd, rtol=0, atol=1e-13)


def test_integrators_converge_at_their_order(paper_config):
    """Against RK4 with 20 substeps: RK4 (one substep) is within 1e-9 rad; semi-implicit
    Euler is first order (4 substeps cut its error about 4x) and within 1e-3 rad here."""
    cfg = paper_config(kind="sin", t_end=2.0)
    ref = run_c(dataclasses.replace(cfg, substeps=20)).q

    def err(integrator, substeps):
        q = run_c(dataclasses.replace(cfg, integrator=integrator, substeps=substeps)).q
        return float(np.max(np.abs(q - ref)))

    assert err("rk4", 1) < 1e-9
    e1, e4 = err("semi-implicit-euler", 1), err("semi-implicit-euler", 4)
    assert e1 < 1e-3
    assert 3.0 < e1 / e4 < 5.0


@pytest.mark.parametrize("runner", [run_c, run_reference], ids=["c", "numpy"])
def test_unknown_integrator_is_one_line(paper_config, runner):
    with pytest.raises(OptionError, match="integrator") as info:
        runner(paper_config(t_end=0.01, integrator="rk45"))
    assert "\n" not in str(info.value)


def test_layer_guard_is_the_same_in_both_loops_and_floors_eps(paper_config):
    """With the layer guard, eps used at a sample is max(the Eq. 10 state, rho_hat^2
    trace(Y^T M0^-1 Y) / room), recomputed here from the logs by a dense solve (the loops
    use a Cholesky factor); it binds on part of this run, and C equals numpy."""
    cfg = paper_config(
        kind="sin", t_end=0.3, rho0=10.0, layer_room=8000.0, q0=np.array([0.05, -0.05, 0.1])
    )
    got, ref = run_c(cfg), run_reference(cfg)
    assert got.status == ref.status == 0
    _same_logs(got, ref)
    t = np.arange(got.q.shape[0]) * cfg.dt
    state = np.maximum(cfg.eps0 * np.exp(-cfg.eps_k * t), cfg.eps_min)
    floor = np.empty_like(state)
    for k in range(len(t)):
        s = sliding_errors(cfg.traj, cfg.vec("Lam"), t[k], got.q[k], got.dq[k])
        Y = cfg.model.regressor(got.q[k], got.dq[k], s["v"], s["a"])
        M0 = cfg.model.mass_matrix(got.q[k], cfg.theta0)
        floor[k] = got.rho_hat[k] ** 2 * np.trace(Y.T @ np.linalg.solve(M0, Y)) / 8000.0
    np.testing.assert_allclose(got.eps, np.maximum(state, floor), rtol=1e-9, atol=0)
    binds = floor > state
    assert 0.05 < binds.mean() < 0.95  # a test of both branches


def test_layer_guard_off_is_the_plain_law(paper_config):
    """layer_room = 0 (the default) leaves Spong's law as it was, bit for bit."""
    cfg = paper_config(kind="sin", t_end=0.2, rho0=10.0)
    a, b = run_c(cfg), run_c(dataclasses.replace(cfg, layer_room=0.0))
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    t = np.arange(a.q.shape[0]) * cfg.dt
    np.testing.assert_allclose(
        a.eps, np.maximum(cfg.eps0 * np.exp(-cfg.eps_k * t), cfg.eps_min), rtol=1e-12, atol=0
    )


def test_a_folder_without_forward_dynamics_is_one_clear_error(tmp_path, paper_config, arm3):
    """A folder derived before NAME_forward_dynamics existed: the loop needs it for its
    plant, so run_c names the folder and the command that re-derives it."""
    from armdyn.derive.errors import GeneratedCodeError

    dst = tmp_path / "arm3"
    shutil.copytree(arm3.folder, dst)
    manifest = json.loads((dst / "manifest.json").read_text(encoding="utf-8"))
    del manifest["c_api"]["forward_dynamics"]
    (dst / "manifest.json").write_text(json.dumps(manifest), encoding="utf-8")
    cfg = dataclasses.replace(paper_config(t_end=0.01), model=load(dst))
    with pytest.raises(GeneratedCodeError, match="forward_dynamics.*armdyn derive") as info:
        run_c(cfg)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("law", ["fixed", "fuzzy", "slotine-li", "pd-gravity", "computed-torque"])
def test_full_and_inertia_weighted_kd_is_the_same_in_both_loops(paper_config, arm3, law, rng):
    """K_D = Kd (a full symmetric matrix) + kd_mass M0(q): C's row sums and its M0(qm),
    shared with the layer guard, against numpy's K_D @ r with its own mass matrix. Computed
    torque ignores K_D: its run must not change at all."""
    A = rng.standard_normal((3, 3))
    Kd = 10.0 * (A @ A.T) + 30.0 * np.eye(3)
    law_kw = {
        "fixed": {},
        "fuzzy": {"gain": "fuzzy", "fuzzy": FuzzyConfig(e_max=0.02, de_max=0.6)},
        "slotine-li": {"controller": "slotine-li", "gamma": 1e-3},
        "pd-gravity": {"controller": "pd-gravity"},
        "computed-torque": {"controller": "computed-torque"},
    }[law]
    base = dict(kind="sin", t_end=0.3, q0=np.array([0.05, -0.05, 0.1]), **law_kw)
    if law in ("fixed", "fuzzy"):
        base.update(rho0=10.0, layer_room=8000.0)  # the guard's M0(qm) comes from K_D's
    cfg = paper_config(Kd=Kd, kd_mass=20.0, **base)
    got, ref = run_c(cfg), run_reference(cfg)
    assert got.status == ref.status == 0
    _same_logs(got, ref)
    plain = run_c(paper_config(**base))  # the paper's diagonal K_D = 30, no kd_mass
    moved = np.max(np.abs(plain.q - got.q))
    if law == "computed-torque":
        assert moved == 0.0
    else:
        assert moved > 1e-6, law  # the gains reached the law
