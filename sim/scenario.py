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
from .config import EPS_MIN, RunConfig
from .errors import ScenarioError
from .fuzzy import FuzzyConfig, is_finite_number
from .plant import loaded_theta
from .trajectory import Sinusoids

PAPER = ("paper-cos", "paper-sin")
"""The paper's two scenarios (``--scenario paper``)."""
SWEEPS = ("sweep-L", "sweep-payload", "sweep-eps")
"""The sweeps that ``--scenario all`` adds."""
CONTROLLER_NAMES = ("fixed", "fuzzy", "slotine-li", "computed-torque", "pd-gravity")
"""Scenario law names: Spong's law with a fixed or fuzzy L, and the baselines
(docs/controller.md); RunConfig.controller is ``robust`` for the first two, else the name."""
ROBUST_NAMES = ("fixed", "fuzzy")
SWEEP_KEYS = ("L", "payload", "eps_min")

_TOP = {"description", "extends", "model", "payload", "trajectory", "initial", "t_end", "dt",
        "substeps", "Kd", "Lambda", "rho0", "eps0", "eps_k", "eps_min", "tau_max", "noise",
        "controllers", "sweep", "q_limit", "dq_limit"}
_REQUIRED = ("model", "trajectory", "t_end", "dt", "Kd", "Lambda", "controllers")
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
    """Expands ``paper`` and ``all``; checks single names (packaged name or a .json path)."""
    if name == "paper":
        return list(PAPER)
    if name == "all":
        return [*PAPER, *SWEEPS]
    if name.endswith(".json") or name in available():
        return [name]
    raise ScenarioError(name, "--scenario",
                        f"unknown scenario; use paper, all, a .json file or one of "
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


def load_scenario(name: str, _chain: tuple[str, ...] = ()) -> Scenario:
    """Reads and validates a scenario.

    Args:
        name: a packaged scenario name (``paper-cos``) or a path ending in ``.json``.

    Returns:
        The scenario, with ``extends`` resolved.

    Raises:
        ScenarioError: the file is missing, not JSON, or a key or value is invalid.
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
    settings.update({k: v for k, v in data.items() if k != "extends"})
    if "model" in data:  # resolved against the file that names it, not a parent it extends
        settings["model"] = str(_model_path(path, data["model"]))
    stem = Path(str(path)).name.removesuffix(".json")
    _validate(path, settings)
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
    out = [("Kd", s.get("Kd"), True), ("Lambda", s.get("Lambda"), True)]
    if s.get("tau_max") is not None:
        out.append(("tau_max", s["tau_max"], True))
    out.append(("trajectory.amplitude", tr.get("amplitude"), False))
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
    for key in ("Kd", "Lambda"):
        _vec3(path, key, s[key], n)
    for key, zero in (("rho0", True), ("eps0", False), ("eps_k", False), ("eps_min", True),
                      ("q_limit", False), ("dq_limit", False)):
        if key in s:
            _num(path, key, s[key], allow_zero=zero)
    if s.get("eps_min", EPS_MIN) > s.get("eps0", 1.0):
        raise ScenarioError(path, "eps_min", "must not exceed eps0")
    if s.get("tau_max") is not None:
        _vec3(path, "tau_max", s["tau_max"], n)
    p = _keys(path, "payload", s.get("payload", {}), {"mass", "point"})
    if "mass" in p:
        _num(path, "payload.mass", p["mass"], allow_zero=True)
    if "point" in p:
        _vec3(path, "payload.point", p["point"], 3, positive=False)
    tr = _keys(path, "trajectory", s["trajectory"], {"kind", "amplitude", "omega", "offset"})
    if tr.get("kind") not in ("cos", "sin"):
        raise ScenarioError(path, "trajectory.kind", f"{tr.get('kind')!r}: use cos or sin")
    _vec3(path, "trajectory.amplitude", tr.get("amplitude"), n, positive=False)
    _num(path, "trajectory.omega", tr.get("omega", 1.0))
    _vec3(path, "trajectory.offset", tr.get("offset", 0.0), n, positive=False)
    init = s.get("initial", "on-trajectory")
    if isinstance(init, dict):
        _keys(path, "initial", init, {"q", "dq"})
        for k in ("q", "dq"):
            _vec3(path, f"initial.{k}", init.get(k, 0.0), n, positive=False)
    elif init not in ("on-trajectory", "rest-at-zero"):
        raise ScenarioError(path, "initial", f"{init!r}: use on-trajectory, rest-at-zero or "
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


_MODEL_HINT = ("must name a generated folder (relative to the scenario file) or a packaged "
               "robot such as arm3")


def _model_path(path: object, model: object) -> Path:
    """A scenario's ``model``: a folder relative to the scenario file, or a packaged robot.

    A name without a ``/`` that is no folder beside the scenario (``arm3``) names a robot
    shipped with armdyn (:func:`armdyn.packaged.packaged_robots`).
    """
    from ..packaged import packaged_generated, packaged_robots

    if not isinstance(model, str) or not model:
        raise ScenarioError(path, "model", _MODEL_HINT)
    candidate = Path(model)
    if not candidate.is_absolute():
        candidate = Path(str(path)).resolve().parent / model
    if "/" not in model and not candidate.exists() and model in packaged_robots():
        return packaged_generated(model)
    if not (candidate / "manifest.json").is_file():
        raise ScenarioError(path, "model", f"{model!r}: no generated folder at {candidate}; "
                            "derive one with `armdyn derive URDF --out DIR` and give its "
                            "DIR/NAME relative to the scenario file, or name a packaged "
                            f"robot ({', '.join(packaged_robots())})")
    return candidate


def _run_config(sc: Scenario, model: CompiledModel, ctrl: dict, override: dict) -> RunConfig:
    s = {**sc.settings, **override}
    n = model.nv
    tr = s["trajectory"]
    traj = Sinusoids.paper(tr["kind"], 1.0, n, float(tr.get("omega", 1.0)))
    traj = Sinusoids(np.broadcast_to(np.asarray(tr.get("offset", 0.0), float), (n,)).copy(),
                     np.broadcast_to(np.asarray(tr["amplitude"], float), (n,)).copy(),
                     traj.w, traj.phi)
    init = s.get("initial", "on-trajectory")
    if init == "on-trajectory":
        q0, dq0 = traj(0.0)[0], np.zeros(n)
    elif init == "rest-at-zero":
        q0, dq0 = np.zeros(n), np.zeros(n)
    else:
        q0 = np.broadcast_to(np.asarray(init.get("q", 0.0), float), (n,)).copy()
        dq0 = np.broadcast_to(np.asarray(init.get("dq", 0.0), float), (n,)).copy()
    pay = s.get("payload", {})
    theta = loaded_theta(model, float(pay.get("mass", 0.0)), pay.get("point", (1.0, 0.0, 0.0)))
    noise = s.get("noise", {})
    fixed = ctrl["name"] == "fixed"
    name = "robust" if ctrl["name"] in ROBUST_NAMES else ctrl["name"]
    gamma: float | np.ndarray = 0.0
    if name == "slotine-li":
        g = ctrl["gamma"]
        gamma = (np.asarray(g, float) if isinstance(g, list)
                 else scaled_gamma(model, traj, float(s["t_end"]), float(g)))
    return RunConfig(
        model=model, theta_true=theta, theta0=model.theta.copy(), traj=traj,
        t_end=float(s["t_end"]), dt=float(s["dt"]), substeps=int(s.get("substeps", 1)),
        controller=name, gamma=gamma, q0=q0, dq0=dq0,
        Kd=np.asarray(_vec3(sc.path, "Kd", s["Kd"], n)),
        Lam=np.asarray(_vec3(sc.path, "Lambda", s["Lambda"], n)),
        rho0=float(s.get("rho0", 0.0)), eps0=float(s.get("eps0", 1.0)),
        eps_k=float(s.get("eps_k", 1.0)), eps_min=float(s.get("eps_min", EPS_MIN)),
        gain="fixed" if fixed else "fuzzy", L=float(ctrl.get("L", 1.0)),
        fuzzy=FuzzyConfig(**ctrl.get("fuzzy", {})),
        tau_max=None if s.get("tau_max") is None else np.asarray(
            _vec3(sc.path, "tau_max", s["tau_max"], n)),
        noise_q=float(noise.get("q", 0.0)), noise_dq=float(noise.get("dq", 0.0)),
        seed=int(noise.get("seed", 0)), q_limit=float(s.get("q_limit", 10.0)),
        dq_limit=float(s.get("dq_limit", 100.0)), label=f"{sc.name}/{ctrl['name']}")


def runs(sc: Scenario, model: CompiledModel | None = None) -> list[RunSpec]:
    """The runs of a scenario, in a fixed order (controllers, then sweep values).

    Args:
        sc: the scenario.
        model: the generated model; default: load the scenario's ``model`` folder.

    Raises:
        ScenarioError: the model's joint count does not match the scenario's vectors.
    """
    if model is None:
        model = load(sc.settings["model"])
    for key, value, positive in _joint_vectors(sc.settings):
        _vec3(sc.path, key, value, model.nv, positive=positive)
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
                               None, _run_config(sc, model, ctrl, {})))
            continue
        for v in sw["values"]:
            v = float(v)
            if sw["key"] == "L":
                c, over = {**ctrl, "L": v}, {}
            elif sw["key"] == "payload":
                c, over = ctrl, {"payload": {**sc.settings.get("payload", {}), "mass": v}}
            else:
                c, over = ctrl, {"eps_min": v}
            cfg = _run_config(sc, model, c, over)
            out.append(RunSpec(sc.name, ctrl["name"], cfg.L if L is not None else None,
                               sw["key"], v, cfg))
    return out
