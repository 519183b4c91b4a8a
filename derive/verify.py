"""Dynamics identities and cross-checks of a robot's generated code.

``run_checks`` takes a URDF (derived to a temporary folder) or a generated folder and checks,
on seeded random states: M symmetric positive definite; Ṁ − 2C skew-symmetric with Ṁ from
CasADi's derivative of M (a route independent of C); C(q, x) y = C(q, y) x; Y θ = M a + C v + G
against Pinocchio; Y(q, q̇, q̇, q̈) θ = ``pin.rnea``; the compiled C equals the CasADi functions;
both URDF parsers agree. Errors are relative to the torque scale of the states drawn.

Every check has a stable id (:data:`CHECKS`, listed in docs/derive.md) beside its display
label; callers look checks up by id (``report.check("stale")``), never by label.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from .errors import GeneratedCodeError
from .loader import CompiledModel, edited_files, load
from .manifest import Manifest
from .params import position_range
from .pipeline import (
    SOURCE_URDF,
    DeriveOptions,
    build_symbolic,
    derive,
    generate_code,
    stale_files,
)
from .reference import PinocchioReference, pinocchio_reference
from .regressor import SymbolicModel
from .tree import KinematicTree, load_tree

TOL_IDENTITY = 1e-9
"""Tolerance of every identity, relative to the torque scale."""


CHECKS: dict[str, str] = {
    "parsers.joints": "parsers: joint names, order and parents",
    "parsers.theta": "parsers: inertial parameters theta",
    "parsers.placements": "parsers: joint placements",
    "files": "generated files match the manifest (not edited)",
    "stale": "generated files match the URDF (not stale)",
    "m_symmetric": "M symmetric",
    "m_positive_definite": "M positive definite (error: -min eigenvalue)",
    "skew": "Mdot - 2C skew-symmetric (Mdot by AD of M)",
    "christoffel": "C(q,x)y = C(q,y)x (Christoffel-consistent)",
    "yt_vs_pinocchio": "Y theta = M a + C v + G (Pinocchio crba, Coriolis, gravity)",
    "yt_vs_rnea": "Y(q,dq,dq,ddq) theta = pin.rnea",
    "compiled.regressor": "compiled C = CasADi: regressor",
    "compiled.mass_matrix": "compiled C = CasADi: mass_matrix",
    "compiled.coriolis": "compiled C = CasADi: coriolis",
    "compiled.gravity": "compiled C = CasADi: gravity",
    "compiled.torque": "compiled C = CasADi: torque",
}
"""Check id -> display label, in report order; ``files`` and ``stale`` only for a generated
folder."""


@dataclass(frozen=True)
class Check:
    """One row of the report: worst error over the states and the tolerance.

    Attributes:
        id: the stable id, a key of :data:`CHECKS`.
        error: the worst error (relative, see the module docstring; NaN or inf fails).
        tol: the tolerance.
    """

    id: str
    error: float
    tol: float

    @property
    def label(self) -> str:
        """The display label."""
        return CHECKS[self.id]

    @property
    def passed(self) -> bool:
        """Whether the worst error is within the tolerance (NaN fails)."""
        return bool(self.error <= self.tol)

    def as_dict(self) -> dict:
        """JSON row: ``{"id", "check" (the label), "error", "tol", "pass"}``."""
        return {"id": self.id, "check": self.label, "error": self.error, "tol": self.tol,
                "pass": self.passed}


@dataclass(frozen=True)
class VerifyReport:
    """The result of :func:`run_checks`.

    Attributes:
        target: the URDF or folder checked, as given.
        name: the model's name.
        checks: the rows, in :data:`CHECKS` order.
        warnings: what reading the URDF warned about (misspelled elements, placeholder
            inertias kept under ``--inertia-check warn``, mimic joints, ...).
    """

    target: str
    name: str
    checks: tuple[Check, ...]
    warnings: tuple[str, ...] = ()

    @property
    def passed(self) -> bool:
        """Whether every check passed."""
        return all(c.passed for c in self.checks)

    def check(self, check_id: str) -> Check:
        """The check with id ``check_id``.

        Raises:
            KeyError: no such check in this report (e.g. ``stale`` for a URDF target).
        """
        for c in self.checks:
            if c.id == check_id:
                return c
        raise KeyError(f"no check {check_id!r} in this report; it has "
                       f"{', '.join(c.id for c in self.checks)}")

    def as_dict(self) -> dict:
        """JSON form: ``{"target", "name", "checks": [Check.as_dict()], "warnings", "passed"}``."""
        return {"target": self.target, "name": self.name,
                "checks": [c.as_dict() for c in self.checks], "warnings": list(self.warnings),
                "passed": self.passed}


def random_states(tree: KinematicTree, n_states: int, seed: int) -> list[tuple[np.ndarray, ...]]:
    """Seeded random (q, q̇, v, a): q within limits (±π where unbounded), the rest in ±2."""
    rng = np.random.default_rng(seed)
    lo, hi = position_range(tree)
    n = tree.nv
    return [(rng.uniform(lo, hi), *(rng.uniform(-2.0, 2.0, n) for _ in range(3)))
            for _ in range(n_states)]


def run_checks(target: str | os.PathLike, n_states: int = 20, seed: int = 0,
               options: DeriveOptions | None = None) -> VerifyReport:
    """Run every check on a URDF or a generated folder.

    Args:
        target: a URDF file, or a folder ``DIR/NAME`` written by ``armdyn derive``.
        n_states: random states per check.
        seed: seed of the states.
        options: derive options for a URDF target (a folder records its own).

    Returns:
        The report; ``as_dict()`` is the ``--json`` form.
    """
    target = Path(target)
    if target.is_dir():
        manifest = Manifest.read(target)
        urdf = target / SOURCE_URDF
        if not urdf.is_file():
            raise GeneratedCodeError(target, f"has no {SOURCE_URDF}; regenerate it with "
                                     "`armdyn derive`")
        edited = len(edited_files(manifest))  # compiled anyway, with a warning: the
        compiled = load(target, allow_edited=edited > 0)  # other rows show what it changes
        checks = _checks(urdf, compiled, n_states, seed, folder=target, edited=edited)
    else:
        with tempfile.TemporaryDirectory(prefix="armdyn-verify-") as tmp:
            manifest = derive(target, out=tmp, options=options)
            checks = _checks(target, load(manifest), n_states, seed)
    return VerifyReport(str(target), manifest.name, tuple(checks), tuple(manifest.warnings))


def _checks(urdf: Path, compiled: CompiledModel, n_states: int, seed: int,
            folder: Path | None = None, edited: int = 0) -> list[Check]:
    options = DeriveOptions.from_dict(compiled.manifest.options)
    tree = load_tree(urdf, inertia=options.inertia)
    sym = build_symbolic(tree, options)
    ref = pinocchio_reference(urdf)
    states = random_states(tree, n_states, seed)
    theta = sym.theta.copy()
    n_f = len(sym.friction) * tree.nv
    if n_f:  # URDF friction is often zero: check the columns with non-zero coefficients
        theta[len(theta) - n_f:] = np.random.default_rng(seed + 2).uniform(0.1, 1.0, n_f)
    checks = [*_parser_checks(tree, ref)]
    if folder is not None:
        checks.append(Check("files", float(edited), 0.0))  # error: files that differ
        checks.append(_staleness(urdf, folder, sym))
    scale = _torque_scale(ref, states)
    checks += _identity_checks(sym, compiled, ref, states, theta, scale)
    checks += _compiled_vs_casadi(sym, compiled, states, theta, scale)
    return checks


def _torque_scale(ref: PinocchioReference, states) -> float:
    terms = [np.abs(t).max() for q, dq, v, a in states
             for t in (ref.mass_matrix(q) @ a, ref.coriolis(q, dq) @ v, ref.gravity(q))]
    return max(max(terms), 1e-12)


def _worst(values) -> float:
    return float(max(values)) if values else 0.0


def _parser_checks(tree: KinematicTree, ref: PinocchioReference) -> list[Check]:
    same_names = tree.joint_names == ref.joint_names
    same_parents = [b.parent for b in tree.bodies] == [ref.joint_parent(i)
                                                        for i in range(ref.n_joints)]
    theta_err = float(np.abs(tree.theta - ref.theta).max()) if same_names else np.inf
    scale = max(1.0, float(np.abs(ref.theta).max()))
    place_err = _worst([float(np.abs(b.placement - ref.joint_placement(i)).max())
                        for i, b in enumerate(tree.bodies)]) if same_names else np.inf
    return [
        Check("parsers.joints", 0.0 if same_names and same_parents else 1.0, 0.0),
        Check("parsers.theta", theta_err / scale, 1e-12),
        Check("parsers.placements", place_err, 1e-12),
    ]


def _staleness(urdf: Path, folder: Path, sym: SymbolicModel) -> Check:
    """Regenerate in memory from the folder's URDF: every file must be byte-identical."""
    manifest = Manifest.read(folder)
    code = generate_code(urdf, manifest.name, label=manifest.urdf["path"],
                         options=DeriveOptions.from_dict(manifest.options), model=sym)
    stale = len(stale_files(folder, code))
    return Check("stale", float(stale), 0.0)


def _identity_checks(sym: SymbolicModel, compiled: CompiledModel, ref: PinocchioReference,
                     states, theta: np.ndarray, scale: float) -> list[Check]:
    q_s = ca.SX.sym("q", sym.nv)
    dq_s = ca.SX.sym("dq", sym.nv)
    M_s = sym.mass_matrix(q_s, theta)
    mdot = ca.Function("mdot", [q_s, dq_s], [ca.jtimes(ca.vec(M_s), q_s, dq_s)])
    sym_err, pd_min, skew_err, chr_err, sl_err, rnea_err = ([] for _ in range(6))
    rng = np.random.default_rng(1)
    for q, dq, v, a in states:
        M = compiled.mass_matrix(q, theta)
        sym_err.append(np.abs(M - M.T).max())
        pd_min.append(np.linalg.eigvalsh(0.5 * (M + M.T)).min())
        C = compiled.coriolis(q, dq, theta)
        Md = np.asarray(mdot(q, dq)).reshape(sym.nv, sym.nv, order="F")
        N = Md - 2 * C
        skew_err.append(np.abs(N + N.T).max())
        x, y = rng.uniform(-2, 2, (2, sym.nv))
        cxy = compiled.coriolis(q, x, theta) @ y
        chr_err.append(np.abs(cxy - compiled.coriolis(q, y, theta) @ x).max())
        Y = compiled.regressor(q, dq, v, a)
        tau_f = _friction(sym, dq, theta)
        sl_err.append(np.abs(Y @ theta - ref.slotine_li(q, dq, v, a) - tau_f).max())
        rnea_err.append(np.abs(compiled.regressor(q, dq, dq, a) @ theta
                               - ref.rnea(q, dq, a) - tau_f).max())
    return [
        Check("m_symmetric", _worst(sym_err) / scale, TOL_IDENTITY),
        Check("m_positive_definite", -min(pd_min) / scale, 0.0),
        Check("skew", _worst(skew_err) / scale, TOL_IDENTITY),
        Check("christoffel", _worst(chr_err) / scale, TOL_IDENTITY),
        Check("yt_vs_pinocchio", _worst(sl_err) / scale, TOL_IDENTITY),
        Check("yt_vs_rnea", _worst(rnea_err) / scale, TOL_IDENTITY),
    ]


def _friction(sym: SymbolicModel, dq: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Friction torques by numpy, independent of the generated columns (N m or N)."""
    kinds = sym.friction
    if not kinds:
        return np.zeros_like(dq)
    tf = theta[len(theta) - len(kinds) * len(dq):].reshape(len(dq), len(kinds))
    w = sym.coulomb_width
    basis = {"viscous": dq, "coulomb": np.tanh(dq / w) if w > 0 else np.sign(dq)}
    return sum(tf[:, k] * basis[kind] for k, kind in enumerate(kinds))


def _compiled_vs_casadi(sym: SymbolicModel, compiled: CompiledModel, states,
                        theta: np.ndarray, scale: float) -> list[Check]:
    errs: dict[str, list[float]] = {k: [] for k in ("regressor", "mass_matrix", "coriolis",
                                                    "gravity", "torque")}
    for q, dq, v, a in states:
        pairs = {
            "regressor": (compiled.regressor(q, dq, v, a), sym.regressor(q, dq, v, a)),
            "mass_matrix": (compiled.mass_matrix(q, theta), sym.mass_matrix(q, theta)),
            "coriolis": (compiled.coriolis(q, dq, theta), sym.coriolis(q, dq, theta)),
            "gravity": (compiled.gravity(q, theta), sym.gravity(q, theta)),
            "torque": (compiled.torque(q, dq, v, a, theta), sym.torque(q, dq, v, a, theta)),
        }
        for key, (got, want) in pairs.items():
            want = np.asarray(want).reshape(got.shape)
            errs[key].append(float(np.abs(got - want).max()))
    ymax = max(1.0, max(np.abs(compiled.regressor(*s)).max() for s in states))
    rows = [Check("compiled.regressor", _worst(errs["regressor"]) / ymax, TOL_IDENTITY)]
    rows += [Check(f"compiled.{k}", _worst(errs[k]) / scale, TOL_IDENTITY)
             for k in ("mass_matrix", "coriolis", "gravity", "torque")]
    return rows


def format_report(report: VerifyReport, as_json: bool = False) -> str:
    """The report as a table (check, worst error, tolerance, pass) or as JSON."""
    if as_json:
        return json.dumps(report.as_dict(), indent=2)
    width = max(len(c.label) for c in report.checks)
    lines = [f"armdyn verify {report.target} ({report.name})",
             f"{'check':<{width}}  {'worst error':>11}  {'tolerance':>9}  pass"]
    for c in report.checks:
        lines.append(f"{c.label:<{width}}  {c.error:11.3e}  {c.tol:9.1e}  "
                     f"{'yes' if c.passed else 'NO'}")
    lines.append("all checks passed" if report.passed else "SOME CHECKS FAILED")
    return "\n".join(lines)
