"""Scenarios as data: ``sim/scenarios/NAME.json`` -> validated runs (:class:`RunSpec`).

A scenario file holds the settings of one experiment (see docs/controller.md and the files
themselves); ``"extends": "OTHER"`` starts from another scenario's settings and overrides
top-level keys. ``"controllers"`` lists the laws to run with everything else equal, and an
optional ``"sweep": {"key": "L" | "payload" | "eps_min", "values": [...]}`` repeats the runs
over one setting (a law that does not use the swept setting runs once, for reference: an
L sweep varies the fixed-L law only, an eps_min sweep Spong's two laws only). Validation is
strict: an unknown key, a non-finite or non-positive gain, step or horizon, or an unknown
controller raises :class:`sim.errors.ScenarioError` naming the
file and the key.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..derive.errors import ArmdynError
from ..derive.loader import CompiledModel, load
from .baselines import scaled_gamma
from .config import EPS_MIN, INTEGRATORS, RunConfig
from .derived import Design, design, loaded
from .errors import ScenarioError
from .fuzzy import FuzzyConfig, is_finite_number
from .law_names import CONTROLLER_NAMES, ROBUST_NAMES, loop_law
from .tuning import layer_room

PAPER = ("paper-cos", "paper-sin")
"""The paper's two scenarios (``--scenario paper``)."""
SWEEPS = ("sweep-L", "sweep-payload", "sweep-eps")
"""The sweeps that ``--scenario all`` adds."""
ARMS = ("arms-ur5", "arms-panda", "arms-kinova", "arms-z1")
"""The paper's question on real arms (``--scenario arms``; not in ``all``, which stays the
paper's fast study on arm3): every law on four example-robot-data arms."""
SWEEP_KEYS = ("L", "payload", "eps_min")

_TOP = {"description", "extends", "model", "payload", "trajectory", "initial", "t_end", "dt",
        "substeps", "integrator", "save_every", "Kd", "Lambda", "bandwidth_hz", "rho0",
        "eps0", "eps_k", "eps_min", "tau_max", "noise", "controllers", "sweep", "q_limit",
        "dq_limit", "lock", "layer_guard"}
_REQUIRED = ("model", "trajectory", "t_end", "dt", "controllers")
_EXCLUSIVE = ({"bandwidth_hz"}, {"Kd", "Lambda"})
"""Gains are derived from a bandwidth or given: a file that sets one drops the other it
inherits."""
_PAYLOAD_KEYS = {"mass", "mass_fraction", "link", "point", "inertia"}
_TRAJECTORY_KEYS = {"kind", "amplitude", "omega", "offset", "fraction", "velocity_fraction",
                    "hold"}
_FUZZY_KEYS = {"axes", "e_max", "de_max", "lam", "L_min", "L_max"}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario file.

    Attributes:
        name: the file's stem, e.g. ``paper-cos``.
        path: the file.
        settings: the merged, validated settings (``extends`` resolved).
    """

    name: str
    path: str
    settings: dict[str, Any]

    @property
    def sweep(self) -> dict[str, Any] | None:
        """The sweep, or None."""
        return self.settings.get("sweep")


@dataclass(frozen=True)
class RunSpec:
    """One run of a scenario.

    Attributes:
        scenario: the scenario's name.
        controller: one of CONTROLLER_NAMES.
        L: the fixed gain, or None for the fuzzy law.
        sweep_key, sweep_value: the swept setting and its value, or None outside a sweep;
            an L sweep's fuzzy reference run has sweep_key "L" and sweep_value None (it has
            no single L).
        config: the run itself.
    """

    scenario: str
    controller: str
    L: float | None
    sweep_key: str | None
    sweep_value: float | None
    config: RunConfig = field(repr=False)

    @property
    def stem(self) -> str:
        """A file-name stem, unique within a scenario, e.g. ``sweep-L__fixed__L=0.3``."""
        parts = [self.scenario, self.controller]
        if self.sweep_value is not None:
            parts.append(f"{self.sweep_key}={self.sweep_value:g}")
        return "__".join(parts)


def available() -> list[str]:
    """Names of the packaged scenarios, sorted."""
    folder = resources.files("armdyn.sim").joinpath("scenarios")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".json"))


def resolve(name: str) -> list[str]:
    """Expands ``paper``, ``all`` and ``arms``; checks single names (packaged name or a
    .json path)."""
    if name == "paper":
        return list(PAPER)
    if name == "all":
        return [*PAPER, *SWEEPS]
    if name == "arms":
        return list(ARMS)
    if name.endswith(".json") or name in available():
        return [name]
    raise ScenarioError(name, "--scenario",
                        f"unknown scenario; use paper, all, arms, a .json file or one of "
                        f"{', '.join(available())}")


def _read(name: str, where: str) -> tuple[Path | str, dict]:
    if name.endswith(".json"):
        path: Path | str = Path(name)
        try:
            text = Path(name).read_text(encoding="utf-8")
        except OSError as err:
            raise ScenarioError(name, "file", f"cannot be read ({err.strerror})") from err
    else:
        if name not in available():
            raise ScenarioError(where, "extends" if where != name else "--scenario",
                                f"unknown scenario {name!r}; use one of {', '.join(available())}")
        res = resources.files("armdyn.sim").joinpath("scenarios", f"{name}.json")
        path, text = str(res), res.read_text(encoding="utf-8")
    try:
        data = json.loads(text)
    except ValueError as err:
        raise ScenarioError(path, "file", f"is not valid JSON ({err}); fix the syntax") from err
    if not isinstance(data, dict):
        raise ScenarioError(path, "file", "must hold a JSON object of settings")
    return path, data


def load_scenario(name: str, _chain: tuple[str, ...] = (), *,
                  model: str | None = None) -> Scenario:
    """Reads and validates a scenario.

    Args:
        name: a packaged scenario name (``paper-cos``) or a path ending in ``.json``.
        model: overrides the file's ``model`` (``--model``): a generated folder or a URDF,
            relative to the working folder, or a packaged robot.

    Returns:
        The scenario, with ``extends`` resolved and ``model`` a generated folder (a URDF
        derived into the cache, :mod:`sim.models`).

    Raises:
        ScenarioError: the file is missing, not JSON, or a key or value is invalid.
        URDFError: the model is a URDF that cannot be derived.
    """
    path, data = _read(name, _chain[-1] if _chain else name)
    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise ScenarioError(path, unknown[0], f"unknown key; allowed keys are {sorted(_TOP)}")
    settings: dict[str, Any] = {}
    if "extends" in data:
        parent = data["extends"]
        if not isinstance(parent, str):
            raise ScenarioError(path, "extends", "must be a scenario name")
        if parent in (*_chain, name):
            raise ScenarioError(path, "extends", f"{parent!r} extends itself (a cycle)")
        settings = {k: v for k, v in load_scenario(parent, (*_chain, str(path))).settings.items()
                    if k not in ("description", "sweep")}
    for group in _EXCLUSIVE:
        if group & set(data):
            for other in _EXCLUSIVE:
                if other is not group and other & set(data):
                    raise ScenarioError(path, sorted(other & set(data))[0], "give gains "
                                        "either as bandwidth_hz or as Kd and Lambda, not both")
                if other is not group:
                    settings = {k: v for k, v in settings.items() if k not in other}
    settings.update({k: v for k, v in data.items() if k != "extends"})
    if model is not None:
        settings["model"] = model
    stem = Path(str(path)).name.removesuffix(".json")
    _validate(path, settings)
    if model is not None:  # the command line's, relative to the working folder
        settings["model"] = str(_model_path("--model", model, Path.cwd()))
    elif "model" in data:  # resolved against the file that names it, not a parent it extends
        settings["model"] = str(_model_path(path, data["model"]))
    if settings.get("lock") and (model is not None or "model" in data or "lock" in data):
        from .models import locked_folder

        settings["model"] = str(locked_folder(Path(settings["model"]), settings["lock"], path))
    return Scenario(stem, str(path), settings)


def _num(path: object, key: str, value: object, *, positive: bool = True,
         allow_zero: bool = False) -> float:
    if not is_finite_number(value):
        raise ScenarioError(path, key, f"{value!r} must be a finite number")
    if positive and not (value > 0 or (allow_zero and value == 0)):
        raise ScenarioError(path, key, f"{value!r} must be {'>= 0' if allow_zero else '> 0'}")
    return float(value)


def _vec3(path: object, key: str, value: object, n: int | None, **kw: bool) -> list[float]:
    """A scalar or a list of n numbers as n floats; n = None (joint count not yet known)
    checks the entries of a non-empty list of any length."""
    if isinstance(value, list):
        if n is None and not value:
            raise ScenarioError(path, key, "must have one entry per joint")
        if n is not None and len(value) != n:
            raise ScenarioError(path, key, f"has {len(value)} entries but the model has {n} "
                                f"joints (give one per joint, or a scalar)")
        return [_num(path, f"{key}[{i}]", v, **kw) for i, v in enumerate(value)]
    return [_num(path, key, value, **kw)] * (1 if n is None else n)


def _joint_vectors(s: dict) -> list[tuple[str, object, bool]]:
    """The per-joint settings of s present in it: (key, value, positive)."""
    tr, init = s.get("trajectory", {}), s.get("initial")
    out = [(k, s[k], True) for k in ("Kd", "Lambda") if k in s]
    if s.get("tau_max") is not None:
        out.append(("tau_max", s["tau_max"], True))
    if "amplitude" in tr:
        out.append(("trajectory.amplitude", tr["amplitude"], False))
    if tr.get("offset", 0.0) != "middle":
        out.append(("trajectory.offset", tr.get("offset", 0.0), False))
    if isinstance(init, dict):
        out += [(f"initial.{k}", init.get(k, 0.0), False) for k in ("q", "dq")]
    return out


def _keys(path: object, key: str, value: object, allowed: set[str]) -> dict:
    if not isinstance(value, dict):
        raise ScenarioError(path, key, f"must be an object with keys {sorted(allowed)}")
    bad = sorted(set(value) - allowed)
    if bad:
        raise ScenarioError(path, f"{key}.{bad[0]}", f"unknown key; allowed: {sorted(allowed)}")
    return value


def _validate(path: object, s: dict) -> None:
    for key in _REQUIRED:
        if key not in s:
            raise ScenarioError(path, key, "is missing")
    if not isinstance(s["model"], str):
        raise ScenarioError(path, "model", _MODEL_HINT)
    n = None  # the joint count is the model's: runs() checks the lengths
    for key in ("t_end", "dt"):
        _num(path, key, s[key])
    if s["dt"] > s["t_end"]:
        raise ScenarioError(path, "dt", "must not exceed t_end")
    sub = s.get("substeps", 1)
    if isinstance(sub, bool) or not isinstance(sub, int) or sub < 1:
        raise ScenarioError(path, "substeps", f"{sub!r} must be an integer >= 1")
    every = s.get("save_every", 1)
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ScenarioError(path, "save_every", f"{every!r} must be an integer >= 1 (keep "
                            "every k-th sample in the .npz files; 1 keeps all)")
    integ = s.get("integrator", "rk4")
    if integ not in INTEGRATORS:
        raise ScenarioError(path, "integrator", f"{integ!r} is not one of {list(INTEGRATORS)}")
    if "bandwidth_hz" in s:
        _num(path, "bandwidth_hz", s["bandwidth_hz"])
    elif "Kd" not in s or "Lambda" not in s:
        raise ScenarioError(path, "Lambda" if "Kd" in s else "Kd", "is missing: give Kd "
                            "and Lambda, or bandwidth_hz to derive them from the robot")
    for key in ("Kd", "Lambda"):
        if key in s:
            _vec3(path, key, s[key], n)
    for key, zero, word in (("rho0", True, "bound"), ("eps0", False, None),
                            ("eps_k", False, None), ("eps_min", True, "derived"),
                            ("q_limit", False, None), ("dq_limit", False, None)):
        if key in s and not (word is not None and s[key] == word):
            if word is not None and isinstance(s[key], str):
                raise ScenarioError(path, key, f"{s[key]!r}: give a number or {word!r}")
            _num(path, key, s[key], allow_zero=zero)
    if is_finite_number(s.get("eps_min", EPS_MIN)) and s.get("eps_min", EPS_MIN) > s.get(
            "eps0", 1.0):
        raise ScenarioError(path, "eps_min", "must not exceed eps0")
    if not isinstance(s.get("layer_guard", False), bool):
        raise ScenarioError(path, "layer_guard", f"{s['layer_guard']!r}: give true or false")
    if s.get("tau_max") is not None:
        _vec3(path, "tau_max", s["tau_max"], n)
    _validate_payload(path, s.get("payload", {}))
    _validate_trajectory(path, s["trajectory"])
    lock = s.get("lock", [])
    if not isinstance(lock, list) or not all(isinstance(j, str) and j for j in lock):
        raise ScenarioError(path, "lock", "must be a list of joint names (made fixed at q = 0)")
    init = s.get("initial", "on-trajectory")
    if isinstance(init, dict):
        _keys(path, "initial", init, {"q", "dq"})
        for k in ("q", "dq"):
            _vec3(path, f"initial.{k}", init.get(k, 0.0), n, positive=False)
    elif init not in INITIAL:
        raise ScenarioError(path, "initial", f"{init!r}: use {', '.join(INITIAL)} or "
                            '{"q": [...], "dq": [...]}')
    noise = _keys(path, "noise", s.get("noise", {}), {"q", "dq", "seed"})
    for k in ("q", "dq"):
        if k in noise:
            _num(path, f"noise.{k}", noise[k], allow_zero=True)
    seed = noise.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(path, "noise.seed", f"{seed!r} must be an integer >= 0")
    _validate_controllers(path, s["controllers"])
    if "sweep" in s:
        sw = _keys(path, "sweep", s["sweep"], {"key", "values"})
        if sw.get("key") not in SWEEP_KEYS:
            raise ScenarioError(path, "sweep.key", f"{sw.get('key')!r}: use one of {SWEEP_KEYS}")
        vals = sw.get("values")
        if not isinstance(vals, list) or not vals:
            raise ScenarioError(path, "sweep.values", "must be a non-empty list of numbers")
        for i, v in enumerate(vals):
            _num(path, f"sweep.values[{i}]", v, allow_zero=sw["key"] != "L")
            if sw["key"] == "eps_min" and v > s.get("eps0", 1.0):
                raise ScenarioError(path, f"sweep.values[{i}]", "eps_min must not exceed eps0")


INITIAL = ("on-trajectory", "matched", "rest-at-zero")
"""At rest at q_d(0); at q_d(0) with q̇_d(0); at rest at q = 0."""


def _validate_payload(path: object, value: object) -> None:
    p = _keys(path, "payload", value, _PAYLOAD_KEYS)
    if "mass" in p and "mass_fraction" in p:
        raise ScenarioError(path, "payload.mass_fraction", "give mass (kg) or mass_fraction "
                            "(of the robot's moving mass), not both")
    for key in ("mass", "mass_fraction"):
        if key in p:
            _num(path, f"payload.{key}", p[key], allow_zero=True)
    if "link" in p and (not isinstance(p["link"], str) or not p["link"]):
        raise ScenarioError(path, "payload.link", "must be the name of a URDF link")
    if "point" in p:
        _vec3(path, "payload.point", p["point"], 3, positive=False)
    if "inertia" in p:
        ic = _vec3(path, "payload.inertia", p["inertia"], 6, positive=False)
        ixx, ixy, ixz, iyy, iyz, izz = ic
        eig = np.linalg.eigvalsh([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        if eig[0] < -1e-12 or 2.0 * eig[-1] > eig.sum() + 1e-12:
            raise ScenarioError(path, "payload.inertia", "is no rigid body's inertia (give "
                                "[ixx, ixy, ixz, iyy, iyz, izz] about the payload's centre, "
                                "positive semi-definite, with the triangle inequality)")


def _validate_trajectory(path: object, value: object) -> None:
    tr = _keys(path, "trajectory", value, _TRAJECTORY_KEYS)
    if tr.get("kind") not in ("cos", "sin"):
        raise ScenarioError(path, "trajectory.kind", f"{tr.get('kind')!r}: use cos or sin")
    _num(path, "trajectory.omega", tr.get("omega", 1.0))
    if "fraction" not in tr:
        for key in ("velocity_fraction", "hold"):
            if key in tr:
                raise ScenarioError(path, f"trajectory.{key}", "only a reference from the "
                                    "joint limits (trajectory.fraction) takes it")
        _vec3(path, "trajectory.amplitude", tr.get("amplitude"), None, positive=False)
        _vec3(path, "trajectory.offset", tr.get("offset", 0.0), None, positive=False)
        return
    if "amplitude" in tr:
        raise ScenarioError(path, "trajectory.amplitude", "give amplitude (rad) or fraction "
                            "(of each joint's range), not both")
    for key in ("fraction", "velocity_fraction"):
        v = _num(path, f"trajectory.{key}", tr.get(key, 0.5))
        if v > 1.0:
            raise ScenarioError(path, f"trajectory.{key}", f"{v!r} must be <= 1 (a fraction "
                                "of the joint's limit)")
    if tr.get("offset", "middle") != "middle":
        _vec3(path, "trajectory.offset", tr["offset"], None, positive=False)
    hold = tr.get("hold", [])
    if not isinstance(hold, list) or not all(isinstance(h, str) for h in hold):
        raise ScenarioError(path, "trajectory.hold", "must be a list of joint names")


def _validate_controllers(path: object, ctrls: object) -> None:
    if not isinstance(ctrls, list) or not ctrls:
        raise ScenarioError(path, "controllers", "must be a non-empty list")
    seen = set()
    for i, c in enumerate(ctrls):
        key = f"controllers[{i}]"
        _keys(path, key, c, {"name", "L", "fuzzy", "gamma"})
        name = c.get("name")
        if name not in CONTROLLER_NAMES:
            raise ScenarioError(path, f"{key}.name", f"{name!r}: unknown controller; use one "
                                f"of {', '.join(CONTROLLER_NAMES)}")
        if name in seen:
            raise ScenarioError(path, f"{key}.name", f"{name!r} is listed twice")
        seen.add(name)
        if name == "fixed":
            if "L" not in c:
                raise ScenarioError(path, f"{key}.L", "is missing (the fixed adaptation gain)")
            _num(path, f"{key}.L", c["L"])
        elif "L" in c:
            raise ScenarioError(path, f"{key}.L", "only the fixed law takes L; use fuzzy.L_min "
                                "and fuzzy.L_max")
        if name == "slotine-li":
            _validate_gamma(path, f"{key}.gamma", c.get("gamma"), None)
        elif "gamma" in c:
            raise ScenarioError(path, f"{key}.gamma", "only the slotine-li law takes gamma")
        if "fuzzy" in c:
            if name != "fuzzy":
                raise ScenarioError(path, f"{key}.fuzzy", "only the fuzzy law takes settings")
            fz = _keys(path, f"{key}.fuzzy", c["fuzzy"], _FUZZY_KEYS)
            try:
                FuzzyConfig(**fz)
            except ArmdynError as err:
                raise ScenarioError(path, f"{key}.fuzzy", str(err)) from err


def _validate_gamma(path: object, key: str, value: object, p: int | None) -> None:
    """Slotine-Li's gamma: a stiffness (N m/rad, scaled per parameter by
    sim.baselines.scaled_gamma) or one gain per parameter (p = None: length unchecked)."""
    if value is None:
        raise ScenarioError(path, key, "is missing: give a stiffness in N m/rad (e.g. 1000; "
                            "Gamma is scaled per parameter) or one gain per parameter")
    if isinstance(value, list):
        if not value or (p is not None and len(value) != p):
            raise ScenarioError(path, key, f"has {len(value)} entries but the model has "
                                f"{p} parameters (give one per parameter, or a stiffness)")
        for i, v in enumerate(value):
            _num(path, f"{key}[{i}]", v, allow_zero=True)
    else:
        _num(path, key, value, allow_zero=True)


_MODEL_HINT = ("must name a generated folder or a URDF (relative to the scenario file), "
               "example-robot-data:FILE.urdf, or a packaged robot such as arm3")


def _model_path(path: object, model: object, base: Path | None = None) -> Path:
    """A scenario's ``model`` as a generated folder.

    ``model`` is a generated folder or a ``.urdf`` file relative to ``base`` (default: the
    scenario file's folder), ``example-robot-data:FILE.urdf``, or a name without a ``/``
    that is no folder there (``arm3``): a robot shipped with armdyn
    (:func:`armdyn.packaged.packaged_robots`). A URDF is derived into the cache
    (:func:`sim.models.derived_folder`).
    """
    from ..packaged import packaged_generated, packaged_robots
    from .models import EXAMPLE_ROBOT_DATA, derived_folder, urdf_path

    if not isinstance(model, str) or not model:
        raise ScenarioError(path, "model", _MODEL_HINT)
    key = "model" if path != "--model" else "value"
    base = Path(str(path)).resolve().parent if base is None else base
    urdf = urdf_path(model, base)
    if model.startswith(EXAMPLE_ROBOT_DATA) and urdf is None:
        raise ScenarioError(path, key, f"{model!r}: the installed example-robot-data has no "
                            "such URDF; give the file name of one of its robots, e.g. "
                            "example-robot-data:ur5_robot.urdf")
    if urdf is not None:
        if not urdf.is_file():
            raise ScenarioError(path, key, f"{model!r}: no URDF file at {urdf}")
        return derived_folder(urdf)
    candidate = Path(model)
    if not candidate.is_absolute():
        candidate = base / model
    if "/" not in model and not candidate.exists() and model in packaged_robots():
        return packaged_generated(model)
    if not (candidate / "manifest.json").is_file():
        raise ScenarioError(path, key, f"{model!r}: no generated folder at {candidate}; give "
                            "a URDF, derive one with `armdyn derive URDF --out DIR` and give "
                            "its DIR/NAME, or name a packaged robot "
                            f"({', '.join(packaged_robots())})")
    return candidate


def _run_config(sc: Scenario, model: CompiledModel, ctrl: dict, override: dict,
                d: Design) -> RunConfig:
    s = {**sc.settings, **override}
    n = model.nv
    traj, q0, dq0 = d.traj, d.q0, d.dq0
    theta, rho0, eps0, eps_min, record = loaded(sc.path, s, model, d)
    room = layer_room(d.loop, d.Lam) if s.get("layer_guard", False) else 0.0
    noise = s.get("noise", {})
    name, gain = loop_law(ctrl["name"])
    gamma: float | np.ndarray = 0.0
    if name == "slotine-li":
        g = ctrl["gamma"]
        gamma = (np.asarray(g, float) if isinstance(g, list)
                 else scaled_gamma(model, traj, float(s["t_end"]), float(g)))
    return RunConfig(
        model=model, theta_true=theta, theta0=model.theta.copy(), traj=traj,
        t_end=float(s["t_end"]), dt=float(s["dt"]), substeps=int(s.get("substeps", 1)),
        integrator=s.get("integrator", "rk4"), controller=name, gamma=gamma, q0=q0, dq0=dq0,
        Kd=d.Kd.copy(), Lam=d.Lam.copy(), rho0=rho0, eps0=eps0,
        eps_k=float(s.get("eps_k", 1.0)), eps_min=eps_min,
        layer_room=room,
        gain=gain, L=float(ctrl.get("L", 1.0)),
        fuzzy=FuzzyConfig(**ctrl.get("fuzzy", {})),
        tau_max=None if s.get("tau_max") is None else np.asarray(
            _vec3(sc.path, "tau_max", s["tau_max"], n)),
        noise_q=float(noise.get("q", 0.0)), noise_dq=float(noise.get("dq", 0.0)),
        seed=int(noise.get("seed", 0)), q_limit=float(s.get("q_limit", 10.0)),
        dq_limit=float(s.get("dq_limit", 100.0)), label=f"{sc.name}/{ctrl['name']}",
        derived={**d.record, **record, "layer_room": room})


def runs(sc: Scenario, model: CompiledModel | None = None) -> list[RunSpec]:
    """The runs of a scenario, in a fixed order (controllers, then sweep values).

    Args:
        sc: the scenario.
        model: the generated model; default: load the scenario's ``model`` folder.

    Raises:
        ScenarioError: the model's joint count does not match the scenario's vectors, a
            joint or link name is not the model's, or the sampled loop would not be stable
            (:func:`sim.derived.design`).
    """
    if model is None:
        model = load(sc.settings["model"])
    if getattr(model, "root", "fixed") != "fixed":
        raise ScenarioError(sc.path, "model", f"{model.folder} has a free-flyer base; the "
                            "simulator drives fixed-base arms: derive it without --root")
    if getattr(model.manifest, "mimic", None) is not None:
        raise ScenarioError(sc.path, "model", f"{model.folder} couples mimic joints; the "
                            "simulator maps one body per joint: derive it without --mimic")
    for key, value, positive in _joint_vectors(sc.settings):
        _vec3(sc.path, key, value, model.nv, positive=positive)
    d = design(sc.path, sc.settings, model)
    for i, c in enumerate(sc.settings["controllers"]):
        if c["name"] == "slotine-li":
            _validate_gamma(sc.path, f"controllers[{i}].gamma", c["gamma"], model.n_params)
    out: list[RunSpec] = []
    sw = sc.sweep
    for ctrl in sc.settings["controllers"]:
        L = float(ctrl["L"]) if ctrl["name"] == "fixed" else None
        if sw is None or (sw["key"] == "L" and ctrl["name"] != "fixed") or (
                sw["key"] == "eps_min" and ctrl["name"] not in ROBUST_NAMES):
            out.append(RunSpec(sc.name, ctrl["name"], L, None if sw is None else sw["key"],
                               None, _run_config(sc, model, ctrl, {}, d)))
            continue
        for v in sw["values"]:
            v = float(v)
            if sw["key"] == "L":
                c, over = {**ctrl, "L": v}, {}
            elif sw["key"] == "payload":  # kg, in place of a mass_fraction
                pay = {k: x for k, x in sc.settings.get("payload", {}).items()
                       if k != "mass_fraction"}
                c, over = ctrl, {"payload": {**pay, "mass": v}}
            else:
                c, over = ctrl, {"eps_min": v}
            cfg = _run_config(sc, model, c, over, d)
            out.append(RunSpec(sc.name, ctrl["name"], cfg.L if L is not None else None,
                               sw["key"], v, cfg))
    return out
