"""``armdyn identify`` and ``armdyn excite``: the whole runs and their output folders.

Both write all-or-nothing folders (``armdyn.atomic_write.write_folder``) whose signed marker
lists the other files: ``estimates.json`` (kind ``identification``) and
``excitation.json`` (kind ``excitation``). A foreign ``--out`` is refused before any work.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic_write import write_folder
from ..derive.arrays import FloatArray
from ..derive.verify_report import VerifyReport
from ..outputs import MARKER_KEY, ensure_replaceable, output_marker
from .consistent import ConsistentEstimate, consistent_estimate
from .errors import LogError, ModelError
from .estimate import Estimate
from .excite import cond_wb, limits_of, optimize
from .filtering import DEFAULT_CUTOFF_HZ
from .log import Samples, csv_text, read_log, samples
from .normal import (
    cond_normal,
    embed,
    normal_equations,
    ols_normal,
    predict,
    weighted_factor,
    wls_normal,
)
from .regression import COND_DEFINITION, IdentModel, armature_estimates, ident_model
from .source import DEFAULT_FRICTION, load_model
from .urdf_out import body_of, identified_urdf

ESTIMATES = "estimates.json"
EXCITATION = "excitation.json"


def identify(
    log: str | Path,
    model: str | Path,
    out: str | Path,
    *,
    friction: tuple[str, ...] = DEFAULT_FRICTION,
    cutoff_hz: float = DEFAULT_CUTOFF_HZ,
    validate: str | Path | None = None,
    inertia: str = "strict",
    force: bool = False,
) -> tuple[Path, dict[str, Any]]:
    """Identify ``model``'s parameters from ``log`` and write ``out``.

    Writes ``estimates.json`` (OLS/WLS base parameters with σ, friction and offsets among
    them, each joint's armature with its WLS σ when the model has armature columns,
    residuals, cond(W_b), the consistent standard parameters and bodies, the verify
    result), ``identified.urdf``, ``report.md``, ``torque.png``, ``residual.png`` and, with
    ``validate`` (a held-out log), ``validation.png``.

    Returns:
        (out, the estimates document).

    Raises:
        OutputInTheWayError: ``out`` may not be replaced (checked first).
        LogError, GeneratedCodeError, URDFError: bad log or model.
    """
    from ..derive.verify import run_checks
    from . import report

    ensure_replaceable(out, ESTIMATES, force=force)
    cm = load_model(model, friction, inertia)
    im = ident_model(cm)
    n, joints = im.nv, list(cm.joint_names)
    s = samples(read_log(log, joints), cutoff_hz)
    r = len(im.columns)
    if len(s.t) * n < 2 * r:
        raise LogError(
            log, f"has {len(s.t)} usable samples for {r} base parameters", "log a longer motion"
        )
    ne = normal_equations(im, s.q, s.dq, s.ddq, s.tau)  # W_b is never held whole
    try:
        first, second = ols_normal(ne), wls_normal(ne)
        factor = weighted_factor(ne, 1.0 / second.sigma)
    except np.linalg.LinAlgError as err:
        raise LogError(
            log,
            "does not excite every base parameter (W_b is singular)",
            "log a richer motion, e.g. from `armdyn excite`",
        ) from err
    with np.errstate(over="ignore", invalid="ignore"):  # the solver's rejected trial steps
        cons = consistent_estimate(im, factor=factor)
    urdf = identified_urdf(im, cons.theta)
    with tempfile.TemporaryDirectory(prefix="armdyn-identify-") as tmp:
        path = Path(tmp) / "identified.urdf"
        path.write_bytes(urdf)
        checked = run_checks(path)
    pred = {
        "WLS": predict(im, s.q, s.dq, s.ddq, embed(im, second.theta)),
        "consistent": predict(im, s.q, s.dq, s.ddq, cons.theta),
    }
    doc = _estimates_doc(im, s, log, first, second, cons, pred, checked, cond_normal(ne))
    files: dict[str, str | bytes] = {
        "identified.urdf": urdf,
        "torque.png": report.torque_figure(
            s.t, s.tau, pred, joints, "identification log: measured and predicted"
        ),
        "residual.png": report.residual_figure(s.tau - pred["WLS"], joints),
    }
    if validate is not None:
        v = samples(read_log(validate, joints), cutoff_hz)
        vpred = {
            "WLS": predict(im, v.q, v.dq, v.ddq, embed(im, second.theta)),
            "consistent": predict(im, v.q, v.dq, v.ddq, cons.theta),
        }
        doc["validation"] = {
            "path": str(validate),
            "samples": len(v.t),
            **{
                f"rms_{k.lower()}": np.sqrt(np.mean((v.tau - p) ** 2, axis=0)).tolist()
                for k, p in vpred.items()
            },
        }
        files["validation.png"] = report.torque_figure(
            v.t, v.tau, vpred, joints, "held-out log: measured and predicted"
        )
    files["report.md"] = report.report_md(doc, [f for f in files if f.endswith(".png")])
    files[ESTIMATES] = (
        json.dumps({MARKER_KEY: output_marker("identification", files), **doc}, indent=2) + "\n"
    )
    return write_folder(out, files, marker=ESTIMATES, force=force), doc


def _estimates_doc(
    im: IdentModel,
    s: Samples,
    log: str | Path,
    first: Estimate,
    second: Estimate,
    cons: ConsistentEstimate,
    pred: dict[str, FloatArray],
    checked: VerifyReport,
    cond: float,
) -> dict[str, Any]:
    joints = list(im.model.joint_names)
    bodies: dict[str, dict[str, Any]] = {}
    for b, j in enumerate(im.model.manifest.joints):
        m, c, ic = body_of(cons.theta[10 * b : 10 * b + 10])
        bodies[j.link] = {
            "mass": m,
            "com": c.tolist(),
            "inertia": [ic[0, 0], ic[0, 1], ic[0, 2], ic[1, 1], ic[1, 2], ic[2, 2]],
        }
    rms = {k.lower(): np.sqrt(np.mean((s.tau - p) ** 2, axis=0)).tolist() for k, p in pred.items()}
    return {
        "model": {
            "name": im.model.manifest.name,
            "folder": str(im.model.folder),
            "friction": list(im.model.manifest.friction.kinds)
            if im.model.manifest.friction
            else [],
        },
        "log": {
            "path": str(log),
            "samples": len(s.t),
            "filtered": s.filtered,
            "cutoff_hz": s.cutoff_hz,
            "trimmed": s.trimmed,
        },
        "joints": joints,
        "base": {
            "names": list(im.base_names),
            "ols": first.theta.tolist(),
            "ols_std": first.std.tolist(),
            "wls": second.theta.tolist(),
            "wls_std": second.std.tolist(),
            "consistent": cons.theta_base.tolist(),
        },
        "cond": cond,
        "cond_definition": COND_DEFINITION,
        "residual_rms": {"ols": first.residual_rms.tolist(), **rms},
        "noise_sigma": second.noise.tolist(),
        "wls_weights_sigma": second.sigma.tolist(),
        "consistent": {
            "names": list(im.names),
            "theta": cons.theta.tolist(),
            "success": cons.success,
            "converged": cons.success,
            "message": cons.message,
            "cost": cons.cost,
            "nfev": cons.nfev,
            "bodies": bodies,
        },
        "warnings": []
        if cons.success
        else [
            f"the consistent estimate did not converge ({cons.message}, {cons.nfev} "
            "evaluations): identified.urdf holds where the solver stopped; compare its "
            "residuals with WLS's in report.md"
        ],
        "friction": {
            j: {
                p: cons.theta[list(im.names).index(f"{j}.{p}")]
                for p in ("fv", "fc", "offset")
                if f"{j}.{p}" in im.names
            }
            for j in joints
        },
        "armature": armature_estimates(im, second, cons.theta),
        "verify": {
            "passed": checked.passed,
            "failed": [c.id for c in checked.checks if not c.passed],
        },
        "units": "SI: kg, m, kg m^2, N m (N) per rad/s (m/s); base parameters are "
        "combinations K theta_full of names consistent.names",
    }


def excite(
    model: str | Path,
    out: str | Path,
    *,
    harmonics: int = 5,
    base_hz: float = 0.1,
    duration: float | None = None,
    rate_hz: float = 100.0,
    seed: int = 0,
    margin: float = 0.1,
    maxiter: int = 100,
    starts: int = 1,
    friction: tuple[str, ...] = DEFAULT_FRICTION,
    force: bool = False,
) -> tuple[Path, dict[str, Any]]:
    """Optimize an excitation trajectory for ``model`` and write ``out``.

    Writes ``excitation.json`` (coefficients, limits with margins (effort limits on the
    nominal torques), cond(W_b) achieved and of the random start, of every start with
    ``starts`` > 1) and ``trajectory.csv`` (t, q_, dq_, ddq_ columns at ``rate_hz``
    over ``duration`` s, default one period; the log format of ``armdyn identify`` once a
    user adds measured ``tau_<joint>`` columns).

    Raises:
        OutputInTheWayError: ``out`` may not be replaced (checked first).
        OptionError: a bad harmonics, frequency, duration, rate, margin or starts.
        ModelError: no trajectory respects every limit (nothing is written).
    """
    from ..derive.errors import OptionError

    ensure_replaceable(out, EXCITATION, force=force)
    for flag, value in (("--base-frequency", base_hz), ("--rate", rate_hz)):
        if not value > 0:
            raise OptionError(flag, value, "give a positive frequency in Hz")
    duration = 1.0 / base_hz if duration is None else duration
    if not duration > 0:
        raise OptionError("--duration", duration, "give a positive duration in seconds")
    cm = load_model(model, friction)
    im = ident_model(cm, seed=seed)
    limits = limits_of(im, margin)
    t = np.arange(int(round(duration * rate_hz)) + 1) / rate_hz
    ex = optimize(
        im, limits, base_hz, harmonics, seed=seed, sample_t=t, maxiter=maxiter, starts=starts
    )
    if ex.violation > 0:  # e.g. gravity alone exceeds an effort limit: nothing is written
        raise ModelError(
            model,
            f"has no excitation within its limits (the best exceeds one by {ex.violation:.3g})",
            "check the URDF's effort and velocity limits, or lower --margin",
        )
    q, dq, ddq = ex.trajectory.sample(t)
    cond = cond_wb(im, ex.trajectory, t)  # at the samples written: what identify will see
    joints = list(cm.joint_names)
    doc = {
        "model": {"name": cm.manifest.name, "folder": str(cm.folder)},
        "joints": joints,
        "seed": seed,
        "duration": duration,
        "rate_hz": rate_hz,
        "margin": margin,
        "trajectory": ex.trajectory.to_dict(),
        "cond": cond,
        "cond_definition": COND_DEFINITION,
        "cond_grid": ex.cond,
        "cond_initial": ex.cond_initial,
        "cond_starts": list(ex.cond_starts),
        "cond_results": list(ex.cond_results),
        "criterion": "minimize log cond(W_b) on a grid of one period (cond_grid; "
        "cond_initial, cond_starts, cond_results on the same grid)",
        "limits": {
            "lower": limits.lo.tolist(),
            "upper": limits.hi.tolist(),
            "velocity": limits.vel.tolist(),
            "acceleration": limits.acc.tolist(),
            "effort": None
            if limits.effort is None
            else [x if np.isfinite(x) else None for x in limits.effort],
        },
        "effort_torques": "nominal: the model's own (URDF) parameters",
        "violation": ex.violation,
        "optimizer": {"success": ex.success, "message": ex.message},
    }
    files: dict[str, str | bytes] = {"trajectory.csv": csv_text(joints, t, q=q, dq=dq, ddq=ddq)}
    files[EXCITATION] = (
        json.dumps({MARKER_KEY: output_marker("excitation", files), **doc}, indent=2) + "\n"
    )
    return write_folder(out, files, marker=EXCITATION, force=force), doc
