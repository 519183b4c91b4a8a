"""armdyn excite -> synthetic torques -> armdyn identify, end to end through armdyn.cli.main."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from armdyn.cli import main
from armdyn.derive.verify import run_checks
from armdyn.identify import ident_model, read_log
from armdyn.identify.consistent import is_physical
from armdyn.identify.excite import limits_of
from armdyn.identify.log import csv_text
from armdyn.identify.source import load_model
from helpers import example_robot_urdf

ARM3 = str(Path(__file__).resolve().parent.parent / "urdf" / "arm3.urdf")


def _excite(tmp_path, model: str, *extra: str) -> tuple:
    out = tmp_path / "excitation"
    assert (
        main(
            [
                "excite",
                model,
                "--out",
                str(out),
                "--harmonics",
                "3",
                "--iterations",
                "30",
                "--seed",
                "1",
                *extra,
            ]
        )
        == 0
    )
    return out, json.loads((out / "excitation.json").read_text())


def _truth(im, rng):
    n, ns = im.nv, im.n_standard
    theta = im.theta_urdf.copy()
    theta[ns : ns + 2 * n] = np.tile([0.5, 0.8], n) * rng.uniform(0.5, 1.5, 2 * n)
    theta[ns + 2 * n :] = rng.uniform(-0.3, 0.3, n)
    return theta


def _synthetic_log(path: Path, model: str, traj, seed: int = 0, noise: float = 0.01):
    """CSV ``path`` of the trajectory with τ = W_full θ_true + Gaussian noise of ``noise`` x
    the RMS torque per joint (θ_true the same for every call, the noise seeded by ``seed``)."""
    im = ident_model(load_model(model))
    theta = _truth(im, np.random.default_rng(0))
    rng = np.random.default_rng(100 + seed)
    log = read_log(traj, im.model.joint_names, torques=False)
    tau = (im.stack(log.q, log.dq, log.ddq) @ theta).reshape(-1, im.nv)
    sigma = noise * np.sqrt(np.mean(tau**2, axis=0))
    tau = tau + sigma * rng.standard_normal(tau.shape)
    path.write_text(csv_text(im.model.joint_names, log.t, q=log.q, dq=log.dq, ddq=log.ddq, tau=tau))
    return path, im, theta, sigma


def test_excite_is_deterministic_and_within_limits(tmp_path):
    a, doc = _excite(tmp_path / "a", ARM3, "--duration", "20")
    b, _ = _excite(tmp_path / "b", ARM3, "--duration", "20")
    for name in ("excitation.json", "trajectory.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes()
    im = ident_model(load_model(ARM3))
    lim = limits_of(im, 0.1)
    log = read_log(a / "trajectory.csv", im.model.joint_names, torques=False)
    assert len(log.t) == 2001 and log.t[-1] == pytest.approx(20.0, abs=1e-12)
    assert np.all(log.q <= lim.hi) and np.all(log.q >= lim.lo)
    assert np.all(np.abs(log.dq) <= lim.vel) and np.all(np.abs(log.ddq) <= lim.acc)
    joints = im.model.manifest.joints  # and the URDF's own limits, independently
    assert np.all(log.q <= [j.upper for j in joints])
    assert np.all(np.abs(log.dq) <= [j.velocity for j in joints])
    assert doc["cond"] < doc["cond_initial"] and doc["violation"] <= 0


def test_identify_end_to_end_arm3(tmp_path, capsys):
    exc, exc_doc = _excite(tmp_path, ARM3, "--duration", "30")
    log, im, theta, sigma = _synthetic_log(tmp_path / "log.csv", ARM3, exc / "trajectory.csv")
    held_exc = tmp_path / "held"  # a second trajectory, held out for torque prediction
    assert (
        main(
            [
                "excite",
                ARM3,
                "--out",
                str(held_exc),
                "--harmonics",
                "3",
                "--iterations",
                "5",
                "--seed",
                "7",
                "--duration",
                "20",
            ]
        )
        == 0
    )
    held, _, _, held_sigma = _synthetic_log(
        tmp_path / "held.csv", ARM3, held_exc / "trajectory.csv", seed=1
    )
    out = tmp_path / "ident"
    capsys.readouterr()
    assert (
        main(["identify", str(log), "--model", ARM3, "--out", str(out), "--validate", str(held)])
        == 0
    )
    doc = json.loads((out / "estimates.json").read_text())
    # one condition number, one definition: identify's on the log of excite's trajectory
    # (q, dq, ddq as written) is excite's, to rounding
    assert doc["cond_definition"] == exc_doc["cond_definition"]
    np.testing.assert_allclose(doc["cond"], exc_doc["cond"], rtol=1e-6, atol=0)
    assert f"cond(W_b) {doc['cond']:.4g};" in capsys.readouterr().out
    report_md = (out / "report.md").read_text()
    assert f"cond(W_b) {doc['cond']:.4g} ({doc['cond_definition']})" in report_md
    for j, name in enumerate(doc["joints"]):  # the report's noise column is the WLS one
        assert f" | {doc['noise_sigma'][j]:.4g} |" in next(
            line for line in report_md.splitlines() if line.startswith(f"| {name} |")
        )
    assert len(doc["warnings"]) == (0 if doc["consistent"]["converged"] else 1)
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [
            "estimates.json",
            "identified.urdf",
            "report.md",
            "residual.png",
            "torque.png",
            "validation.png",
        ]
    )
    truth = im.K @ theta
    est, std = np.array(doc["base"]["wls"]), np.array(doc["base"]["wls_std"])
    assert doc["base"]["names"] == list(im.base_names)
    assert np.mean(np.abs(est - truth) <= 3 * std) >= 0.95
    np.testing.assert_allclose(doc["noise_sigma"], sigma, rtol=0.1, atol=0)
    assert np.all(np.array(doc["residual_rms"]["wls"]) <= 1.1 * sigma)
    assert np.all(np.array(doc["validation"]["rms_wls"]) <= 1.1 * held_sigma)
    cons = np.array(doc["consistent"]["theta"])
    assert all(is_physical(cons[10 * b : 10 * b + 10]) for b in range(im.nv))
    report = run_checks(out / "identified.urdf")
    assert report.passed and doc["verify"]["passed"]
    # the identified URDF carries the consistent bodies: it loads back to the same θ
    back = ident_model(load_model(out / "identified.urdf"))
    np.testing.assert_allclose(
        back.theta_urdf[: im.n_standard], cons[: im.n_standard], rtol=1e-12, atol=1e-12
    )
    ns, n = im.n_standard, im.nv
    np.testing.assert_allclose(
        back.theta_urdf[ns : ns + 2 * n], cons[ns : ns + 2 * n], rtol=1e-12, atol=0
    )  # <dynamics damping friction>


def test_identify_says_when_the_consistent_estimate_did_not_converge(tmp_path, capsys, monkeypatch):
    import dataclasses

    import armdyn.identify.command as command

    real = command.consistent_estimate

    def capped(*args, **kwargs):  # what the solver's evaluation limit gives
        return dataclasses.replace(
            real(*args, **kwargs),
            success=False,
            message="The maximum number of function evaluations is exceeded.",
        )

    monkeypatch.setattr(command, "consistent_estimate", capped)
    exc, _ = _excite(tmp_path, ARM3, "--duration", "20")
    log, *_ = _synthetic_log(tmp_path / "log.csv", ARM3, exc / "trajectory.csv")
    capsys.readouterr()
    out = tmp_path / "ident"
    assert main(["identify", str(log), "--model", ARM3, "--out", str(out)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(
        "warning: the consistent estimate did not converge (The maximum number"
    ), err
    doc = json.loads((out / "estimates.json").read_text())
    assert doc["consistent"]["converged"] is False and doc["warnings"] == [err[0][9:]]


def test_identify_refuses_a_foreign_out_before_any_work(tmp_path, capsys):
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep")
    missing_log = tmp_path / "none.csv"  # never read: the refusal comes first
    assert main(["identify", str(missing_log), "--model", ARM3, "--out", str(foreign)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(foreign) in err
    assert [p.name for p in foreign.iterdir()] == ["notes.txt"]
    assert main(["excite", ARM3, "--out", str(foreign)]) == 2


def test_identify_bad_log_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,q_joint1\n0,1\n")
    assert main(["identify", str(bad), "--model", ARM3, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no column 'q_joint2'" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_identify_end_to_end_ur5_filtered(tmp_path):
    """UR5, q and τ only at 500 Hz with q noise: q̇, q̈ by filtering."""
    ur5 = str(example_robot_urdf("ur5_robot.urdf"))
    exc, _ = _excite(tmp_path, ur5, "--duration", "30", "--rate", "500")
    traj = exc / "trajectory.csv"
    log, im, theta, sigma = _synthetic_log(tmp_path / "log.csv", ur5, traj)
    data = read_log(log, im.model.joint_names)
    q = data.q + 1e-5 * np.random.default_rng(5).standard_normal(data.q.shape)
    log.write_text(csv_text(im.model.joint_names, data.t, q=q, tau=data.tau))
    out = tmp_path / "ident"
    assert main(["identify", str(log), "--model", ur5, "--out", str(out)]) == 0
    doc = json.loads((out / "estimates.json").read_text())
    assert doc["log"]["filtered"] and doc["verify"]["passed"]
    # measured 0.2-3.9x the torque noise: the estimated q-dot errs near velocity reversals,
    # where the smooth Coulomb column tanh(q-dot / 0.01) is steep (docs/identification.md)
    assert np.all(np.array(doc["residual_rms"]["wls"]) <= 5.0 * sigma)


def test_identify_with_armature_arm3(tmp_path):
    """--friction viscous,coulomb,armature: joint3's armature is estimated within 3σ; joint1's
    and joint2's enter inertial base parameters (tests/test_armature.py) and are named."""
    kinds = "viscous,coulomb,armature"
    exc, _ = _excite(tmp_path, ARM3, "--duration", "30")
    im = ident_model(load_model(ARM3, tuple(kinds.split(","))))
    n, names = im.nv, list(im.names)
    rng = np.random.default_rng(4)
    theta = im.theta_urdf.copy()
    for j, joint in enumerate(im.model.joint_names):
        for p, value in (("fv", 0.5), ("fc", 0.8), ("Ia", 0.2 + 0.1 * j)):
            theta[names.index(f"{joint}.{p}")] = value * rng.uniform(0.5, 1.5)
    data = read_log(exc / "trajectory.csv", im.model.joint_names, torques=False)
    tau = (im.stack(data.q, data.dq, data.ddq) @ theta).reshape(-1, n)
    sigma = 0.01 * np.sqrt(np.mean(tau**2, axis=0))
    tau = tau + sigma * rng.standard_normal(tau.shape)
    log = tmp_path / "log.csv"
    log.write_text(
        csv_text(im.model.joint_names, data.t, q=data.q, dq=data.dq, ddq=data.ddq, tau=tau)
    )
    out = tmp_path / "ident"
    assert (
        main(["identify", str(log), "--model", ARM3, "--out", str(out), "--friction", kinds]) == 0
    )
    doc = json.loads((out / "estimates.json").read_text())
    arm = doc["armature"]
    assert [arm[j]["separable"] for j in ("joint1", "joint2", "joint3")] == [False, False, True]
    truth = theta[names.index("joint3.Ia")]
    assert abs(arm["joint3"]["value"] - truth) <= 3 * arm["joint3"]["std"]
    assert arm["joint3"]["std"] < 0.05 * truth  # informative, not a wide σ that passes
    assert all(arm[j]["consistent"] >= 0 for j in arm) and doc["verify"]["passed"]
    urdf = (out / "identified.urdf").read_text()
    assert urdf.count("armature (reflected rotor inertia)") == n
    assert "## Armature" in (out / "report.md").read_text()


def test_excite_refuses_limits_it_cannot_meet(tmp_path, capsys):
    """Efforts of 1 N m: gravity alone exceeds them; one line, nothing written."""
    urdf = tmp_path / "weak.urdf"
    urdf.write_text(Path(ARM3).read_text().replace('effort="500"', 'effort="1"'))
    out = tmp_path / "exc"
    assert (
        main(["excite", str(urdf), "--out", str(out), "--harmonics", "2", "--iterations", "3"]) == 2
    )
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no excitation within its limits" in err
    assert str(urdf) in err and not out.exists()


def test_identify_unexciting_log_is_one_line(tmp_path, capsys):
    """Only joint1 moves: W_b is singular; one line, nothing written."""
    t = np.arange(0, 10, 0.01)
    q = np.column_stack([np.sin(t), np.full_like(t, 0.3), np.full_like(t, -0.2)])
    dq = np.column_stack([np.cos(t), np.zeros_like(t), np.zeros_like(t)])
    ddq = np.column_stack([-np.sin(t), np.zeros_like(t), np.zeros_like(t)])
    log = tmp_path / "still.csv"
    tau = np.random.default_rng(0).standard_normal(q.shape)
    log.write_text(csv_text(["joint1", "joint2", "joint3"], t, q=q, dq=dq, ddq=ddq, tau=tau))
    out = tmp_path / "o"
    assert main(["identify", str(log), "--model", ARM3, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "does not excite every base parameter" in err
    assert not out.exists()
