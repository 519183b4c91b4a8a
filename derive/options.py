"""The typed choices of a derivation and their checks, shared by Python and the CLI.

Each choice is a ``Literal`` alias (for type checkers) with the tuple of its values (for
the checks); a wrong value from Python raises the same one-line :class:`OptionError` the
command line gives, naming the option, the value and the choices.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Literal, SupportsFloat, SupportsIndex, TypeVar, get_args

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

COULOMB_WIDTH = 0.01
"""Default width (rad/s or m/s) of the smooth Coulomb sign tanh(q̇ / width); 0 is exact sign."""

PARAMS_KINDS: tuple[ParamsKind, ...] = get_args(ParamsKind)
FRICTION_KINDS: tuple[FrictionKind, ...] = get_args(FrictionKind)
INERTIA_CHECKS: tuple[InertiaCheck, ...] = get_args(InertiaCheck)
ROOT_KINDS: tuple[RootKind, ...] = get_args(RootKind)
MIMIC_KINDS: tuple[MimicKind, ...] = get_args(MimicKind)
REGRESSOR_FORMS: tuple[RegressorForm, ...] = get_args(RegressorForm)

_Choice = TypeVar("_Choice", bound=str)


def _choices(values: tuple[str, ...]) -> str:
    return ", ".join(values[:-1]) + " or " + values[-1]


def check_choice(value: object, choices: tuple[_Choice, ...], option: str) -> _Choice:
    """``value`` (as the equal choice) if it is one of ``choices``, else an OptionError
    naming them."""
    for choice in choices:
        if value == choice:
            return choice
    raise OptionError(option, value, f"choose {_choices(choices)}")


def check_params(value: object, option: str = "params") -> ParamsKind:
    """``value`` if it is a :data:`ParamsKind`.

    Raises:
        OptionError: naming ``option``, the value and the choices.
    """
    return check_choice(value, PARAMS_KINDS, option)


def check_inertia(value: object, option: str = "inertia") -> InertiaCheck:
    """``value`` if it is an :data:`InertiaCheck`.

    Raises:
        OptionError: naming ``option``, the value and the choices.
    """
    return check_choice(value, INERTIA_CHECKS, option)


def check_root(value: object, option: str = "root") -> RootKind:
    """``value`` if it is a :data:`RootKind`.

    Raises:
        OptionError: naming ``option``, the value and the choices.
    """
    return check_choice(value, ROOT_KINDS, option)


def check_mimic(value: object, option: str = "mimic") -> MimicKind:
    """``value`` if it is a :data:`MimicKind`.

    Raises:
        OptionError: naming ``option``, the value and the choices.
    """
    return check_choice(value, MIMIC_KINDS, option)


def check_regressor_form(value: object, option: str = "regressor_form") -> RegressorForm:
    """``value`` if it is a :data:`RegressorForm`.

    Raises:
        OptionError: naming ``option``, the value and the choices.
    """
    return check_choice(value, REGRESSOR_FORMS, option)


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
        raise OptionError(
            option, kinds, f"give a tuple of kinds from {_choices(FRICTION_KINDS)}"
        ) from err
    shown = ",".join(map(str, kinds))
    checked: list[FrictionKind] = []
    for kind in kinds:
        if kind not in FRICTION_KINDS:
            raise OptionError(
                option,
                shown,
                f"{kind!r} is no friction kind; give kinds from {_choices(FRICTION_KINDS)}",
            )
        checked.append(kind)
    if len(set(checked)) != len(checked):
        raise OptionError(option, shown, "name each kind once")
    return tuple(checked)


def check_coulomb_width(value: object, option: str = "coulomb_width") -> float:
    """``value`` as a float if it is finite and >= 0 (rad/s or m/s; 0: exact sign).

    Raises:
        OptionError: not a number, non-finite or negative.
    """
    try:
        if not isinstance(value, (SupportsFloat, SupportsIndex, str, bytes, bytearray)):
            raise TypeError(f"{type(value).__name__} is not a number")
        width = float(value)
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


@dataclass(frozen=True)
class DeriveOptions:
    """What the generated regressor contains.

    Attributes:
        params: ``standard`` (10 per body, Pinocchio's order) or ``base`` (minimal).
        friction: friction kinds appended per joint, from ``viscous``, ``coulomb``.
        coulomb_width: width in rad/s (or m/s) of the smooth sign tanh(q̇ / width) of the
            Coulomb columns; 0 gives the exact sign.
        inertia: ``strict`` rejects physically impossible link inertias, ``warn`` keeps
            them with a warning (see :func:`derive.tree.load_tree`).
        derivatives: also generate the registry's derivative entry points
            (:func:`derive.entry_points.derivative_keys`; exact: CasADi's AD of τ or the
            structured recursion of :mod:`derive.torque_jacobians`, whichever is smaller);
            they multiply the compile time (docs/performance.md), so they are asked for.
        strict_urdf: reject every misspelled, misplaced and repeated URDF element instead
            of noting it. A reading option, not a property of the model: it is left out of
            :meth:`as_dict` and :meth:`command_flags`, so it never changes generated files.
        lenient_urdf: only warn about a near-miss of an element that decides the dynamics
            (``<axsi>``), an error by default; a reading option like ``strict_urdf``.
        root: ``fixed`` (the URDF's root link is the world) or ``free-flyer`` (it floats:
            nq = n + 7, nv = n + 6, Pinocchio's ``JointModelFreeFlyer``; docs/derive.md,
            "Floating base"). Not with ``derivatives`` yet.
        mimic: ``independent`` (a ``<mimic>`` joint keeps its own coordinate, with a
            warning) or ``couple`` (it follows its leader, q_f = m q_l + o: the entry points
            take the independent joints only; docs/derive.md, "Mimic joints"). Not with
            ``root`` free-flyer yet. Recorded (as_dict, command_flags) only when ``couple``,
            so that a default folder's files do not change.
        regressor_form: ``auto`` (default), ``unrolled`` or ``loops``: how
            ``NAME_regressor`` is emitted (:mod:`derive.regressor_loops`; docs/performance.md,
            "Regressor loops"). Recorded only when not ``auto``.
    """

    params: ParamsKind = "standard"
    friction: tuple[FrictionKind, ...] = ()
    coulomb_width: float = COULOMB_WIDTH
    inertia: InertiaCheck = "strict"
    strict_urdf: bool = False
    derivatives: bool = False
    lenient_urdf: bool = False
    root: RootKind = "fixed"
    mimic: MimicKind = "independent"
    regressor_form: RegressorForm = "auto"

    def __post_init__(self) -> None:
        """Checks every field (OptionError names the command-line flag) and normalizes
        ``friction`` to a tuple and ``coulomb_width`` to a float."""
        check_params(self.params, "--params")
        object.__setattr__(self, "friction", check_friction(self.friction, "--friction"))
        object.__setattr__(
            self, "coulomb_width", check_coulomb_width(self.coulomb_width, "--coulomb-width")
        )
        check_inertia(self.inertia, "--inertia-check")
        check_flag(self.derivatives, "--derivatives")
        check_flag(self.strict_urdf, "--strict-urdf")
        check_flag(self.lenient_urdf, "--lenient-urdf")
        if self.strict_urdf and self.lenient_urdf:
            raise OptionError("--lenient-urdf", "with --strict-urdf", "choose one of the two")
        check_root(self.root, "--root")
        check_mimic(self.mimic, "--mimic")
        check_regressor_form(self.regressor_form, "--regressor-form")
        if self.mimic == "couple" and self.root != "fixed":
            raise OptionError(
                "--mimic",
                "couple with --root free-flyer",
                "derive a free-flyer model with --mimic independent (coupled "
                "mimic joints under a floating base are not supported yet)",
            )
        if self.regressor_form == "loops" and self.mimic == "couple":
            raise OptionError(
                "--regressor-form",
                "loops with --mimic couple",
                "use --regressor-form auto or unrolled (the coupled regressor is "
                "a projection of the full one, emitted unrolled)",
            )
        if self.derivatives and self.root != "fixed":
            raise OptionError(
                "--derivatives",
                "with --root free-flyer",
                "derive a free-flyer model without --derivatives (its "
                "derivatives with respect to the quaternion are not generated "
                "yet)",
            )

    def command_flags(self) -> str:
        """The options as command-line flags (empty for the defaults)."""
        flags = "" if self.params == "standard" else f" --params {self.params}"
        if self.friction:
            flags += f" --friction {','.join(self.friction)}"
            if "coulomb" in self.friction and self.coulomb_width != COULOMB_WIDTH:
                flags += f" --coulomb-width {self.coulomb_width!r}"
        if self.inertia != "strict":
            flags += f" --inertia-check {self.inertia}"
        if self.derivatives:
            flags += " --derivatives"
        if self.root != "fixed":
            flags += f" --root {self.root}"
        if self.mimic != "independent":
            flags += f" --mimic {self.mimic}"
        if self.regressor_form != "auto":
            flags += f" --regressor-form {self.regressor_form}"
        return flags

    def as_dict(self) -> dict[str, object]:
        """JSON form, as recorded in the manifest (``mimic`` and ``regressor_form`` only when
        not the default)."""
        return {
            "params": self.params,
            "friction": list(self.friction),
            "coulomb_width": self.coulomb_width,
            "inertia": self.inertia,
            "derivatives": self.derivatives,
            "root": self.root,
            **({"mimic": self.mimic} if self.mimic != "independent" else {}),
            **({"regressor_form": self.regressor_form} if self.regressor_form != "auto" else {}),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DeriveOptions:
        """Inverse of :meth:`as_dict`."""
        return cls(
            d["params"],
            tuple(d["friction"]),
            float(d["coulomb_width"]),
            d.get("inertia", "strict"),
            derivatives=d.get("derivatives", False),
            root=d.get("root", "fixed"),
            mimic=d.get("mimic", "independent"),
            regressor_form=d.get("regressor_form", "auto"),
        )
