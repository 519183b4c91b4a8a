"""The typed choices of a derivation and their checks, shared by Python and the CLI.

Each choice is a ``Literal`` alias (for type checkers) with the tuple of its values (for
the checks); a wrong value from Python raises the same one-line :class:`OptionError` the
command line gives, naming the option, the value and the choices.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Literal, get_args

from .errors import OptionError

ParamsKind = Literal["standard", "base"]
"""``standard``: 10 per body, Pinocchio's order; ``base``: the identifiable combinations."""
FrictionKind = Literal["viscous", "coulomb", "armature"]
"""Joint-space columns per joint: friction f_v q̇ and f_c tanh(q̇ / W) (or sign), and
armature I_a a (reflected rotor inertia: adds I_a to M's diagonal, like Pinocchio's
``model.armature``)."""
InertiaCheck = Literal["strict", "warn"]
"""``strict`` refuses link inertias no rigid body has; ``warn`` keeps them with a warning."""
RootKind = Literal["fixed", "free-flyer"]
"""``fixed``: the URDF's root link is the world; ``free-flyer``: it floats (6 dof)."""
RegressorForm = Literal["auto", "unrolled", "loops"]
"""How ``NAME_regressor`` is emitted: ``unrolled`` straight-line code; ``loops`` a C loop over
the tree's (ancestor, body) pairs (:mod:`derive.regressor_loops`; not with coupled mimic
joints); ``auto`` loops where the unrolled code would be too large for the instruction cache."""
MimicKind = Literal["independent", "couple"]
"""``independent``: a ``<mimic>`` joint keeps its own coordinate (with a warning);
``couple``: it follows its leader, q_f = m q_l + o, and only the leaders are coordinates."""

PARAMS_KINDS: tuple[str, ...] = get_args(ParamsKind)
FRICTION_KINDS: tuple[str, ...] = get_args(FrictionKind)
INERTIA_CHECKS: tuple[str, ...] = get_args(InertiaCheck)
ROOT_KINDS: tuple[str, ...] = get_args(RootKind)
MIMIC_KINDS: tuple[str, ...] = get_args(MimicKind)
REGRESSOR_FORMS: tuple[str, ...] = get_args(RegressorForm)


def _choices(values: tuple[str, ...]) -> str:
    return ", ".join(values[:-1]) + " or " + values[-1]


def check_choice(value: object, choices: tuple[str, ...], option: str) -> str:
    """``value`` if it is one of ``choices``, else an OptionError naming them."""
    if value not in choices:
        raise OptionError(option, value, f"choose {_choices(choices)}")
    return value  # type: ignore[return-value]


def check_params(value: object, option: str = "params") -> ParamsKind:
    """``value`` if it is a :data:`ParamsKind`.

    Raises:
        OptionError: naming ``option``, the value and the choices.
    """
    return check_choice(value, PARAMS_KINDS, option)  # type: ignore[return-value]


def check_inertia(value: object, option: str = "inertia") -> InertiaCheck:
    """``value`` if it is an :data:`InertiaCheck`.

    Raises:
        OptionError: naming ``option``, the value and the choices.
    """
    return check_choice(value, INERTIA_CHECKS, option)  # type: ignore[return-value]


def check_root(value: object, option: str = "root") -> RootKind:
    """``value`` if it is a :data:`RootKind`.

    Raises:
        OptionError: naming ``option``, the value and the choices.
    """
    return check_choice(value, ROOT_KINDS, option)  # type: ignore[return-value]


def check_mimic(value: object, option: str = "mimic") -> MimicKind:
    """``value`` if it is a :data:`MimicKind`.

    Raises:
        OptionError: naming ``option``, the value and the choices.
    """
    return check_choice(value, MIMIC_KINDS, option)  # type: ignore[return-value]


def check_regressor_form(value: object, option: str = "regressor_form") -> RegressorForm:
    """``value`` if it is a :data:`RegressorForm`.

    Raises:
        OptionError: naming ``option``, the value and the choices.
    """
    return check_choice(value, REGRESSOR_FORMS, option)  # type: ignore[return-value]


def check_friction(kinds: Iterable[str], option: str = "friction") -> tuple[FrictionKind, ...]:
    """``kinds`` as a tuple of distinct :data:`FrictionKind` values.

    Args:
        kinds: e.g. ``("viscous", "coulomb")``; a bare string is refused (it would iterate
            over its letters).
        option: the name the error gives the option.

    Raises:
        OptionError: a bare string, an unknown kind or a kind named twice.
    """
    if isinstance(kinds, str):
        raise OptionError(option, kinds, "give a tuple of kinds, e.g. ('viscous', 'coulomb')")
    try:
        kinds = tuple(kinds)
    except TypeError as err:
        raise OptionError(option, kinds, "give a tuple of kinds from "
                          f"{_choices(FRICTION_KINDS)}") from err
    shown = ",".join(map(str, kinds))
    for kind in kinds:
        if kind not in FRICTION_KINDS:
            raise OptionError(option, shown, f"{kind!r} is no friction kind; give kinds from "
                              f"{_choices(FRICTION_KINDS)}")
    if len(set(kinds)) != len(kinds):
        raise OptionError(option, shown, "name each kind once")
    return kinds  # type: ignore[return-value]


def check_coulomb_width(value: object, option: str = "coulomb_width") -> float:
    """``value`` as a float if it is finite and >= 0 (rad/s or m/s; 0: exact sign).

    Raises:
        OptionError: not a number, non-finite or negative.
    """
    try:
        width = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as err:
        raise OptionError(option, value, "give a finite width >= 0 (0: exact sign)") from err
    if isinstance(value, bool) or not (math.isfinite(width) and width >= 0):
        raise OptionError(option, value, "give a finite width >= 0 (0: exact sign)")
    return width


def check_flag(value: object, option: str) -> bool:
    """``value`` if it is a bool (not 0/1 or a string, which would hide a mistake).

    Raises:
        OptionError: naming ``option`` and the value.
    """
    if not isinstance(value, bool):
        raise OptionError(option, value, "give True or False")
    return value
