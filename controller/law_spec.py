"""The registry of control laws: what each law reads (its parameters), keeps (its state) and
which generation-time choices it has, as typed data shared by the symbolic kernel
(:mod:`controller.laws`), the C emitter (:mod:`controller.emit`), the manifest and the Python
loader (:mod:`controller.loader`)."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Literal, get_args

from ..derive.errors import OptionError

LawName = Literal["fixed", "fuzzy", "slotine-li", "computed-torque", "pd-gravity"]
"""A law, by the name scenarios give it: Spong's law with a fixed or fuzzy L, Slotine–Li,
computed torque, PD + gravity."""
LAW_NAMES: tuple[LawName, ...] = get_args(LawName)
KdForm = Literal["constant", "mass"]
"""K_D(q): the constant K_d, or K_d + k_M M0(q) (inertia-weighted, the robot-aware default)."""
KD_FORMS: tuple[KdForm, ...] = get_args(KdForm)
AxesMode = Literal["error-rate", "error-r", "e1-e2", "max-mean"]
"""The fuzzy law's inputs (sim.fuzzy.AXES_MODES)."""
AXES_MODES: tuple[AxesMode, ...] = get_args(AxesMode)

C_NAMES: dict[LawName, str] = {
    "fixed": "spong_fixed",
    "fuzzy": "spong_fuzzy",
    "slotine-li": "slotine_li",
    "computed-torque": "computed_torque",
    "pd-gravity": "pd_gravity",
}
"""Each law's C identifier part: ``NAME_<c_name>_step``."""

TITLES: dict[LawName, str] = {
    "fixed": "Spong's robust adaptive law, fixed adaptation gain L (Eq. 5-10)",
    "fuzzy": "Spong's robust adaptive law, L from the fuzzy controller of Table 1",
    "slotine-li": "Slotine-Li adaptive control",
    "computed-torque": "computed torque with the nominal parameters",
    "pd-gravity": "PD plus gravity compensation with the nominal parameters",
}


Check = Literal["finite", "nonneg", "positive", "limit"]
"""What a parameter's init accepts, per entry."""
CHECKS: dict[Check, tuple[str, str]] = {
    "finite": ("isfinite({x})", "finite"),
    "nonneg": ("isfinite({x}) && {x} >= 0.0", "finite and >= 0"),
    "positive": ("isfinite({x}) && {x} > 0.0", "finite and > 0"),
    "limit": ("{x} > 0.0", "> 0 (inf: no limit)"),
}
"""Per check: the C condition an entry ``{x}`` must meet, and the same in words."""


@dataclass(frozen=True)
class Structure:
    """Generation-time choices (they change the generated code, not only numbers).

    Attributes:
        kd_form: K_D(q) constant or inertia-weighted (:data:`KdForm`); computed torque has
            no K_D and ignores it.
        layer_guard: Spong's law only: the boundary layer is raised, where needed, to keep
            the sampled loop stable (docs/controller.md); costs Y and a Cholesky of M0.
        fuzzy_axes: the fuzzy law only: how the errors become the table's two inputs
            (:data:`AXES_MODES`, sim.fuzzy.FuzzyConfig); only that mode is generated.
    """

    kd_form: KdForm = "constant"
    layer_guard: bool = False
    fuzzy_axes: AxesMode = "error-rate"

    def as_dict(self) -> dict[str, object]:
        return {
            "kd_form": self.kd_form,
            "layer_guard": self.layer_guard,
            "fuzzy_axes": self.fuzzy_axes,
        }


@dataclass(frozen=True)
class Field:
    """One field of a law's parameter struct, all doubles.

    Attributes:
        name: C and Python name.
        shape: () scalar, ("n",), ("p",) or ("n", "n") (row-major).
        unit: SI unit, for the header.
        doc: what it is.
        check: what ``init`` accepts (:data:`CHECKS`).
    """

    name: str
    shape: tuple[str, ...]
    unit: str
    doc: str
    check: Check = "finite"

    def size(self, n: int, p: int) -> int:
        sizes = {"n": n, "p": p}
        out = 1
        for d in self.shape:
            out *= sizes[d]
        return out


_THETA0 = Field("theta0", ("p",), "SI", "nominal parameters (the model's param_names order)")
_LAM = Field("Lam", ("n",), "1/s", "diagonal of Lambda", "nonneg")
_TAU_MAX = Field(
    "tau_max", ("n",), "N m", "torque limits |tau_i| <= tau_max_i (inf: none)", "limit"
)
_KD = Field(
    "Kd", ("n", "n"), "N m s/rad", "constant part of K_D(q) (row-major); K_D(q) must be s.p.d."
)
_KD_MASS = Field("kd_mass", (), "1/s", "K_D(q) = Kd + kd_mass M0(q)", "nonneg")
_DT = Field("dt", (), "s", "control period: the state advances by dt at each step", "positive")
_SPONG = (
    Field("rho0", (), "1", "initial bound estimate rho_hat", "nonneg"),
    Field("eps0", (), "1", "initial boundary layer eps", "nonneg"),
    Field("eps_k", (), "1/s", "decay rate k of eps", "nonneg"),
    Field("eps_min", (), "1", "floor of eps (>= 0)", "nonneg"),
)
_ROOM = Field("layer_room", (), "1", "layer guard's room (0: guard off)", "nonneg")
_EPS_DECAY = Field("eps_decay", (), "1", "exp(-eps_k dt): eps's decay over one period")
_L = Field("L", (), "1", "adaptation gain of rho_hat", "nonneg")
_FUZZY = (
    Field("e_max", (), "rad", "error normalizing x1 (and x2 in e1-e2, max-mean)", "positive"),
    Field("de_max", (), "rad/s", "rate normalizing x2", "positive"),
    Field("f_lam", (), "1/s", "lambda of the error-r axes"),
    Field("L_min", (), "1", "L at fuzzy output 0", "nonneg"),
    Field("L_max", (), "1", "L at fuzzy output 1", "nonneg"),
)
_GAMMA = Field("gamma", ("p",), "(unit of theta)^2/J", "diagonal of Gamma", "nonneg")


@dataclass(frozen=True)
class LawSpec:
    """One law for one model size.

    Attributes:
        name: the law (:data:`LawName`).
        structure: its generation-time choices.
        n, p: joints and parameters.
        fields: its parameter struct, in order.
        state: its state entries: (name, size, the parameter field init copies it from).
        derived: parameters init computes from the fields (the kernel's ``prepare``), kept
            in the context after them: what need not be recomputed at every step.
    """

    name: LawName
    structure: Structure
    n: int
    p: int
    fields: tuple[Field, ...]
    state: tuple[tuple[str, int, str], ...] = field(default=())
    derived: tuple[Field, ...] = field(default=())

    @property
    def c_name(self) -> str:
        return C_NAMES[self.name]

    @property
    def title(self) -> str:
        return TITLES[self.name]

    @property
    def n_params(self) -> int:
        return sum(f.size(self.n, self.p) for f in self.fields)

    @property
    def n_context(self) -> int:
        """Entries of the context's parameter array: the fields, then the derived ones."""
        return self.n_params + sum(f.size(self.n, self.p) for f in self.derived)

    @property
    def n_state(self) -> int:
        return sum(size for _, size, _ in self.state)

    @property
    def fuzzy(self) -> bool:
        return self.name == "fuzzy"

    def offsets(self, derived: bool = False) -> Iterator[tuple[Field, int, int]]:
        """(field, offset, size) in the flat parameter vector, in order (with ``derived``,
        the derived parameters after the fields: the context's array)."""
        start = 0
        for f in (*self.fields, *self.derived) if derived else self.fields:
            size = f.size(self.n, self.p)
            yield f, start, size
            start += size


def law_spec(law: str, structure: Structure | None, n: int, p: int) -> LawSpec:
    """The :class:`LawSpec` of ``law`` for a model with n joints and p parameters.

    Raises:
        OptionError: an unknown law or K_D form, or a layer guard on a law other than Spong's.
    """
    if law not in LAW_NAMES:
        raise OptionError("--law", law, f"use one of {', '.join(LAW_NAMES)}")
    structure = structure or Structure()
    if structure.kd_form not in KD_FORMS:
        raise OptionError("kd_form", structure.kd_form, f"use one of {', '.join(KD_FORMS)}")
    name: LawName = law
    if structure.layer_guard and name not in ("fixed", "fuzzy"):
        raise OptionError("layer_guard", True, "only Spong's law (fixed, fuzzy) has a layer guard")
    if structure.fuzzy_axes not in AXES_MODES:
        raise OptionError("axes", structure.fuzzy_axes, f"use one of {', '.join(AXES_MODES)}")
    if name == "fuzzy" and structure.fuzzy_axes == "e1-e2" and n < 2:
        raise OptionError("axes", "e1-e2", "needs at least 2 joints")
    if name != "fuzzy":  # one generated form per law: the axes are the fuzzy law's
        structure = Structure(structure.kd_form, structure.layer_guard)
    fields: list[Field] = [_THETA0, _LAM, _TAU_MAX]
    if name != "computed-torque":
        fields.append(_KD)
        if structure.kd_form == "mass":
            fields.append(_KD_MASS)
    state: tuple[tuple[str, int, str], ...] = ()
    derived: tuple[Field, ...] = ()
    if name in ("fixed", "fuzzy"):
        fields += [_DT, *_SPONG]
        if structure.layer_guard:
            fields.append(_ROOM)
        fields += [_L] if name == "fixed" else list(_FUZZY)
        state = (("rho_hat", 1, "rho0"), ("eps", 1, "eps0"))
        derived = (_EPS_DECAY,)
    elif name == "slotine-li":
        fields += [_DT, _GAMMA]
        state = (("theta_hat", p, "theta0"),)
    if name == "computed-torque":
        structure = Structure()  # no K_D, no guard: one generated form
    return LawSpec(name, structure, n, p, tuple(fields), state, derived)
