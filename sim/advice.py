"""The fix a divergence diagnosis names, and that fix applied to the run.

Every :class:`sim.diagnose.Diagnosis` carries ``fix``: one change of scenario settings
(keys as a scenario file writes them) that the same sampled-stability check that found the
cause predicts to keep the run stable, with a margin (:data:`FIX_MARGIN`). A fix never
names a control period below :data:`sim.derived.DT_FLOOR`: where the stable dt would be
shorter, it names the gains instead. :func:`apply_fix` turns a run and a fix into the run
a scenario with that fix would give (tested on each forced divergence: the rerun finishes).

The keys: ``dt`` (s), ``bandwidth_hz`` (Hz; gains derived from a bandwidth scale with it),
``gain_scale`` (K_D and Λ given by hand, both scaled), ``Kd`` (K_D alone scaled, for the
laws whose Λ is not the problem), ``controllers[slotine-li].gamma`` (``"derived"``),
``controllers[slotine-li].gamma_scale``,
``layer_guard`` (true), ``tau_max`` (N m, per joint), ``q_limit`` (rad), ``dq_limit``
(rad/s).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from .config import RunConfig
from .tuning import layer_room, sampled_loop

FIX_MARGIN = 0.8
"""A fix's dt, gain or bandwidth is this share of the largest one the check finds stable
(the check is taken at the worst logged state; measured, the loop holds 10-30 % beyond)."""
GAMMA_KEY = "controllers[slotine-li].gamma_scale"
"""The fix key of Slotine-Li's Γ factor (``gamma_scale`` of its ``controllers`` entry)."""
GAMMA_SOURCE_KEY = "controllers[slotine-li].gamma"
"""The fix key of Slotine-Li's Γ itself (the fix names ``"derived"``)."""


def bandwidth_of(cfg: RunConfig) -> float | None:
    """The bandwidth (Hz) the run's gains were derived from, or None for given gains."""
    gains = (cfg.derived or {}).get("gains", {})
    return gains.get("bandwidth_hz") if gains.get("source") == "bandwidth_hz" else None


def _derived_gamma(cfg: RunConfig) -> np.ndarray:
    """Slotine-Li's Γ derived for the run's gains and payload
    (:func:`sim.gamma.derived_gamma`)."""
    from .gamma import derived_gamma
    from .payload import prior_uncertainty

    p = (cfg.derived or {})["payload"]
    sigma = prior_uncertainty(cfg.model, p["body_index"], p["mass"], p["point_in_body"])
    return derived_gamma(cfg.model, cfg.traj, cfg.t_end, cfg.gains, sigma)[0]


def gain_fix(cfg: RunConfig, scale: float) -> dict[str, Any]:
    """The fix that scales the sliding loop's gains (K_D, kd_mass and Λ) by ``scale``:
    ``bandwidth_hz`` when the gains come from one, else ``gain_scale``."""
    f = bandwidth_of(cfg)
    return {"gain_scale": scale} if f is None else {"bandwidth_hz": f * scale}


def describe(fix: Mapping[str, Any]) -> str:
    """The fix as a scenario-file fragment, e.g. ``"dt": 0.00025``."""

    def fmt(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            return f"{v:.3g}"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(fmt(x) for x in v) + "]"
        return str(v)

    return ", ".join(f'"{k}": {fmt(v)}' for k, v in fix.items())


def apply_fix(cfg: RunConfig, fix: Mapping[str, Any]) -> RunConfig:
    """The run ``cfg`` with ``fix`` applied as a scenario would apply it.

    ``dt`` keeps the horizon; ``bandwidth_hz`` and ``gain_scale`` scale K_D, kd_mass and Λ
    together, ``Kd`` scales K_D alone; ``layer_guard`` derives the guard's room from the
    run's gains (:func:`sim.tuning.layer_room`), which a gain change re-derives too.

    Raises:
        KeyError: a key is none of the module's.
    """
    kw: dict[str, Any] = {}
    scale_k = scale_l = 1.0
    derived = dict(cfg.derived or {})
    for key, value in fix.items():
        if key == "dt":
            kw["dt"] = float(value)
        elif key == "bandwidth_hz":
            f = bandwidth_of(cfg)
            if f is None:
                raise KeyError(f"{key}: the run's gains do not come from a bandwidth")
            scale_k = scale_l = float(value) / f
            derived["gains"] = {**derived["gains"], "bandwidth_hz": float(value)}
            kw["derived"] = derived
        elif key == "gain_scale":
            scale_k = scale_l = float(value)
        elif key == "Kd":
            scale_k = float(value)
        elif key == GAMMA_KEY:
            kw["gamma"] = float(value) * np.asarray(kw.get("gamma", cfg.gamma), float)
        elif key == GAMMA_SOURCE_KEY and value == "derived":
            kw["gamma"] = _derived_gamma(cfg)
        elif key in ("tau_max", "q_limit", "dq_limit"):
            kw[key] = np.asarray(value, float) if key == "tau_max" else float(value)
        elif key != "layer_guard":
            raise KeyError(key)
    if scale_k != 1.0 or scale_l != 1.0:
        g = cfg.gains.scaled(scale_k, scale_l)
        kw.update(Kd=g.Kd, kd_mass=g.kd_mass, Lam=g.Lam)
    out = dataclasses.replace(cfg, **kw)
    if fix.get("layer_guard") or (cfg.layer_room > 0.0 and kw):
        loop = sampled_loop(out.model, out.gains, out.dt, out.traj, out.t_end, out.q0)
        out = dataclasses.replace(out, layer_room=layer_room(loop, out.vec("Lam")))
    return out
