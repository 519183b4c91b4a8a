"""The entry-point registry: one row per function of the generated C API.

Every stage reads its entry points here and nowhere else: the C emitter (``codegen``: names,
arguments, documentation, which part of the file), the CasADi wrappers (``casadi_api``),
the compiled model's calls (``loader``), ``verify``'s compiled-against-CasADi rows and the
benchmarks. A new pure entry point is one row here plus its symbolic definition, a
``casadi.Function`` attribute of :class:`derive.regressor.SymbolicModel` named after the
row's key with the row's inputs and outputs (tests/test_entry_points.py adds one).

Shapes are written in the model's sizes: ``n`` velocity coordinates (nv), ``p`` parameters,
``nq`` configuration coordinates (nv, or nv + 1 with a free-flyer base). Matrices are
row-major in the C API.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

Dim = Literal["n", "p", "nq"]
"""A size of the model: nv, the number of parameters, the size of q."""

INPUTS: dict[str, tuple[Dim, str]] = {
    "q": (
        "nq",
        "joint positions (rad or m); with a free-flyer base [x, y, z, qx, qy, qz, qw, "
        "joints], the quaternion of unit norm",
    ),
    "dq": (
        "n",
        "joint velocities (rad/s or m/s; a free-flyer base's twist in its own frame, linear first)",
    ),
    "v": ("n", "reference velocity of the Slotine-Li regressor (rad/s or m/s)"),
    "a": ("n", "reference acceleration (rad/s^2 or m/s^2)"),
    "r": ("n", "a joint-space vector, e.g. the sliding variable s (rad/s)"),
    "tau": ("n", "joint torques (N m or N)"),
    "theta": ("p", "parameters, the manifest's param_names order (SI units)"),
    "ddq": ("n", "joint accelerations (rad/s^2 or m/s^2)"),
}
"""Every input of the C API: its size and what it holds (the manifest lists the inputs its
entry points use in this order)."""

Emit = Literal["function", "regressor", "forward_dynamics"]
"""How an entry point is emitted: its symbolic Function as C (``function``), the regressor
(unrolled, or as loops over the tree's pairs: :mod:`derive.regressor_loops`), or the forward
dynamics composed in C from M, τ and a tree-sparse solve (:func:`codegen`)."""
Check = Literal["casadi", "adjoint"]
"""How ``verify`` checks the compiled function: against the CasADi Function it was emitted
from (``casadi``), or, for Yᵀ r, against the transpose of the compiled regressor
(``adjoint``: an independent route)."""
Scale = Literal["torque", "self"]
"""What a ``verify`` error is relative to: the torque scale of the random states, or the
largest entry of the reference itself (at least 1)."""


@dataclass(frozen=True)
class Output:
    """One output of an entry point: its C argument name and its shape."""

    name: str
    shape: tuple[Dim, ...]


@dataclass(frozen=True)
class EntryPoint:
    """One function ``NAME_<key>`` of the generated C API.

    Attributes:
        key: the entry point's name: ``NAME_<key>`` in C, ``model.<key>`` in Python, the
            :class:`derive.regressor.SymbolicModel` attribute it is emitted from.
        inputs: C input arguments (``const double *``), keys of :data:`INPUTS`, in order.
        outputs: C outputs (``double *``), after the inputs.
        doc: one line for the header (``{n}``, ``{p}`` are replaced by the sizes).
        summary: the Python docstring of ``model.<key>``.
        part: the part of the C file it is compiled in with ``--derivatives`` (without,
            parts above 2 fold into 2); parts compile at the same time.
        derivatives: generated only with ``--derivatives``.
        emit: how it is emitted (:data:`Emit`).
        jacobian: gets exact CasADi Jacobians (``jac_NAME_<key>_casadi``) with
            ``--derivatives``; single-output entry points get a CasADi external always.
        check: ``verify``'s row ``compiled.<key>`` (:data:`Check`), or None when other rows
            check it (``checked_by``).
        scale: what that row's error is relative to (:data:`Scale`).
        checked_by: ``verify`` rows against Pinocchio that cover it.
        layout_note: a note for the manifest's layout of a multi-output entry point.
        pinocchio: the Pinocchio function the benchmarks compare it with, or None.
        status: what a non-zero return means beyond -1 (a NULL pointer); filled in by the
            emitter for a free-flyer base and the forward dynamics.
    """

    key: str
    inputs: tuple[str, ...]
    outputs: tuple[Output, ...]
    doc: str
    summary: str
    part: int
    derivatives: bool = False
    emit: Emit = "function"
    jacobian: bool = False
    check: Check | None = "casadi"
    scale: Scale = "torque"
    checked_by: tuple[str, ...] = ()
    layout_note: str | None = None
    pinocchio: str | None = None

    @property
    def output_names(self) -> list[str]:
        """Names of the outputs, in C argument order."""
        return [o.name for o in self.outputs]

    @property
    def single(self) -> bool:
        """One output: a CasADi external, a ``compiled.<key>`` row."""
        return len(self.outputs) == 1

    def doc_line(self, n: int, p: int) -> str:
        """The header's line with the model's sizes."""
        return self.doc.format(n=n, p=p)

    def output_shapes(self, n: int, p: int, nq: int | None = None) -> list[tuple[int, ...]]:
        """The outputs' shapes in numbers: a vector is (k,), a matrix (rows, cols)."""
        return [tuple(size(d, n, p, nq) for d in o.shape) for o in self.outputs]

    def input_sizes(self, n: int, p: int, nq: int | None = None) -> list[int]:
        """Doubles of each input."""
        return [input_size(a, n, p, nq) for a in self.inputs]


def size(dim: Dim, n: int, p: int, nq: int | None = None) -> int:
    """The number a :data:`Dim` stands for."""
    return {"n": n, "p": p, "nq": n if nq is None else nq}[dim]


def input_size(arg: str, n: int, p: int, nq: int | None = None) -> int:
    """Doubles of one C input (:data:`INPUTS`)."""
    return size(INPUTS[arg][0], n, p, nq)


def _mat(name: str) -> Output:
    return Output(name, ("n", "n"))


ENTRY_POINTS: tuple[EntryPoint, ...] = (
    EntryPoint(
        "regressor",
        ("q", "dq", "v", "a"),
        (Output("Y", ("n", "p")),),
        "Y(q, dq, v, a): {n}x{p} row-major; Y theta = M a + C v + G",
        "Y(q, q̇, v, a) as an (n, p) array; Y θ = M a + C v + G.",
        part=1,
        emit="regressor",
        jacobian=True,
        scale="self",
        pinocchio="pinocchio_regressor",
    ),
    EntryPoint(
        "mass_matrix",
        ("q", "theta"),
        (_mat("M"),),
        "M(q, theta): {n}x{n} row-major",
        "M(q) as an (n, n) array; θ defaults to the URDF's.",
        part=2,
        jacobian=True,
        pinocchio="pinocchio_crba",
    ),
    EntryPoint(
        "coriolis",
        ("q", "dq", "theta"),
        (_mat("C"),),
        "C(q, dq, theta): {n}x{n} row-major, Christoffel-consistent",
        "Christoffel-consistent C(q, q̇) as an (n, n) array.",
        part=1,
        jacobian=True,
        pinocchio="pinocchio_coriolis",
    ),
    EntryPoint(
        "gravity",
        ("q", "theta"),
        (Output("G", ("n",)),),
        "G(q, theta): {n}",
        "G(q) as an (n,) array (N m or N).",
        part=1,
        jacobian=True,
    ),
    EntryPoint(
        "torque",
        ("q", "dq", "v", "a", "theta"),
        (Output("tau", ("n",)),),
        "tau = M a + C v + G = Y theta: {n}, without forming Y",
        "τ = M a + C v + G = Y θ as an (n,) array, by the O(n) recursion.",
        part=2,
        jacobian=True,
        pinocchio="pinocchio_rnea",
    ),
    EntryPoint(
        "regressor_transpose",
        ("q", "dq", "v", "a", "r"),
        (Output("Ytr", ("p",)),),
        "Y(q, dq, v, a)^T r: {p}, without forming Y (the adaptation signal of "
        "Spong's and Slotine-Li's laws)",
        "Y(q, q̇, v, a)ᵀ r as a (p,) array, in O(n) without forming Y.",
        part=2,
        jacobian=True,
        check="adjoint",
        scale="self",
    ),
    EntryPoint(
        "forward_dynamics",
        ("q", "dq", "tau", "theta"),
        (Output("ddq", ("n",)),),
        "ddq = M^-1 (tau - C dq - G - friction): {n}; M factored M = L^T D L in the "
        "tree's sparsity",
        "q̈ = M⁻¹ (τ − C q̇ − G − friction) as an (n,) array (rad/s² or m/s²).",
        part=2,
        emit="forward_dynamics",
        jacobian=True,
        scale="self",
        checked_by=("fd_vs_aba",),
        pinocchio="pinocchio_aba",
    ),
    EntryPoint(
        "torque_derivatives",
        ("q", "dq", "v", "a", "theta"),
        (_mat("dtau_dq"), _mat("dtau_ddq"), _mat("dtau_dv"), _mat("dtau_da")),
        "d tau / d(q, dq, v, a) of tau = Y theta, each {n}x{n} row-major; dtau_dv = C, "
        "dtau_da = M, d tau / d theta = Y (the regressor)",
        "(∂τ/∂q, ∂τ/∂q̇, ∂τ/∂v, ∂τ/∂a) of τ = Y(q, q̇, v, a) θ, each (n, n); ∂τ/∂v is "
        "C and ∂τ/∂a is M, ∂τ/∂θ is Y.",
        part=3,
        derivatives=True,
        check=None,
        checked_by=("dtau_vs_pinocchio",),
        pinocchio="pinocchio_rnea_derivatives",
        layout_note="row-major n x n blocks: dtau_dq[i*n+j] = d tau_i / d q_j, ... "
        "(dtau_ddq: d/d dq; dtau_dv = C; dtau_da = M); d tau / d theta is "
        "Y, the regressor",
    ),
    EntryPoint(
        "rnea_derivatives",
        ("q", "dq", "ddq", "theta"),
        (_mat("dtau_dq"), _mat("dtau_ddq"), _mat("M")),
        "d tau / dq, d tau / d dq and M = d tau / d ddq of tau = rnea(q, dq, ddq) + "
        "friction (v = dq), each {n}x{n} row-major",
        "(∂τ/∂q, ∂τ/∂q̇, M) of τ = rnea(q, q̇, q̈) + friction, each (n, n): Pinocchio's "
        "computeRNEADerivatives (v = q̇, so ∂τ/∂q̇ is the whole velocity derivative).",
        part=5,
        derivatives=True,
        check=None,
        checked_by=("rnea_derivatives_vs_pinocchio",),
        pinocchio="pinocchio_rnea_derivatives",
        layout_note="row-major n x n blocks dtau_dq[i*n+j] = d tau_i / d q_j, dtau_ddq "
        "(d/d dq at v = dq: the whole velocity derivative), M; tau = "
        "rnea(q, dq, ddq) + friction, Pinocchio's computeRNEADerivatives",
    ),
    EntryPoint(
        "forward_dynamics_derivatives",
        ("q", "dq", "tau", "theta"),
        (Output("ddq", ("n",)), _mat("ddq_dq"), _mat("ddq_ddq"), _mat("ddq_dtau")),
        "ddq ({n}) and d ddq / d(q, dq, tau), each {n}x{n} row-major; ddq_dtau = M^-1",
        "(q̈, ∂q̈/∂q, ∂q̈/∂q̇, ∂q̈/∂τ): q̈ (n,) and three (n, n) arrays; ∂q̈/∂τ = M⁻¹.",
        part=4,
        derivatives=True,
        check=None,
        checked_by=("dddq_vs_pinocchio",),
        pinocchio="pinocchio_aba_derivatives",
        layout_note="ddq, then row-major n x n blocks ddq_dq[i*n+j] = d ddq_i / d q_j, "
        "ddq_ddq (d/d dq), ddq_dtau = M^-1",
    ),
)
"""The entry points, in the order of the header, the C file and the manifest. Every reader
looks this tuple up when it runs (never a copy made at import), so that a row added here is
seen everywhere."""


def entry_points(
    derivatives: bool, registry: Sequence[EntryPoint] | None = None
) -> list[EntryPoint]:
    """The entry points of a folder derived with or without ``--derivatives``."""
    return [ep for ep in (registry or ENTRY_POINTS) if derivatives or not ep.derivatives]


def derivative_keys() -> tuple[str, ...]:
    """Keys generated only with ``--derivatives``."""
    return tuple(ep.key for ep in ENTRY_POINTS if ep.derivatives)


def lookup(key: str) -> EntryPoint | None:
    """The row of ``key``, or None."""
    return next((ep for ep in ENTRY_POINTS if ep.key == key), None)


def checked_by(row: str) -> EntryPoint:
    """The entry point a ``verify`` row against Pinocchio checks (:attr:`EntryPoint.checked_by`)."""
    return next(ep for ep in ENTRY_POINTS if row in ep.checked_by)


def emitted_as(emit: Emit) -> EntryPoint:
    """The entry point emitted so (``regressor``, ``forward_dynamics``)."""
    return next(ep for ep in ENTRY_POINTS if ep.emit == emit)


__all__ = [
    "ENTRY_POINTS",
    "INPUTS",
    "EntryPoint",
    "Output",
    "checked_by",
    "derivative_keys",
    "emitted_as",
    "entry_points",
    "input_size",
    "lookup",
    "size",
]
