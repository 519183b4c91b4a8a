"""The control laws' names: a scenario's (:data:`ControllerName`) and the C loop's
(:data:`Controller` with :data:`GainSource`), and the one map between them (:func:`loop_law`).

A scenario names Spong's law by its adaptation gain (``fixed`` or ``fuzzy`` L) and each
baseline by itself (docs/controller.md); a :class:`sim.config.RunConfig` says ``robust``
for Spong's law, with the gain apart, in the order of simloop.h's ARMDYN_CTRL_* and
ARMDYN_GAIN_*.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Literal, get_args

ControllerName = Literal["fixed", "fuzzy", "slotine-li", "computed-torque", "pd-gravity"]
"""A scenario's law: Spong's law with a fixed or fuzzy L, or a baseline."""
Controller = Literal["none", "robust", "slotine-li", "computed-torque", "pd-gravity"]
"""A run's law (``RunConfig.controller``), in the order of simloop.h's ARMDYN_CTRL_*:
``none``: tau = 0 (free motion); ``robust``: Spong's law (Eq. 7, 9, 10); ``slotine-li``:
Slotine-Li adaptive control; ``computed-torque`` and ``pd-gravity``: the non-adaptive
baselines with theta0 (docs/controller.md, "Baselines")."""
GainSource = Literal["fixed", "fuzzy"]
"""Spong's adaptation gain L (``RunConfig.gain``), in the order of ARMDYN_GAIN_*: a constant,
or the fuzzy controller of Table 1."""

CONTROLLER_NAMES: tuple[ControllerName, ...] = get_args(ControllerName)
"""Scenario law names, in the order scenarios list them."""
ROBUST_NAMES: tuple[ControllerName, ...] = ("fixed", "fuzzy")
"""The scenario names of Spong's law (the laws with L, rho_hat and eps)."""
CONTROLLERS: tuple[Controller, ...] = get_args(Controller)
GAINS: tuple[GainSource, ...] = get_args(GainSource)

LOOP_LAWS: Mapping[ControllerName, tuple[Controller, GainSource]] = {
    "fixed": ("robust", "fixed"),
    "fuzzy": ("robust", "fuzzy"),
    # the baselines adapt no L: their gain source is unused (kept as it always was)
    "slotine-li": ("slotine-li", "fuzzy"),
    "computed-torque": ("computed-torque", "fuzzy"),
    "pd-gravity": ("pd-gravity", "fuzzy"),
}
"""Per scenario law: (RunConfig.controller, RunConfig.gain)."""


def loop_law(name: ControllerName) -> tuple[Controller, GainSource]:
    """The run's (controller, gain source) of scenario law ``name``."""
    return LOOP_LAWS[name]
