"""Scenarios as data: ``sim/scenarios/NAME.json`` -> validated runs (:class:`RunSpec`).

A scenario file holds the settings of one experiment (see docs/controller.md and the files
themselves); ``"extends": "OTHER"`` starts from another scenario's settings and overrides
top-level keys. ``"controllers"`` lists the laws to run with everything else equal, and an
optional ``"sweep": {"key": "L" | "payload" | "eps_min", "values": [...]}`` repeats the runs
over one setting (a law that does not use the swept setting runs once, for reference: an
L sweep varies the fixed-L law only, an eps_min sweep Spong's two laws only). The settings
are typed and checked by :mod:`sim.scenario_settings`; an invalid file raises
:class:`sim.errors.ScenarioError` naming the file and the key.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..derive.loader import CompiledModel, load
from .config import RunConfig
from .derived import Design, design, loaded
from .errors import ScenarioError
from .gamma import scaled_gamma
from .law_names import ROBUST_NAMES, ControllerName, loop_law
from .parse_settings import gamma_values, parse_settings, per_joint
from .scenario_names import ANY_ARM, ARMS, PAPER, SWEEPS, available
from .scenario_settings import (
    KEYS,
    ControllerSettings,
    GivenInitial,
    PerJoint,
    ScenarioSettings,
    SweepKey,
    SweepSettings,
)
from .tuning import layer_room

_EXCLUSIVE = ({"bandwidth_hz"}, {"Kd", "Lambda"})
"""Gains are derived from a bandwidth or given: a file that sets one drops the other it
inherits."""


@dataclass(frozen=True)
class Scenario:
    """A validated scenario file.

    Attributes:
        name: the file's stem, e.g. ``paper-cos``.
        path: the file.
        settings: the merged JSON object (``extends`` resolved, ``model`` a generated
            folder), as a file would hold it.
        parsed: ``settings`` typed (parsed when the Scenario is made).
    """

    name: str
    path: str
    settings: dict[str, Any]
    parsed: ScenarioSettings = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "parsed", parse_settings(self.path, self.settings))

    @property
    def sweep(self) -> SweepSettings | None:
        """The sweep, or None."""
        return self.parsed.sweep


@dataclass(frozen=True)
class RunSpec:
    """One run of a scenario.

    Attributes:
        scenario: the scenario's name.
        controller: the scenario's law.
        L: the fixed gain, or None for the fuzzy law.
        sweep_key, sweep_value: the swept setting and its value, or None outside a sweep;
            an L sweep's fuzzy reference run has sweep_key "L" and sweep_value None (it has
            no single L).
        config: the run itself.
    """

    scenario: str
    controller: ControllerName
    L: float | None
    sweep_key: SweepKey | None
    sweep_value: float | None
    config: RunConfig = field(repr=False)

    @property
    def stem(self) -> str:
        """A file-name stem, unique within a scenario, e.g. ``sweep-L__fixed__L=0.3``."""
        parts = [self.scenario, self.controller]
        if self.sweep_value is not None:
            parts.append(f"{self.sweep_key}={self.sweep_value:g}")
        return "__".join(parts)


def resolve(name: str | None, model: str | None = None) -> list[str]:
    """Expands ``paper``, ``all`` and ``arms``; checks single names (packaged name or a
    .json path). With a ``model`` (``--model``), ``arms`` and no name at all are the
    robot-aware :data:`ANY_ARM` on it; without, no name is ``paper``."""
    if name is None:
        return [ANY_ARM] if model is not None else list(PAPER)
    if name == "paper":
        return list(PAPER)
    if name == "all":
        return [*PAPER, *SWEEPS]
    if name == "arms":
        return [ANY_ARM] if model is not None else list(ARMS)
    if name.endswith(".json") or name in available():
        return [name]
    raise ScenarioError(
        name,
        "--scenario",
        f"unknown scenario; use paper, all, arms, a .json file or one of {', '.join(available())}",
    )


def _read(name: str, where: str) -> tuple[Path | str, dict[str, Any]]:
    if name.endswith(".json"):
        path: Path | str = Path(name)
        try:
            text = Path(name).read_text(encoding="utf-8")
        except OSError as err:
            raise ScenarioError(name, "file", f"cannot be read ({err.strerror})") from err
    else:
        if name not in available():
            raise ScenarioError(
                where,
                "extends" if where != name else "--scenario",
                f"unknown scenario {name!r}; use one of {', '.join(available())}",
            )
        res = resources.files("armdyn.sim").joinpath("scenarios").joinpath(f"{name}.json")
        path, text = str(res), res.read_text(encoding="utf-8")
    try:
        data = json.loads(text)
    except ValueError as err:
        raise ScenarioError(path, "file", f"is not valid JSON ({err}); fix the syntax") from err
    if not isinstance(data, dict):
        raise ScenarioError(path, "file", "must hold a JSON object of settings")
    return path, data


def load_scenario(name: str, _chain: tuple[str, ...] = (), *, model: str | None = None) -> Scenario:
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
    from .models import locked_folder, model_folder

    path, data = _read(name, _chain[-1] if _chain else name)
    unknown = sorted(set(data) - KEYS)
    if unknown:
        raise ScenarioError(path, unknown[0], f"unknown key; allowed keys are {sorted(KEYS)}")
    settings: dict[str, Any] = {}
    if "extends" in data:
        parent = data["extends"]
        if not isinstance(parent, str):
            raise ScenarioError(path, "extends", "must be a scenario name")
        if parent in (*_chain, name):
            raise ScenarioError(path, "extends", f"{parent!r} extends itself (a cycle)")
        settings = {
            k: v
            for k, v in load_scenario(parent, (*_chain, str(path))).settings.items()
            if k not in ("description", "sweep")
        }
    for group in _EXCLUSIVE:
        if group & set(data):
            for other in _EXCLUSIVE:
                if other is not group and other & set(data):
                    raise ScenarioError(
                        path,
                        sorted(other & set(data))[0],
                        "give gains either as bandwidth_hz or as Kd and Lambda, not both",
                    )
                if other is not group:
                    settings = {k: v for k, v in settings.items() if k not in other}
    settings.update({k: v for k, v in data.items() if k != "extends"})
    if model is not None:
        settings["model"] = model
    stem = Path(str(path)).name.removesuffix(".json")
    lock = parse_settings(path, settings).lock  # every check, before the model is resolved
    if model is not None:  # the command line's, relative to the working folder
        settings["model"] = str(model_folder("--model", model, Path.cwd()))
    elif "model" in data:  # resolved against the file that names it, not a parent it extends
        settings["model"] = str(model_folder(path, data["model"]))
    if lock and (model is not None or "model" in data or "lock" in data):
        settings["model"] = str(locked_folder(Path(settings["model"]), lock, path))
    return Scenario(stem, str(path), settings)


def _joint_vectors(s: ScenarioSettings) -> list[tuple[str, PerJoint]]:
    """The per-joint settings of s that it gives: (key, value)."""
    tr, init = s.trajectory, s.initial
    out = [
        (k, v)
        for k, v in (
            ("Kd", s.Kd),
            ("Lambda", s.Lambda),
            ("tau_max", s.tau_max),
            ("trajectory.amplitude", tr.amplitude),
        )
        if v is not None
    ]
    if tr.offset != "middle":
        out.append(("trajectory.offset", tr.offset))
    if isinstance(init, GivenInitial):
        out += [("initial.q", init.q), ("initial.dq", init.dq)]
    return out


def _run_config(
    sc: Scenario, model: CompiledModel, ctrl: ControllerSettings, s: ScenarioSettings, d: Design
) -> RunConfig:
    """The run of law ``ctrl`` with settings ``s`` (the scenario's, or a sweep's point)."""
    theta, rho0, eps0, eps_min, record = loaded(sc.path, s, model, d)
    room = layer_room(d.loop, d.gains.Lam) if s.layer_guard else 0.0
    name, gain = loop_law(ctrl.name)
    gamma: float | np.ndarray = 0.0
    if name == "slotine-li":
        g = ctrl.gamma
        if g == "derived":  # loaded(): from the loop's gains and the payload's bound
            gamma = np.asarray(record["slotine_li_gamma"]["gamma"], float)
        elif isinstance(g, tuple):
            gamma = np.asarray(g, float)
        else:
            gamma = scaled_gamma(model, d.traj, s.t_end, float(g))
        gamma = ctrl.gamma_scale * np.asarray(gamma, float)
    return RunConfig(
        model=model,
        theta_true=theta,
        theta0=model.theta.copy(),
        traj=d.traj,
        t_end=s.t_end,
        dt=s.dt,
        substeps=s.substeps,
        integrator=s.integrator,
        controller=name,
        gamma=gamma,
        q0=d.q0,
        dq0=d.dq0,
        Kd=d.gains.Kd.copy(),
        kd_mass=d.gains.kd_mass,
        Lam=d.gains.Lam.copy(),
        rho0=rho0,
        eps0=eps0,
        eps_k=s.eps_k,
        eps_min=eps_min,
        layer_room=room,
        gain=gain,
        L=1.0 if ctrl.L is None else ctrl.L,
        fuzzy=ctrl.fuzzy,
        tau_max=None if s.tau_max is None else per_joint(sc.path, "tau_max", s.tau_max, model.nv),
        noise_q=s.noise.q,
        noise_dq=s.noise.dq,
        seed=s.noise.seed,
        q_limit=s.q_limit,
        dq_limit=s.dq_limit,
        label=f"{sc.name}/{ctrl.name}",
        derived={**d.record, **record, "layer_room": room},
    )


def _packaged(sc: Scenario) -> bool:
    """A scenario shipped with armdyn (its file is not the user's to edit)."""
    folder = str(resources.files("armdyn.sim").joinpath("scenarios"))
    return sc.path.startswith(folder)


def _swept(
    s: ScenarioSettings, ctrl: ControllerSettings, key: SweepKey, v: float
) -> tuple[ControllerSettings, ScenarioSettings]:
    """The law and the settings at sweep point ``key`` = ``v``."""
    if key == "L":
        return dataclasses.replace(ctrl, L=v), s
    if key == "payload":  # kg, in place of a mass_fraction
        return ctrl, dataclasses.replace(
            s, payload=dataclasses.replace(s.payload, mass=v, mass_fraction=None)
        )
    return ctrl, dataclasses.replace(s, eps_min=v)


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
    s = sc.parsed
    if model is None:
        model = load(s.model)
    if getattr(model, "root", "fixed") != "fixed":
        raise ScenarioError(
            sc.path,
            "model",
            f"{model.folder} has a free-flyer base; the "
            "simulator drives fixed-base arms: derive it without --root",
        )
    if getattr(model.manifest, "mimic", None) is not None:
        raise ScenarioError(
            sc.path,
            "model",
            f"{model.folder} couples mimic joints; the "
            "simulator maps one body per joint: derive it without --mimic",
        )
    for key, value in _joint_vectors(s):
        if isinstance(value, tuple) and len(value) != model.nv and _packaged(sc):
            raise ScenarioError(
                sc.path,
                key,
                f"{sc.name} is the paper's {len(value)}-joint arm only ({key} has "
                f"{len(value)} entries, {model.manifest.robot_name} has {model.nv} joints); "
                "for any arm use --scenario arms (settings derived from the robot)",
            )
        per_joint(sc.path, key, value, model.nv)
    d = design(sc.path, s, model)
    for i, c in enumerate(s.controllers):
        if c.name == "slotine-li":
            gamma_values(sc.path, f"controllers[{i}].gamma", c.gamma, model.n_params)
    out: list[RunSpec] = []
    sw = s.sweep
    for ctrl in s.controllers:
        L = ctrl.L if ctrl.name == "fixed" else None
        if (
            sw is None
            or (sw.key == "L" and ctrl.name != "fixed")
            or (sw.key == "eps_min" and ctrl.name not in ROBUST_NAMES)
        ):
            out.append(
                RunSpec(
                    sc.name,
                    ctrl.name,
                    L,
                    None if sw is None else sw.key,
                    None,
                    _run_config(sc, model, ctrl, s, d),
                )
            )
            continue
        for v in sw.values:
            cfg = _run_config(sc, model, *_swept(s, ctrl, sw.key, v), d)
            out.append(
                RunSpec(sc.name, ctrl.name, cfg.L if L is not None else None, sw.key, v, cfg)
            )
    return out
