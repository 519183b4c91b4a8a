"""A run's settings as a law's parameters: the one map from :class:`sim.config.RunConfig`
(the simulator's robot-aware derivation, or the paper's numbers) to the fields of
:mod:`controller.law_spec`, used by the simulator and by ``armdyn controller`` alike."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..derive.errors import OptionError
from .law_spec import AXES_MODES, KdForm, LawName, LawSpec, Structure

if TYPE_CHECKING:
    from ..sim.config import RunConfig


def run_law(cfg: RunConfig) -> tuple[LawName, Structure]:
    """The law and generation-time structure a run needs.

    Raises:
        OptionError: the run has no law (``controller`` = ``none``).
    """
    name: LawName
    if cfg.controller == "robust":
        name = "fuzzy" if cfg.gain == "fuzzy" else "fixed"
    elif cfg.controller in ("slotine-li", "computed-torque", "pd-gravity"):
        name = cfg.controller
    else:
        raise OptionError("controller", cfg.controller, "free motion has no control law")
    if name == "computed-torque":
        return name, Structure()
    kd_form: KdForm = "mass" if cfg.kd_mass > 0.0 else "constant"
    guard = name in ("fixed", "fuzzy") and cfg.layer_room > 0.0
    if name != "fuzzy":
        return name, Structure(kd_form=kd_form, layer_guard=guard)
    axes = cfg.fuzzy.axes
    if axes not in AXES_MODES:
        raise OptionError("axes", axes, f"use one of {', '.join(AXES_MODES)}")
    return name, Structure(kd_form=kd_form, layer_guard=guard, fuzzy_axes=axes)


def run_params(spec: LawSpec, cfg: RunConfig) -> dict[str, np.ndarray]:
    """The values of every field of ``spec`` for run ``cfg``, each flat (row-major).

    ``tau_max`` is +inf where the run has no limit. The fuzzy rule table is
    :func:`fuzzy_rules`.
    """
    n, p = spec.n, spec.p
    f = cfg.fuzzy
    gamma = np.broadcast_to(np.asarray(cfg.gamma, float), (p,))
    tau_max = np.full(n, math.inf) if cfg.tau_max is None else cfg.vec("tau_max")
    values: dict[str, object] = {
        "theta0": cfg.theta0,
        "Lam": cfg.vec("Lam"),
        "tau_max": tau_max,
        "Kd": cfg.kd_matrix(),
        "kd_mass": cfg.kd_mass,
        "dt": cfg.dt,
        "rho0": cfg.rho0,
        "eps0": cfg.eps0,
        "eps_k": cfg.eps_k,
        "eps_min": cfg.eps_min,
        "layer_room": cfg.layer_room,
        "L": cfg.L,
        "e_max": f.e_max,
        "de_max": f.de_max,
        "f_lam": f.lam,
        "L_min": f.L_min,
        "L_max": f.L_max,
        "gamma": gamma,
    }
    out = {}
    for field in spec.fields:
        v = np.ascontiguousarray(np.asarray(values[field.name], float).ravel())
        if v.size != field.size(n, p):
            raise OptionError(
                f"{cfg.label}: {field.name}", v.size, f"must have {field.size(n, p)} entries"
            )
        out[field.name] = v
    return out


def fuzzy_rules() -> list[list[int]]:
    """Table 1's rule table: output set index per (x1 set, x2 set)."""
    from ..sim.fuzzy import RULES

    return [list(row) for row in RULES]
