"""A scenario's robot-dependent settings, derived from the model unless the file gives them.

:func:`design` turns the settings shared by a scenario's runs (reference, initial state,
gains) into arrays and checks the sampled loop before anything runs; :func:`loaded`
adds what depends on the payload (true θ, the bound ρ, ρ̂(0), the layer floor, the effort
check). Every value used is recorded (``record``), JSON-ready, for metrics.json and the
printed summary. The math is in :mod:`sim.tuning` and :mod:`sim.payload`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..derive.loader import CompiledModel
from .config import EPS_MIN
from .errors import ScenarioError
from .payload import add_to_body, link_placements, payload_block, robot_mass, tool_body
from .trajectory import Sinusoids
from .tuning import (
    MARGIN,
    JointRoom,
    SampledLoop,
    bandwidth_gains,
    layer_gain_limit,
    nominal_torque_peak,
    reference_from_limits,
    sampled_loop,
)


def _vec(value: object, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()


def _list(x: np.ndarray) -> list[float]:
    return [float(v) for v in np.asarray(x).ravel()]


@dataclass(frozen=True)
class Design:
    """The settings a scenario's runs share.

    Attributes:
        traj: the reference.
        q0, dq0: (n,) initial state, rad and rad/s.
        Kd, Lam: (n,) gains.
        loop: the sampled-stability check of (Kd, Lam) at dt.
        gamma_max: the boundary layer's largest sampled-stable gain, or None if not needed.
        record: what was derived, JSON-ready.
    """

    traj: Sinusoids
    q0: np.ndarray
    dq0: np.ndarray
    Kd: np.ndarray
    Lam: np.ndarray
    loop: SampledLoop
    gamma_max: float | None
    record: dict[str, Any] = field(default_factory=dict)


def reference(path: object, s: dict, model: CompiledModel) -> tuple[Sinusoids, dict]:
    """The reference of settings ``s``: given amplitudes, or from the joint limits."""
    n, tr = model.nv, s["trajectory"]
    if "fraction" not in tr:
        base = Sinusoids.paper(tr["kind"], 1.0, n, float(tr.get("omega", 1.0)))
        traj = Sinusoids(_vec(tr.get("offset", 0.0), n), _vec(tr["amplitude"], n),
                         base.w, base.phi)
        return traj, {"source": "given"}
    joints = [JointRoom.from_manifest(j) for j in model.manifest.joints]
    names = [j.name for j in joints]
    for i, name in enumerate(tr.get("hold", [])):
        if name not in names:
            raise ScenarioError(path, f"trajectory.hold[{i}]", f"{name!r} is no joint of the "
                                f"model; its joints are {', '.join(names)}")
    offset = tr.get("offset", "middle")
    c = None if offset == "middle" else _vec(offset, n)
    if c is not None:
        for i, (j, ci) in enumerate(zip(joints, c, strict=True)):
            if j.lower is not None and j.upper is not None and not j.lower <= ci <= j.upper:
                raise ScenarioError(path, "trajectory.offset", f"joint {j.name!r} (entry {i}) "
                                    f"at {ci:g} is outside its range [{j.lower:g}, "
                                    f"{j.upper:g}]; give an offset inside it or 'middle'")
    traj = reference_from_limits(joints, tr["kind"], float(tr["fraction"]),
                                 float(tr.get("omega", 1.0)),
                                 float(tr.get("velocity_fraction", 0.5)), c,
                                 tuple(tr.get("hold", ())))
    return traj, {"source": "joint limits", "fraction": float(tr["fraction"]),
                  "velocity_fraction": float(tr.get("velocity_fraction", 0.5)),
                  "omega": float(traj.w[0]), "offset": _list(traj.c),
                  "amplitude": _list(traj.A), "hold": list(tr.get("hold", []))}


def initial_state(s: dict, traj: Sinusoids, n: int) -> tuple[np.ndarray, np.ndarray]:
    """q0, dq0 of ``initial``: on-trajectory (at rest at q_d(0)), matched (q_d(0), q̇_d(0)),
    rest-at-zero, or given."""
    init = s.get("initial", "on-trajectory")
    qd, dqd, _ = traj(0.0)
    if init == "on-trajectory":
        return qd, np.zeros(n)
    if init == "matched":
        return qd, dqd
    if init == "rest-at-zero":
        return np.zeros(n), np.zeros(n)
    return _vec(init.get("q", 0.0), n), _vec(init.get("dq", 0.0), n)


def design(path: object, s: dict, model: CompiledModel) -> Design:
    """The shared settings of scenario settings ``s`` on ``model``, checked.

    Raises:
        ScenarioError: a joint name or offset does not fit the model, or the sampled loop
            is not stable with the margin at ``dt`` (the message names the bandwidth or the
            gain factor and the dt that would pass).
    """
    n, dt = model.nv, float(s["dt"])
    traj, rec_traj = reference(path, s, model)
    q0, dq0 = initial_state(s, traj, n)
    if "bandwidth_hz" in s:
        Kd, Lam = bandwidth_gains(model.mass_matrix(q0), float(s["bandwidth_hz"]))
        gains = {"source": "bandwidth_hz", "bandwidth_hz": float(s["bandwidth_hz"])}
        derived = ["Kd", "Lambda"]
    else:
        Kd, Lam = _vec(s["Kd"], n), _vec(s["Lambda"], n)
        gains = {"source": "given"}
        derived = []
    if rec_traj["source"] != "given":
        derived.append("trajectory")
    gains.update({"Kd": _list(Kd), "Lambda": _list(Lam)})
    loop = sampled_loop(model, Kd, Lam, dt, traj, float(s["t_end"]), q0)
    if not loop.ok:
        raise _unstable(path, s, loop)
    gamma = None
    if s.get("eps_min") == "derived":
        gamma = layer_gain_limit(model, Kd, Lam, dt, traj, float(s["t_end"]))
    record = {"robot": model.manifest.robot_name, "nv": n, "n_params": model.n_params,
              "gains": gains, "sampled_loop": loop.as_dict(), "trajectory": rec_traj,
              "initial": {"q": _list(q0), "dq": _list(dq0)}, "derived": derived}
    return Design(traj, q0, dq0, Kd, Lam, loop, gamma, record)


def _unstable(path: object, s: dict, loop: SampledLoop) -> ScenarioError:
    where = "at the initial state" if loop.t_worst < 0 else f"at t = {loop.t_worst:.3g} s"
    why = (f"the sampled loop is unstable or too close to it at dt = {loop.dt:g} s: "
           f"dt (Lambda + K_D/M) reaches {2.0 / loop.scale:.3g} {where} of the reference "
           f"(a zero-order hold needs < 2, armdyn asks <= {2.0 / loop.margin:.3g}; "
           f"K_D/M up to {loop.kappa[1]:.3g} 1/s on the lightest direction of M)")
    if "bandwidth_hz" in s:
        fix = f"lower bandwidth_hz to {float(s['bandwidth_hz']) * loop.gain_factor:.3g}"
        key = "bandwidth_hz"
    else:
        fix = (f"scale Kd and Lambda by {loop.gain_factor:.3g} (or give bandwidth_hz "
               "to derive gains from M)")
        key = "Kd"
    return ScenarioError(path, key, f"{why}; {fix} or dt to {loop.dt_max:.3g} s")


def payload_theta(path: object, s: dict, model: CompiledModel) -> tuple[np.ndarray, dict]:
    """The true θ of settings ``s`` (the arm with its payload) and a record of the payload."""
    p = s.get("payload", {})
    if "mass_fraction" in p:
        mass = float(p["mass_fraction"]) * robot_mass(model)
    else:
        mass = float(p.get("mass", 0.0))
    if "link" in p:
        places = link_placements(model)
        if p["link"] not in places:
            raise ScenarioError(path, "payload.link", f"{p['link']!r} is no link moved by "
                                f"the model's joints; use one of {', '.join(places)}")
        place = places[p["link"]]
        link, body, T = place.link, place.body, place.T
    else:
        body = tool_body(model)
        link, T = model.manifest.joints[body]["link"], np.eye(4)
    point = p.get("point", (0.0, 0.0, 0.0))
    block = payload_block(mass, point, T, p.get("inertia"))
    theta = add_to_body(model, body, block)
    return theta, {"mass": mass, "robot_mass": robot_mass(model), "link": link,
                   "body": model.manifest.joints[body]["link"], "point": _list(point),
                   "inertia": None if p.get("inertia") is None else _list(p["inertia"])}


def loaded(path: object, s: dict, model: CompiledModel,
           d: Design) -> tuple[np.ndarray, float, float, float, dict]:
    """The payload-dependent settings of ``s``: (θ_true, ρ̂(0), ε0, ε_min, record).

    ρ = ‖θ_true − θ0‖ in the model's parameterization: the bound the law needs (ρ ≥ ‖θ̃‖,
    docs/controller.md), computed from the payload the scenario states. ``rho0: "bound"``
    starts ρ̂ there; ``eps_min: "derived"`` puts the floor where the layer gain at ρ̂ = ρ is
    the sampled limit over the margin, ε_min = MARGIN ρ² / γ_max (then ε0 is raised to the
    floor if below it).
    """
    theta, rec_payload = payload_theta(path, s, model)
    diff = theta - model.theta
    rho = float(np.linalg.norm(diff))
    t_end = float(s["t_end"])
    warnings = []
    need = nominal_torque_peak(model, theta, d.traj, t_end)
    effort = [j.effort for j in map(JointRoom.from_manifest, model.manifest.joints)]
    use = [None if e is None else float(x / e) for x, e in zip(need, effort, strict=True)]
    for j, u, x, e in zip(model.manifest.joints, use, need, effort, strict=True):
        if u is not None and u > 1.0:
            warnings.append(f"joint {j['name']!r} needs {x:.3g} along the reference, above its "
                            f"effort limit {e:.3g} (torques are not limited unless tau_max "
                            "is given); lower the payload or the trajectory")
    p = s.get("payload", {})
    derived = [k for k, yes in (("payload.mass", "mass_fraction" in p),
                                ("payload.link", "link" not in p and rec_payload["mass"] > 0),
                                ("rho0", s.get("rho0") == "bound"),
                                ("eps_min", s.get("eps_min") == "derived")) if yes]
    rho0 = rho if s.get("rho0") == "bound" else float(s.get("rho0", 0.0))
    eps0 = float(s.get("eps0", 1.0))
    if s.get("eps_min") == "derived":
        g = d.gamma_max
        eps_min = EPS_MIN if rho == 0.0 or g is None or math.isinf(g) else MARGIN * rho**2 / g
        eps0 = max(eps0, eps_min)
    else:
        eps_min = float(s.get("eps_min", EPS_MIN))
    payload_torque = nominal_torque_peak(model, diff, d.traj, t_end) if rho else np.zeros(
        model.nv)
    record = {"payload": rec_payload, "rho": rho, "payload_torque": _list(payload_torque),
              "nominal_torque": _list(need), "effort_use": use, "rho0": rho0,
              "eps0": eps0, "eps_min": eps_min, "layer_gain_max": d.gamma_max,
              "warnings": warnings, "derived": [*d.record["derived"], *derived]}
    return theta, rho0, eps0, eps_min, record


def summary(name: str, rec: dict) -> str:
    """One line stating a run's settings that depend on the robot (``rec["derived"]`` lists
    those derived rather than given)."""
    g, loop, tr, p = rec["gains"], rec["sampled_loop"], rec["trajectory"], rec["payload"]
    kd = f"Kd {min(g['Kd']):.3g}..{max(g['Kd']):.3g}"
    gains = (f"bandwidth {g['bandwidth_hz']:g} Hz ({kd}, Lambda {g['Lambda'][0]:.3g})"
             if g["source"] == "bandwidth_hz" else f"gains given ({kd})")
    ref = (f"reference {tr['fraction']:g} of the joint ranges at {tr['omega']:.3g} rad/s"
           if tr["source"] == "joint limits" else "reference given")
    return (f"{name}: {gains}; dt {loop['dt']:g} s (passes up to {loop['dt_max']:.3g} s); "
            f"{ref}; payload {p['mass']:.3g} kg at {p['link']} {p['point']}; rho "
            f"{rec['rho']:.3g}, rho0 {rec['rho0']:.3g}, eps_min {rec['eps_min']:.3g}")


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
