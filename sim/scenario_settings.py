"""A scenario's settings, typed: :class:`ScenarioSettings` and the dataclasses of its
nested objects.

The keys of a scenario file are the fields of these dataclasses (docs/controller.md, the
files themselves); a key a file leaves out takes the field's default, here and nowhere
else. :func:`sim.parse_settings.parse_settings` makes them from a file's JSON object.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Literal, get_args

from .config import EPS_MIN, Integrator
from .fuzzy import FuzzyConfig
from .law_names import ControllerName
from .tuning import KdForm

PerJoint = float | tuple[float, ...]
"""A per-joint setting: one value for every joint, or one entry per joint."""
TrajectoryKind = Literal["cos", "sin"]
InitialName = Literal["on-trajectory", "matched", "rest-at-zero"]
"""At rest at q_d(0); at q_d(0) with q̇_d(0); at rest at q = 0."""
SweepKey = Literal["L", "payload", "eps_min"]
"""The settings a sweep may vary: the fixed law's L, the payload's mass (kg), eps_min."""
INITIAL: tuple[InitialName, ...] = get_args(InitialName)
SWEEP_KEYS: tuple[SweepKey, ...] = get_args(SweepKey)


@dataclass(frozen=True)
class PayloadSettings:
    """The unknown payload (``payload``); none by default.

    Attributes:
        mass: kg (used without mass_fraction).
        mass_fraction: the mass as a fraction of the robot's moving mass, or None.
        link: the URDF link carrying it; ``"tip"`` (or None) for the chain's tip, the last
            link fixed to the tool's body (:func:`sim.payload.tip_link`).
        point: its centre of mass in the link's frame, m.
        inertia: [ixx, ixy, ixz, iyy, iyz, izz] about its centre, kg m², or None (a point).
    """

    mass: float = 0.0
    mass_fraction: float | None = None
    link: str | None = None
    point: tuple[float, ...] = (0.0, 0.0, 0.0)
    inertia: tuple[float, ...] | None = None


@dataclass(frozen=True)
class TrajectorySettings:
    """The reference sinusoids (``trajectory``): given amplitudes, or a fraction of each
    joint's range (``fraction``; :func:`sim.tuning.reference_from_limits`).

    Attributes:
        kind: cos or sin.
        omega: rad/s.
        amplitude: rad, or None with ``fraction``.
        offset: rad, or ``"middle"`` (the middle of each range; the default with
            ``fraction``, 0 without).
        fraction: of each joint's half range, in (0, 1], or None.
        velocity_fraction: of each joint's velocity limit, in (0, 1] (with ``fraction``).
        hold: joints the reference keeps at their offset (with ``fraction``).
    """

    kind: TrajectoryKind
    omega: float = 1.0
    amplitude: PerJoint | None = None
    offset: PerJoint | Literal["middle"] = 0.0
    fraction: float | None = None
    velocity_fraction: float = 0.5
    hold: tuple[str, ...] = ()


@dataclass(frozen=True)
class GivenInitial:
    """An initial state given as numbers (``initial: {"q": ..., "dq": ...}``), rad, rad/s."""

    q: PerJoint = 0.0
    dq: PerJoint = 0.0


@dataclass(frozen=True)
class NoiseSettings:
    """Measurement noise (``noise``): standard deviations of q (rad) and q̇ (rad/s), seed."""

    q: float = 0.0
    dq: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class ControllerSettings:
    """One law of ``controllers``.

    Attributes:
        name: the law.
        L: the fixed law's adaptation gain (``fixed`` only), else None.
        fuzzy: the fuzzy law's configuration (default FuzzyConfig() for every law).
        gamma: Slotine-Li's stiffness, N m/rad, one gain per parameter, or ``"derived"``
            (:func:`sim.gamma.derived_gamma`; given for
            ``slotine-li`` only; 0 for the others, which do not use it).
        gamma_scale: a factor on Slotine-Li's Γ, whichever way it is given (the fix a
            diagnosis names when θ̂ drifts, :mod:`sim.advice`); 1 by default.
    """

    name: ControllerName
    L: float | None = None
    fuzzy: FuzzyConfig = field(default_factory=FuzzyConfig)
    gamma: float | tuple[float, ...] | Literal["derived"] = 0.0
    gamma_scale: float = 1.0


@dataclass(frozen=True)
class SweepSettings:
    """``sweep``: the runs repeated over ``values`` of setting ``key``."""

    key: SweepKey
    values: tuple[float, ...]


@dataclass(frozen=True)
class ScenarioSettings:
    """The settings of one scenario, ``extends`` resolved (:func:`sim.scenario.load_scenario`).

    Attributes:
        model: the generated folder (once loaded; in a file, a folder, a URDF or a robot).
        trajectory: the reference.
        t_end: horizon, s.
        dt: control period, s.
        controllers: the laws, run with everything else equal.
        description: one line for the figures' titles, or None.
        payload: the unknown payload.
        initial: the initial state: named, or given.
        substeps: integrator steps per control period.
        integrator: the plant's integrator.
        save_every: keep every k-th sample in the .npz files (and the last).
        Kd, Lambda: the gains, N m s/rad and 1/s, or None with ``bandwidth_hz``.
        bandwidth_hz: derive Kd and Lambda from M(q0) (:func:`sim.tuning.bandwidth_gains`)
            at this bandwidth, Hz (capped where the sampled loop would lose its margin), or
            ``"derived"`` (the bandwidth from dt, :func:`sim.derived.design`), or None.
        kd_form: how K_D follows from the bandwidth (:data:`sim.tuning.KdForm`).
        rho0: initial bound estimate (θ units), or ``"bound"`` (the payload's true bound).
        eps0: initial boundary layer, W.
        eps_k: decay rate of eps, 1/s.
        eps_min: floor of eps, W, or ``"derived"`` (:func:`sim.derived.loaded`).
        tau_max: torque limits, N m, or None.
        noise: the measurement noise.
        q_limit, dq_limit: a run beyond these (rad, rad/s) has diverged.
        lock: joints made fixed at q = 0 (:func:`sim.models.locked_folder`).
        layer_guard: floor eps at each sample so the layer's gain keeps the sampled loop
            stable (:func:`sim.tuning.layer_room`).
        sweep: the sweep, or None.
    """

    model: str
    trajectory: TrajectorySettings
    t_end: float
    dt: float
    controllers: tuple[ControllerSettings, ...]
    description: str | None = None
    payload: PayloadSettings = field(default_factory=PayloadSettings)
    initial: InitialName | GivenInitial = "on-trajectory"
    substeps: int = 1
    integrator: Integrator = "rk4"
    save_every: int = 1
    Kd: PerJoint | None = None
    Lambda: PerJoint | None = None
    bandwidth_hz: float | Literal["derived"] | None = None
    kd_form: KdForm = "mass-matrix"
    rho0: float | Literal["bound"] = 0.0
    eps0: float = 1.0
    eps_k: float = 1.0
    eps_min: float | Literal["derived"] = EPS_MIN
    tau_max: PerJoint | None = None
    noise: NoiseSettings = field(default_factory=NoiseSettings)
    q_limit: float = 10.0
    dq_limit: float = 100.0
    lock: tuple[str, ...] = ()
    layer_guard: bool = False
    sweep: SweepSettings | None = None


def key_names(cls: type) -> set[str]:
    """The keys of a settings object: the fields of its dataclass."""
    return {f.name for f in fields(cls)}


KEYS = key_names(ScenarioSettings) | {"extends"}
"""The top-level keys of a scenario file."""
