"""A scenario's robot-dependent settings, derived from the model unless the file gives them.

:func:`design` turns the settings shared by a scenario's runs (reference, initial state,
gains) into arrays and checks the sampled loop before anything runs; :func:`loaded`
adds what depends on the payload (true θ, the bound ρ, ρ̂(0), the layer floor, the effort
check). Every value used is recorded (``record``), JSON-ready, for metrics.json and the
printed summary. The math is in :mod:`sim.tuning` and :mod:`sim.payload`.

The settings are a :class:`sim.scenario_settings.ScenarioSettings`, or the JSON object of a
scenario (then parsed here, with the same checks).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import scipy.linalg

from ..derive.loader import CompiledModel
from .config import EPS_MIN
from .errors import ScenarioError
from .gamma import derived_gamma
from .parse_settings import parse_payload, parse_settings
from .payload import (
    TIP,
    add_to_body,
    link_placements,
    payload_block,
    prior_uncertainty,
    robot_mass,
    tip_link,
    tool_body,
)
from .scenario_settings import PerJoint, ScenarioSettings
from .trajectory import Sinusoids
from .tuning import (
    MARGIN,
    TWO_PI,
    JointRoom,
    LoopGains,
    SampledLoop,
    bandwidth_gains,
    layer_gain_limit,
    nominal_torque_peak,
    reference_from_limits,
    sampled_loop,
)

HEADROOM = 1.5
"""A derived bandwidth uses 1/HEADROOM of the sampled limit's bandwidth (with its margin)."""
BANDWIDTH_MAX_HZ = 250.0
"""A derived bandwidth is at most this, Hz: beyond it a real arm's structural modes and
sensor noise, not the sampled loop, set the limit."""
BANDWIDTH_OVER_REFERENCE = 10.0
"""The loop's bandwidth must be at least this many times the reference's fastest frequency."""
BANDWIDTH_MIN_HZ = 1.0
"""...and at least this, Hz (a reference at rest still needs a loop that holds it)."""
DT_FLOOR = 1e-6
"""No advice names a control period below this, s."""

Settings = ScenarioSettings | Mapping[str, Any]
"""Typed settings, or a scenario's JSON object."""


def _typed(path: object, s: Settings) -> ScenarioSettings:
    return s if isinstance(s, ScenarioSettings) else parse_settings(path, s)


def _vec(value: PerJoint, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()


def _list(x: np.ndarray | tuple[float, ...]) -> list[float]:
    return [float(v) for v in np.asarray(x).ravel()]


@dataclass(frozen=True)
class Design:
    """The settings a scenario's runs share.

    Attributes:
        traj: the reference.
        q0, dq0: (n,) initial state, rad and rad/s.
        gains: K_D(q) and Λ (:class:`sim.tuning.LoopGains`).
        loop: the sampled-stability check of (Kd, Lam) at dt.
        gamma_max: the boundary layer's largest sampled-stable gain, or None if not needed.
        record: what was derived, JSON-ready.

    """

    traj: Sinusoids
    q0: np.ndarray
    dq0: np.ndarray
    gains: LoopGains
    loop: SampledLoop
    gamma_max: float | None
    record: dict[str, Any] = field(default_factory=dict)


def reference(path: object, s: Settings, model: CompiledModel) -> tuple[Sinusoids, dict]:
    """The reference of settings ``s``: given amplitudes, or from the joint limits."""
    n, tr = model.nv, _typed(path, s).trajectory
    if tr.fraction is None:
        base = Sinusoids.paper(tr.kind, 1.0, n, tr.omega)
        # parse_settings: without fraction, an amplitude and a numeric offset are given
        traj = Sinusoids(
            _vec(cast(PerJoint, tr.offset), n),
            _vec(cast(PerJoint, tr.amplitude), n),
            base.w,
            base.phi,
        )
        return traj, {"source": "given"}
    joints = [JointRoom.from_manifest(j) for j in model.manifest.joints]
    names = [j.name for j in joints]
    for i, name in enumerate(tr.hold):
        if name not in names:
            raise ScenarioError(
                path,
                f"trajectory.hold[{i}]",
                f"{name!r} is no joint of the model; its joints are {', '.join(names)}",
            )
    c = None if tr.offset == "middle" else _vec(tr.offset, n)
    if c is not None:
        for i, (j, ci) in enumerate(zip(joints, c, strict=True)):
            if j.lower is not None and j.upper is not None and not j.lower <= ci <= j.upper:
                raise ScenarioError(
                    path,
                    "trajectory.offset",
                    f"joint {j.name!r} (entry {i}) "
                    f"at {ci:g} is outside its range [{j.lower:g}, "
                    f"{j.upper:g}]; give an offset inside it or 'middle'",
                )
    traj = reference_from_limits(
        joints, tr.kind, tr.fraction, tr.omega, tr.velocity_fraction, c, tr.hold
    )
    return traj, {
        "source": "joint limits",
        "fraction": tr.fraction,
        "velocity_fraction": tr.velocity_fraction,
        "omega": float(traj.w[0]),
        "offset": _list(traj.c),
        "amplitude": _list(traj.A),
        "hold": list(tr.hold),
    }


def initial_state(s: ScenarioSettings, traj: Sinusoids, n: int) -> tuple[np.ndarray, np.ndarray]:
    """q0, dq0 of ``initial``: on-trajectory (at rest at q_d(0)), matched (q_d(0), q̇_d(0)),
    rest-at-zero, or given."""
    init = s.initial
    qd, dqd, _ = traj(0.0)
    if init == "on-trajectory":
        return qd, np.zeros(n)
    if init == "matched":
        return qd, dqd
    if init == "rest-at-zero":
        return np.zeros(n), np.zeros(n)
    return _vec(init.q, n), _vec(init.dq, n)


def design(path: object, s: Settings, model: CompiledModel) -> Design:
    """The shared settings of scenario settings ``s`` on ``model``, checked.

    Raises:
        ScenarioError: a joint name or offset does not fit the model, or the sampled loop
            is not stable with the margin at ``dt`` (the message names the bandwidth or the
            gain factor and the dt that would pass).
    """
    s = _typed(path, s)
    n, dt = model.nv, s.dt
    traj, rec_traj = reference(path, s, model)
    q0, dq0 = initial_state(s, traj, n)
    gains: dict[str, Any]
    warnings: list[str] = []
    if s.bandwidth_hz is not None:
        g, gains, loop = _bandwidth(path, s, model, traj, q0, warnings)
        derived = ["Kd", "Lambda"]
    else:
        # parse_settings: without bandwidth_hz, both Kd and Lambda are given
        g = LoopGains(_vec(cast(PerJoint, s.Kd), n), _vec(cast(PerJoint, s.Lambda), n))
        gains = {"source": "given"}
        derived = []
        loop = sampled_loop(model, g, dt, traj, s.t_end, q0)
        if not loop.ok:
            raise _unstable(path, s, loop)
    if rec_traj["source"] != "given":
        derived.append("trajectory")
    gains.update({"Kd": _nested(g.Kd), "kd_mass": g.kd_mass, "Lambda": _list(g.Lam)})
    gamma = None
    if s.eps_min == "derived":
        gamma = layer_gain_limit(model, g, dt, traj, s.t_end)
    record = {
        "robot": model.manifest.robot_name,
        "nv": n,
        "n_params": model.n_params,
        "gains": gains,
        "sampled_loop": loop.as_dict(),
        "trajectory": rec_traj,
        "initial": {"q": _list(q0), "dq": _list(dq0)},
        "derived": derived,
        "warnings": warnings,
    }
    return Design(traj, q0, dq0, g, loop, gamma, record)


def _bandwidth(
    path: object,
    s: ScenarioSettings,
    model: CompiledModel,
    traj: Sinusoids,
    q0: np.ndarray,
    warnings: list[str],
) -> tuple[LoopGains, dict[str, Any], SampledLoop]:
    """Gains from ``bandwidth_hz`` (a number, capped at the sampled limit, or ``derived``),
    the record of how, and their sampled-loop check.

    The check's scale s* is exactly inversely proportional to the bandwidth (K_D and Λ both
    grow as ω_b, and A_d depends on dt P and dt² Q only), so one check at 1 Hz gives the
    limit f_lim = s*(1 Hz) / MARGIN. ``derived`` takes f_lim / HEADROOM (a third of the sampled
    room left for what the nominal check leaves out: the robust term, the payload, the
    adaptation), at most :data:`BANDWIDTH_MAX_HZ`; a number above f_lim is capped there.
    Either is refused when below :data:`BANDWIDTH_OVER_REFERENCE` times the reference's
    fastest frequency (the loop could not follow it).
    """
    M0 = model.mass_matrix(q0)
    probe = sampled_loop(model, bandwidth_gains(M0, 1.0, s.kd_form), s.dt, traj, s.t_end, q0)
    f_lim = probe.scale / probe.margin
    asked = s.bandwidth_hz
    if asked == "derived":
        f = min(f_lim / HEADROOM, BANDWIDTH_MAX_HZ)
    else:
        f = min(float(cast(float, asked)), f_lim * (1.0 - 1e-9))
        if f < float(cast(float, asked)):
            warnings.append(
                f"bandwidth_hz {asked:g} is beyond the sampled loop's limit at dt = "
                f"{s.dt:g} s; capped at {f:.3g} Hz (shorten dt to raise it)"
            )
    w_ref = float(np.max(traj.w[traj.A != 0.0], initial=0.0))
    f_min = max(BANDWIDTH_OVER_REFERENCE * w_ref / TWO_PI, BANDWIDTH_MIN_HZ)
    if f < f_min:
        raise _too_slow(path, s, model, traj, probe, f_lim, f_min)
    g = bandwidth_gains(M0, f, s.kd_form)
    loop = sampled_loop(model, g, s.dt, traj, s.t_end, q0)
    gains = {
        "source": "bandwidth_hz",
        "bandwidth_hz": f,
        "asked": asked,
        "limit_hz": f_lim,
        "kd_form": s.kd_form,
    }
    return g, gains, loop


def _too_slow(
    path: object,
    s: ScenarioSettings,
    model: CompiledModel,
    traj: Sinusoids,
    probe: SampledLoop,
    f_lim: float,
    f_min: float,
) -> ScenarioError:
    """No bandwidth within the rules is sampled-stable at dt: the joint that dominates the
    fastest mode, the limit, and a dt (or a slower reference) that works."""
    t = probe.t_worst
    q = traj(t)[0] if t >= 0 else initial_state(s, traj, model.nv)[0]
    q0 = initial_state(s, traj, model.nv)[0]
    M = model.mass_matrix(q)
    K = bandwidth_gains(model.mass_matrix(q0), 1.0, s.kd_form).K(M)
    kappa, vecs = scipy.linalg.eigh(K, M)
    mode = np.abs(vecs[:, -1]) * np.sqrt(np.diag(M))
    joint = model.manifest.joints[int(np.argmax(mode))].name
    who = (
        "every joint alike (K_D = w_b M0(q) puts all modes at the bandwidth)"
        if kappa[-1] <= 1.01 * kappa[0]
        else f"the fastest mode, mostly joint {joint!r},"
    )
    share = 1.0 / HEADROOM if s.bandwidth_hz == "derived" else 1.0
    dt_ok = s.dt * share * f_lim / f_min
    w_ok = share * f_lim * TWO_PI / BANDWIDTH_OVER_REFERENCE
    fix = (
        f"shorten dt to {dt_ok:.3g} s"
        if dt_ok >= DT_FLOOR
        else f"slow the reference (trajectory.omega) to {w_ok:.3g} rad/s"
    )
    return ScenarioError(
        path,
        "dt",
        f"no bandwidth within the rules keeps the sampled loop stable at dt = {s.dt:g} s: "
        f"{who} limits it to {f_lim:.3g} Hz, and the "
        f"reference needs >= {f_min:.3g} Hz ({BANDWIDTH_OVER_REFERENCE:g}x its fastest "
        f"frequency); {fix}",
    )


def _nested(x: np.ndarray) -> list[float] | list[list[float]]:
    """A vector or a matrix, JSON-ready."""
    a = np.asarray(x, dtype=float)
    return _list(a) if a.ndim == 1 else [_list(row) for row in a]


def _unstable(path: object, s: ScenarioSettings, loop: SampledLoop) -> ScenarioError:
    where = "at the initial state" if loop.t_worst < 0 else f"at t = {loop.t_worst:.3g} s"
    why = (
        f"the sampled loop is unstable or too close to it at dt = {loop.dt:g} s: "
        f"dt (Lambda + K_D/M) reaches {2.0 / loop.scale:.3g} {where} of the reference "
        f"(a zero-order hold needs < 2, armdyn asks <= {2.0 / loop.margin:.3g}; "
        f"K_D/M up to {loop.kappa[1]:.3g} 1/s on the lightest direction of M)"
    )
    fix = (
        f"scale Kd and Lambda by {loop.gain_factor:.3g} (or give bandwidth_hz to derive "
        "gains from M)"
    )
    dt = f" or dt to {loop.dt_max:.3g} s" if loop.dt_max >= DT_FLOOR else ""
    return ScenarioError(path, "Kd", f"{why}; {fix}{dt}")


def payload_theta(
    path: object, s: Settings, model: CompiledModel
) -> tuple[np.ndarray, dict[str, Any]]:
    """The true θ of settings ``s`` (the arm with its payload) and a record of the payload
    (``s`` may be a JSON object with ``payload`` alone)."""
    p = s.payload if isinstance(s, ScenarioSettings) else parse_payload(path, s.get("payload", {}))
    mass = p.mass if p.mass_fraction is None else p.mass_fraction * robot_mass(model)
    if p.link is not None:
        places = link_placements(model)
        named = tip_link(model) if p.link == TIP else p.link
        if named not in places:
            raise ScenarioError(
                path,
                "payload.link",
                f"{named!r} is no link moved by the model's joints; use {TIP!r} (the "
                f"chain's tip, on any arm) or one of {', '.join(places)}",
            )
        place = places[named]
        link, body, T = place.link, place.body, place.T
    else:
        body = tool_body(model)
        link, T = model.manifest.joints[body].link, np.eye(4)
    block = payload_block(mass, p.point, T, p.inertia)
    theta = add_to_body(model, body, block)
    return theta, {
        "mass": mass,
        "robot_mass": robot_mass(model),
        "link": link,
        "body": model.manifest.joints[body].link,
        "body_index": body,
        "point": _list(p.point),
        "point_in_body": _list(T[:3, :3] @ np.asarray(p.point, float) + T[:3, 3]),
        "inertia": None if p.inertia is None else _list(p.inertia),
    }


def loaded(
    path: object, s: Settings, model: CompiledModel, d: Design
) -> tuple[np.ndarray, float, float, float, dict[str, Any]]:
    """The payload-dependent settings of ``s``: (θ_true, ρ̂(0), ε0, ε_min, record).

    ρ = ‖θ_true − θ0‖ in the model's parameterization: the bound the law needs (ρ ≥ ‖θ̃‖,
    docs/controller.md), computed from the payload the scenario states. ``rho0: "bound"``
    starts ρ̂ there; ``eps_min: "derived"`` puts the floor where the layer gain at ρ̂ = ρ is
    the sampled limit over the margin, ε_min = MARGIN ρ² / γ_max (then ε0 is raised to the
    floor if below it).
    """
    s = _typed(path, s)
    theta, rec_payload = payload_theta(path, s, model)
    diff = theta - model.theta
    rho = float(np.linalg.norm(diff))
    t_end = s.t_end
    warnings = []
    need = nominal_torque_peak(model, theta, d.traj, t_end)
    effort = [j.effort for j in map(JointRoom.from_manifest, model.manifest.joints)]
    use = [None if e is None else float(x / e) for x, e in zip(need, effort, strict=True)]
    for j, u, x, e in zip(model.manifest.joints, use, need, effort, strict=True):
        if u is not None and u > 1.0:
            warnings.append(
                f"joint {j.name!r} needs {x:.3g} along the reference, above its "
                f"effort limit {e:.3g} (torques are not limited unless tau_max "
                "is given); lower the payload or the trajectory"
            )
    p = s.payload
    derived = [
        k
        for k, yes in (
            ("payload.mass", p.mass_fraction is not None),
            ("payload.link", p.link in (None, TIP) and rec_payload["mass"] > 0),
            ("rho0", s.rho0 == "bound"),
            ("eps_min", s.eps_min == "derived"),
        )
        if yes
    ]
    rho0 = rho if s.rho0 == "bound" else s.rho0
    eps0 = s.eps0
    if s.eps_min == "derived":
        g = d.gamma_max
        eps_min = EPS_MIN if rho == 0.0 or g is None or math.isinf(g) else MARGIN * rho**2 / g
        eps0 = max(eps0, eps_min)
    else:
        eps_min = s.eps_min
    rec_gamma = None
    if any(c.name == "slotine-li" and c.gamma == "derived" for c in s.controllers):
        sigma = prior_uncertainty(
            model, rec_payload["body_index"], rec_payload["mass"], rec_payload["point_in_body"]
        )
        gamma, rec_gamma = derived_gamma(model, d.traj, t_end, d.gains, sigma)
        rec_gamma["gamma"] = _list(gamma)
        derived.append("gamma")
    payload_torque = nominal_torque_peak(model, diff, d.traj, t_end) if rho else np.zeros(model.nv)
    record = {
        "payload": rec_payload,
        "rho": rho,
        "payload_torque": _list(payload_torque),
        "nominal_torque": _list(need),
        "effort_use": use,
        "rho0": rho0,
        "eps0": eps0,
        "eps_min": eps_min,
        "layer_gain_max": d.gamma_max,
        "slotine_li_gamma": rec_gamma,
        "warnings": [*d.record.get("warnings", []), *warnings],
        "derived": [*d.record["derived"], *derived],
    }
    return theta, rho0, eps0, eps_min, record


def summary(name: str, rec: dict) -> str:
    """One line stating a run's settings that depend on the robot (``rec["derived"]`` lists
    those derived rather than given)."""
    g, loop, tr, p = rec["gains"], rec["sampled_loop"], rec["trajectory"], rec["payload"]
    diag = np.diag(np.asarray(g["Kd"])) if np.ndim(g["Kd"]) == 2 else np.asarray(g["Kd"])
    if g.get("kd_mass"):
        kd = f"K_D = {g['kd_mass']:.3g} M0(q)"
    else:
        kd = f"Kd {'= w_b M0(q0), diagonal ' if np.ndim(g['Kd']) == 2 else ''}"
        kd += f"{float(np.min(diag)):.3g}..{float(np.max(diag)):.3g}"
    gains = (
        f"bandwidth {g['bandwidth_hz']:.3g} Hz ({kd}, Lambda {g['Lambda'][0]:.3g})"
        if g["source"] == "bandwidth_hz"
        else f"gains given ({kd})"
    )
    ref = (
        f"reference {tr['fraction']:g} of the joint ranges at {tr['omega']:.3g} rad/s"
        if tr["source"] == "joint limits"
        else "reference given"
    )
    return (
        f"{name}: {gains}; dt {loop['dt']:g} s (passes up to {loop['dt_max']:.3g} s); "
        f"{ref}; payload {p['mass']:.3g} kg at {p['link']} {p['point']}; rho "
        f"{rec['rho']:.3g}, rho0 {rec['rho0']:.3g}, eps_min {rec['eps_min']:.3g}"
    )


def summaries(doc: dict) -> tuple[list[str], list[str]]:
    """(one summary line per scenario that derived settings, the warnings without repeats)
    of a metrics document."""
    lines, warnings, seen = [], [], set()
    for e in doc["runs"]:
        rec = e.get("derived")
        if rec is None:
            continue
        if e["scenario"] not in seen and rec["derived"]:
            seen.add(e["scenario"])
            lines.append(summary(e["scenario"], rec))
        for w in rec["warnings"]:
            line = f"{e['scenario']}: {w}"
            if line not in warnings:
                warnings.append(line)
    return lines, warnings
