"""A scenario file's JSON object -> :class:`sim.scenario_settings.ScenarioSettings`, checked
once (:func:`parse_settings`).

Validation is strict: an unknown key, a non-finite or non-positive gain, step or horizon, or
an unknown controller raises :class:`sim.errors.ScenarioError` naming the file and the key
(the first problem, in the order of the checks). The joint count is the model's, so
per-joint vectors are checked against it when the runs are built (:func:`per_joint`), and
Slotine-Li's gains per parameter likewise (:func:`gamma_values`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

import numpy as np

from ..derive.errors import ArmdynError
from .config import INTEGRATORS
from .errors import ScenarioError
from .fuzzy import FuzzyConfig, is_finite_number
from .law_names import CONTROLLER_NAMES
from .scenario_settings import (
    INITIAL,
    SWEEP_KEYS,
    ControllerSettings,
    GivenInitial,
    InitialName,
    NoiseSettings,
    PayloadSettings,
    PerJoint,
    ScenarioSettings,
    SweepSettings,
    TrajectorySettings,
    key_names,
)
from .tuning import KD_FORMS

MODEL_HINT = (
    "must name a generated folder or a URDF (relative to the scenario file), "
    "example-robot-data:FILE.urdf, or a packaged robot such as arm3"
)
"""What a scenario's ``model`` must be (:func:`sim.models.model_folder` says it too)."""
_REQUIRED = ("model", "trajectory", "t_end", "dt", "controllers")


def _num(
    path: object, key: str, value: object, *, positive: bool = True, allow_zero: bool = False
) -> float:
    if not is_finite_number(value):
        raise ScenarioError(path, key, f"{value!r} must be a finite number")
    if positive and not (value > 0 or (allow_zero and value == 0)):
        raise ScenarioError(path, key, f"{value!r} must be {'>= 0' if allow_zero else '> 0'}")
    return float(value)


def _int(path: object, key: str, value: object, low: int, why: str = "") -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ScenarioError(path, key, f"{value!r} must be an integer >= {low}{why}")
    return value


def _choice(path: object, key: str, value: object, allowed: tuple[str, ...]) -> Any:
    """``value`` if it is one of ``allowed``, else a ScenarioError naming them."""
    if value not in allowed:
        raise ScenarioError(path, key, f"{value!r} is not one of {list(allowed)}")
    return value


def _vec(
    path: object, key: str, value: object, n: int | None, *, positive: bool = True
) -> PerJoint:
    """A scalar, or a list of n numbers as a tuple; n = None (joint count not yet known)
    checks the entries of a non-empty list of any length."""
    if isinstance(value, (list, tuple)):
        if n is None and not value:
            raise ScenarioError(path, key, "must have one entry per joint")
        if n is not None and len(value) != n:
            raise ScenarioError(
                path,
                key,
                f"has {len(value)} entries but the model has {n} "
                f"joints (give one per joint, or a scalar)",
            )
        return tuple(_num(path, f"{key}[{i}]", v, positive=positive) for i, v in enumerate(value))
    return _num(path, key, value, positive=positive)


def _entries(path: object, key: str, value: object, n: int) -> tuple[float, ...]:
    """n numbers (a scalar: n times), any sign."""
    v = _vec(path, key, value, n, positive=False)
    return v if isinstance(v, tuple) else (v,) * n


def per_joint(path: object, key: str, value: PerJoint, n: int) -> np.ndarray:
    """A per-joint setting as (n,) floats.

    Raises:
        ScenarioError: a list's length is not the model's joint count ``n``.
    """
    return np.array(_entries(path, key, value, n))


def _keys(path: object, key: str, value: object, allowed: set[str]) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ScenarioError(path, key, f"must be an object with keys {sorted(allowed)}")
    bad = sorted(set(value) - allowed)
    if bad:
        raise ScenarioError(path, f"{key}.{bad[0]}", f"unknown key; allowed: {sorted(allowed)}")
    return value


def parse_settings(path: object, s: Mapping[str, Any]) -> ScenarioSettings:
    """The typed settings of a scenario's JSON object ``s`` (``extends`` already merged).

    Raises:
        ScenarioError: a key is missing, or a value is invalid (the first one, in the order
            of the checks: one message per file).
    """
    for key in _REQUIRED:
        if key not in s:
            raise ScenarioError(path, key, "is missing")
    if not isinstance(s["model"], str):
        raise ScenarioError(path, "model", MODEL_HINT)
    kw: dict[str, Any] = {"model": s["model"], "description": s.get("description")}
    for key in ("t_end", "dt"):
        kw[key] = _num(path, key, s[key])
    if kw["dt"] > kw["t_end"]:
        raise ScenarioError(path, "dt", "must not exceed t_end")
    if "substeps" in s:
        kw["substeps"] = _int(path, "substeps", s["substeps"], 1)
    if "save_every" in s:
        kw["save_every"] = _int(
            path,
            "save_every",
            s["save_every"],
            1,
            " (keep every k-th sample in the .npz files; 1 keeps all)",
        )
    if "integrator" in s:
        kw["integrator"] = _choice(path, "integrator", s["integrator"], INTEGRATORS)
    if "bandwidth_hz" in s:
        bw = s["bandwidth_hz"]
        kw["bandwidth_hz"] = "derived" if bw == "derived" else _num(path, "bandwidth_hz", bw)
        if "kd_form" in s:
            kw["kd_form"] = _choice(path, "kd_form", s["kd_form"], KD_FORMS)
    elif "kd_form" in s:
        raise ScenarioError(path, "kd_form", "applies to gains from bandwidth_hz only")
    elif "Kd" not in s or "Lambda" not in s:
        raise ScenarioError(
            path,
            "Lambda" if "Kd" in s else "Kd",
            "is missing: give Kd and Lambda, or bandwidth_hz to derive them from the robot",
        )
    for key in ("Kd", "Lambda"):
        if key in s:
            kw[key] = _vec(path, key, s[key], None)
    for key, zero, word in (
        ("rho0", True, "bound"),
        ("eps0", False, None),
        ("eps_k", False, None),
        ("eps_min", True, "derived"),
        ("q_limit", False, None),
        ("dq_limit", False, None),
    ):
        if key not in s:
            continue
        if word is not None and s[key] == word:
            kw[key] = word
            continue
        if word is not None and isinstance(s[key], str):
            raise ScenarioError(path, key, f"{s[key]!r}: give a number or {word!r}")
        kw[key] = _num(path, key, s[key], allow_zero=zero)
    eps0, eps_min = (kw.get(k, getattr(ScenarioSettings, k)) for k in ("eps0", "eps_min"))
    if eps_min != "derived" and eps_min > eps0:
        raise ScenarioError(path, "eps_min", "must not exceed eps0")
    if "layer_guard" in s:
        if not isinstance(s["layer_guard"], bool):
            raise ScenarioError(path, "layer_guard", f"{s['layer_guard']!r}: give true or false")
        kw["layer_guard"] = s["layer_guard"]
    if s.get("tau_max") is not None:
        kw["tau_max"] = _vec(path, "tau_max", s["tau_max"], None)
    if "payload" in s:
        kw["payload"] = parse_payload(path, s["payload"])
    kw["trajectory"] = _trajectory(path, s["trajectory"])
    if "lock" in s:
        lock = s["lock"]
        if not isinstance(lock, list) or not all(isinstance(j, str) and j for j in lock):
            raise ScenarioError(path, "lock", "must be a list of joint names (made fixed at q = 0)")
        kw["lock"] = tuple(lock)
    if "initial" in s:
        kw["initial"] = _initial(path, s["initial"])
    if "noise" in s:
        kw["noise"] = _noise(path, s["noise"])
    kw["controllers"] = _controllers(path, s["controllers"])
    if "sweep" in s:
        kw["sweep"] = _sweep(path, s["sweep"], eps0)
    return ScenarioSettings(**kw)


def parse_payload(path: object, value: object) -> PayloadSettings:
    """The typed ``payload`` object of a scenario file.

    Raises:
        ScenarioError: a key or a value is invalid, e.g. an inertia no rigid body has.
    """
    p = _keys(path, "payload", value, key_names(PayloadSettings))
    if "mass" in p and "mass_fraction" in p:
        raise ScenarioError(
            path,
            "payload.mass_fraction",
            "give mass (kg) or mass_fraction (of the robot's moving mass), not both",
        )
    kw: dict[str, Any] = {}
    for key in ("mass", "mass_fraction"):
        if key in p:
            kw[key] = _num(path, f"payload.{key}", p[key], allow_zero=True)
    if "link" in p:
        if not isinstance(p["link"], str) or not p["link"]:
            raise ScenarioError(path, "payload.link", "must be the name of a URDF link")
        kw["link"] = p["link"]
    if "point" in p:
        kw["point"] = _entries(path, "payload.point", p["point"], 3)
    if "inertia" in p:
        ic = _entries(path, "payload.inertia", p["inertia"], 6)
        ixx, ixy, ixz, iyy, iyz, izz = ic
        eig = np.linalg.eigvalsh([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        if eig[0] < -1e-12 or 2.0 * eig[-1] > eig.sum() + 1e-12:
            raise ScenarioError(
                path,
                "payload.inertia",
                "is no rigid body's inertia (give "
                "[ixx, ixy, ixz, iyy, iyz, izz] about the payload's centre, "
                "positive semi-definite, with the triangle inequality)",
            )
        kw["inertia"] = ic
    return PayloadSettings(**kw)


def _trajectory(path: object, value: object) -> TrajectorySettings:
    tr = _keys(path, "trajectory", value, key_names(TrajectorySettings))
    if tr.get("kind") not in ("cos", "sin"):
        raise ScenarioError(path, "trajectory.kind", f"{tr.get('kind')!r}: use cos or sin")
    kw: dict[str, Any] = {"kind": tr["kind"]}
    if "omega" in tr:
        kw["omega"] = _num(path, "trajectory.omega", tr["omega"])
    if "fraction" not in tr:
        for key in ("velocity_fraction", "hold"):
            if key in tr:
                raise ScenarioError(
                    path,
                    f"trajectory.{key}",
                    "only a reference from the joint limits (trajectory.fraction) takes it",
                )
        kw["amplitude"] = _vec(
            path, "trajectory.amplitude", tr.get("amplitude"), None, positive=False
        )
        if "offset" in tr:
            kw["offset"] = _vec(path, "trajectory.offset", tr["offset"], None, positive=False)
        return TrajectorySettings(**kw)
    if "amplitude" in tr:
        raise ScenarioError(
            path,
            "trajectory.amplitude",
            "give amplitude (rad) or fraction (of each joint's range), not both",
        )
    for key in ("fraction", "velocity_fraction"):
        if key not in tr:
            continue
        v = _num(path, f"trajectory.{key}", tr[key])
        if v > 1.0:
            raise ScenarioError(
                path, f"trajectory.{key}", f"{v!r} must be <= 1 (a fraction of the joint's limit)"
            )
        kw[key] = v
    offset = tr.get("offset", "middle")
    kw["offset"] = (
        "middle"
        if offset == "middle"
        else _vec(path, "trajectory.offset", offset, None, positive=False)
    )
    if "hold" in tr:
        hold = tr["hold"]
        if not isinstance(hold, list) or not all(isinstance(h, str) for h in hold):
            raise ScenarioError(path, "trajectory.hold", "must be a list of joint names")
        kw["hold"] = tuple(hold)
    return TrajectorySettings(**kw)


def _initial(path: object, init: object) -> InitialName | GivenInitial:
    if isinstance(init, dict):
        _keys(path, "initial", init, key_names(GivenInitial))
        return GivenInitial(
            **{
                k: _vec(path, f"initial.{k}", init[k], None, positive=False)
                for k in ("q", "dq")
                if k in init
            }
        )
    if init not in INITIAL:
        raise ScenarioError(
            path, "initial", f'{init!r}: use {", ".join(INITIAL)} or {{"q": [...], "dq": [...]}}'
        )
    return init


def _noise(path: object, value: object) -> NoiseSettings:
    noise = _keys(path, "noise", value, key_names(NoiseSettings))
    kw: dict[str, Any] = {}
    for k in ("q", "dq"):
        if k in noise:
            kw[k] = _num(path, f"noise.{k}", noise[k], allow_zero=True)
    if "seed" in noise:
        kw["seed"] = _int(path, "noise.seed", noise["seed"], 0)
    return NoiseSettings(**kw)


def _controllers(path: object, ctrls: object) -> tuple[ControllerSettings, ...]:
    if not isinstance(ctrls, list) or not ctrls:
        raise ScenarioError(path, "controllers", "must be a non-empty list")
    seen = set()
    out = []
    for i, c in enumerate(ctrls):
        key = f"controllers[{i}]"
        _keys(path, key, c, key_names(ControllerSettings))
        name = c.get("name")
        if name not in CONTROLLER_NAMES:
            raise ScenarioError(
                path,
                f"{key}.name",
                f"{name!r}: unknown controller; use one of {', '.join(CONTROLLER_NAMES)}",
            )
        if name in seen:
            raise ScenarioError(path, f"{key}.name", f"{name!r} is listed twice")
        seen.add(name)
        kw: dict[str, Any] = {"name": name}
        if name == "fixed":
            if "L" not in c:
                raise ScenarioError(path, f"{key}.L", "is missing (the fixed adaptation gain)")
            kw["L"] = _num(path, f"{key}.L", c["L"])
        elif "L" in c:
            raise ScenarioError(
                path, f"{key}.L", "only the fixed law takes L; use fuzzy.L_min and fuzzy.L_max"
            )
        if name == "slotine-li":
            kw["gamma"] = gamma_values(path, f"{key}.gamma", c.get("gamma"), None)
            if "gamma_scale" in c:
                kw["gamma_scale"] = _num(path, f"{key}.gamma_scale", c["gamma_scale"])
        else:
            for k in ("gamma", "gamma_scale"):
                if k in c:
                    raise ScenarioError(path, f"{key}.{k}", f"only the slotine-li law takes {k}")
        if "fuzzy" in c:
            if name != "fuzzy":
                raise ScenarioError(path, f"{key}.fuzzy", "only the fuzzy law takes settings")
            fz = _keys(path, f"{key}.fuzzy", c["fuzzy"], key_names(FuzzyConfig))
            try:
                kw["fuzzy"] = FuzzyConfig(**fz)
            except ArmdynError as err:
                raise ScenarioError(path, f"{key}.fuzzy", str(err)) from err
        out.append(ControllerSettings(**kw))
    return tuple(out)


def gamma_values(
    path: object, key: str, value: object, p: int | None
) -> float | tuple[float, ...] | Literal["derived"]:
    """Slotine-Li's gamma: ``"derived"`` (sim.gamma.derived_gamma), a stiffness (N m/rad,
    scaled per parameter by sim.gamma.scaled_gamma) or one gain per parameter (p = None:
    length unchecked).

    Raises:
        ScenarioError: it is missing, negative or not finite, or has not p entries.
    """
    if value is None:
        raise ScenarioError(
            path,
            key,
            'is missing: give "derived", a stiffness in N m/rad (e.g. 1000; '
            "Gamma is scaled per parameter) or one gain per parameter",
        )
    if value == "derived":
        return "derived"
    if isinstance(value, (list, tuple)):
        if not value or (p is not None and len(value) != p):
            raise ScenarioError(
                path,
                key,
                f"has {len(value)} entries but the model has "
                f"{p} parameters (give one per parameter, or a stiffness)",
            )
        return tuple(_num(path, f"{key}[{i}]", v, allow_zero=True) for i, v in enumerate(value))
    return _num(path, key, value, allow_zero=True)


def _sweep(path: object, value: object, eps0: float) -> SweepSettings:
    sw = _keys(path, "sweep", value, key_names(SweepSettings))
    if sw.get("key") not in SWEEP_KEYS:
        raise ScenarioError(path, "sweep.key", f"{sw.get('key')!r}: use one of {SWEEP_KEYS}")
    vals = sw.get("values")
    if not isinstance(vals, list) or not vals:
        raise ScenarioError(path, "sweep.values", "must be a non-empty list of numbers")
    out = []
    for i, v in enumerate(vals):
        out.append(_num(path, f"sweep.values[{i}]", v, allow_zero=sw["key"] != "L"))
        if sw["key"] == "eps_min" and out[-1] > eps0:
            raise ScenarioError(path, f"sweep.values[{i}]", "eps_min must not exceed eps0")
    return SweepSettings(sw["key"], tuple(out))
