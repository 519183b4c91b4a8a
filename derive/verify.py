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

import os
import tempfile
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import entry_points as registry
from .arrays import FloatArray, IndexArray
from .errors import GeneratedCodeError
from .library import edited_files
from .loader import CompiledModel, load
from .manifest import SOURCE_URDF, Manifest
from .manifest_of import tool_versions
from .options import DeriveOptions
from .params import position_range, random_configurations
from .pipeline import derive, folder_model, generate_code, stale_files
from .reference import (
    CoupledReference,
    PinocchioReference,
    coupled_reference,
    pinocchio_reference,
)
from .regressor import SymbolicModel
from .tree import KinematicTree, massless_bodies
from .verify_dynamics import (
    TOL_IDENTITY,
    State,
    compiled_value,
    dynamics_checks,
    identity_checks,
    joint_rows,
    mimic_checks,
    worst,
)
from .verify_report import Check, VerifyReport

__all__ = ["TOL_IDENTITY", "State", "random_states", "run_checks", "toolchain_drift"]


def random_states(tree: KinematicTree, n_states: int, seed: int) -> list[State]:
    """Seeded random (q, q̇, v, a): q within limits (±π where unbounded), the rest in ±2.

    A free-flyer base gets a position within ±1 m and a random unit quaternion
    (:func:`derive.params.random_configurations`).
    """
    rng = np.random.default_rng(seed)
    n = tree.nv if tree.coupling is None else tree.coupling.nv  # coupled: independent only
    if tree.floating:
        return [
            (random_configurations(tree, rng, 1)[0], *(rng.uniform(-2.0, 2.0, n) for _ in range(3)))
            for _ in range(n_states)
        ]
    lo, hi = position_range(tree)
    return [
        (rng.uniform(lo, hi), *(rng.uniform(-2.0, 2.0, n) for _ in range(3)))
        for _ in range(n_states)
    ]


def run_checks(
    target: str | os.PathLike[str],
    n_states: int = 20,
    seed: int = 0,
    options: DeriveOptions | None = None,
) -> VerifyReport:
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
            raise GeneratedCodeError(
                target, f"has no {SOURCE_URDF}; regenerate it with `armdyn derive`"
            )
        edited = len(edited_files(manifest))  # compiled anyway, with a warning: the
        compiled = load(target, allow_edited=edited > 0)  # other rows show what it changes
        notes: list[str] = []
        checks = _checks(urdf, compiled, n_states, seed, folder=target, edited=edited, notes=notes)
    else:
        notes = []
        with tempfile.TemporaryDirectory(prefix="armdyn-verify-") as tmp:
            manifest = derive(target, out=tmp, options=options)
            checks = _checks(target, load(manifest), n_states, seed, notes=notes)
    return VerifyReport(
        str(target), manifest.name, tuple(checks), (*manifest.urdf_warnings, *notes)
    )


def _checks(
    urdf: Path,
    compiled: CompiledModel,
    n_states: int,
    seed: int,
    folder: Path | None = None,
    edited: int = 0,
    notes: list[str] | None = None,
) -> list[Check]:
    options = compiled.manifest.options
    sym = folder_model(compiled.manifest, urdf)  # read as derive read it
    tree = sym.tree
    if tree.coupling is None:
        ref = pinocchio_reference(urdf, options.root)
    else:
        ref = coupled_reference(urdf, tree.coupling)
        if ref.mimic_model is None and notes is not None:
            notes.append(
                f"{urdf}: Pinocchio cannot build its mimic model ({ref.mimic_problem}); "
                "the coupled model is checked by the chain rule on Pinocchio's full "
                "model only"
            )
    states = random_states(tree, n_states, seed)
    theta = sym.theta.copy()
    n_f = len(sym.friction) * len(sym.joint_bodies)
    if n_f:  # URDF friction is often zero: check the columns with non-zero coefficients
        theta[len(theta) - n_f :] = np.random.default_rng(seed + 2).uniform(0.1, 1.0, n_f)
    if "armature" in sym.friction:  # Pinocchio's armature: crba, rnea, aba and derivatives
        kinds = len(sym.friction)
        armature = np.zeros(sym.nv)  # the free-flyer base's six have none
        armature[joint_rows(sym)] = theta[len(theta) - n_f :].reshape(-1, kinds)[
            :, sym.friction.index("armature")
        ]
        ref.set_armature(armature)
    checks = [*_parser_checks(tree, ref)]
    if folder is not None:
        checks.append(Check("files", float(edited), 0.0))  # error: files that differ
        checks.append(_staleness(urdf, folder, sym, notes if notes is not None else []))
    scale = _torque_scale(ref, states)
    light = _massless_coordinates(tree)
    checks += identity_checks(sym, compiled, ref, states, theta, scale, light)
    if isinstance(ref, CoupledReference) and ref.mimic_model is not None:
        checks += mimic_checks(sym, compiled, ref, states, theta, scale)
    checks += _compiled_vs_casadi(sym, compiled, states, theta, scale)
    checks += dynamics_checks(sym, compiled, ref, states, theta)
    if light.size:  # q̈ does not exist: no reference to compare the forward dynamics with
        why = _singular_reason(tree, light)
        inverse = (*_NEEDS_INVERSE, f"compiled.{registry.emitted_as('forward_dynamics').key}")
        checks = [
            replace(c, error=float("nan"), skipped=why) if c.id in inverse else c for c in checks
        ]
    return checks


_NEEDS_INVERSE = ("fd_vs_aba", "dddq_vs_pinocchio")
"""Checks of q̈ = M⁻¹(...), which do not apply when M is singular by construction (and the
compiled forward dynamics' own row)."""


def _massless_coordinates(tree: KinematicTree) -> IndexArray:
    """Velocity coordinates of joints that move only massless links (M's zero rows); with
    coupled mimics, the reduced coordinates all of whose joints do (M_r = Gᵀ M G)."""
    light = massless_bodies(tree.bodies)
    width = [6 if tree.floating and i == 0 else 1 for i in light]
    full = [tree.v_index(i) + k for i, w in zip(light, width, strict=True) for k in range(w)]
    if tree.coupling is None:
        return np.array(full, dtype=int)
    G = tree.coupling.G  # fixed base: full coordinate j is body j
    return np.array(
        [k for k in range(G.shape[1]) if set(np.flatnonzero(G[:, k])) <= set(full)], dtype=int
    )


def _singular_reason(tree: KinematicTree, light: IndexArray) -> str:
    names = (
        [tree.bodies[i].joint for i in massless_bodies(tree.bodies)]
        if tree.coupling is None
        else [tree.bodies[tree.coupling.independent[k]].joint for k in light]
    )
    shown = ", ".join(repr(x) for x in names[:3]) + (
        f" and {len(names) - 3} more" if len(names) > 3 else ""
    )
    return (
        f"M is singular: {len(names)} joint(s) ({shown}) move only massless links, so "
        "q̈ is undefined (Pinocchio's aba gives NaN too)"
    )


def _torque_scale(ref: PinocchioReference, states: Sequence[State]) -> float:
    terms = [
        np.abs(t).max()
        for q, dq, v, a in states
        for t in (ref.mass_matrix(q) @ a, ref.coriolis(q, dq) @ v, ref.gravity(q))
    ]
    return max(max(terms), 1e-12)


def _parser_checks(tree: KinematicTree, ref: PinocchioReference) -> list[Check]:
    same_names = tree.joint_names == ref.joint_names
    same_parents = [b.parent for b in tree.bodies] == [
        ref.joint_parent(i) for i in range(ref.n_joints)
    ]
    theta_err = float(np.abs(tree.theta - ref.theta).max()) if same_names else np.inf
    scale = max(1.0, float(np.abs(ref.theta).max()))
    place_err = (
        worst(
            [
                float(np.abs(b.placement - ref.joint_placement(i)).max())
                for i, b in enumerate(tree.bodies)
            ]
        )
        if same_names
        else np.inf
    )
    return [
        Check("parsers.joints", 0.0 if same_names and same_parents else 1.0, 0.0),
        Check("parsers.theta", theta_err / scale, 1e-12),
        Check("parsers.placements", place_err, 1e-12),
    ]


def toolchain_drift(manifest: Manifest) -> dict[str, tuple[str, str]]:
    """Libraries that shaped the generated code whose installed version differs from the
    one recorded in the manifest: name -> (recorded, installed)."""
    now = tool_versions()
    return {
        k: (v, now.get(k, "unknown"))
        for k, v in sorted(manifest.tools.items())
        if now.get(k, "unknown") != v
    }


def _staleness(urdf: Path, folder: Path, sym: SymbolicModel, notes: list[str]) -> Check:
    """Regenerate in memory from the folder's URDF: every file must be byte-identical.

    The bytes are a function of the inputs (the URDF and the options, both signed in the
    manifest) and of the generator's versions. When the versions differ from the recorded
    ones (e.g. the packaged arm3 under another CasADi), differing bytes are expected and do
    not make the folder stale: the check passes, a note says so, and the numerical rows are
    what verify the code."""
    manifest = Manifest.read(folder)
    code = generate_code(
        urdf, manifest.name, label=manifest.urdf.path, options=manifest.options, model=sym
    )
    stale = len(stale_files(folder, code))
    drift = toolchain_drift(manifest)
    if stale and drift:
        versions = ", ".join(f"{k} {a} (installed: {b})" for k, (a, b) in drift.items())
        notes.append(
            f"{folder}: generated with {versions}; {stale} generated file(s) differ "
            "in bytes from what this installation writes, as expected across "
            "versions, so the staleness row passes on the signed inputs; run "
            "`armdyn derive` to get this installation's files"
        )
        stale = 0
    return Check("stale", float(stale), 0.0)


_STATE_INPUT = {"q": 0, "dq": 1, "v": 2, "a": 3, "tau": 2, "r": 3, "ddq": 3}
"""Which entry of a random state (q, q̇, v, a) each registry input takes."""


def _compiled_vs_casadi(
    sym: SymbolicModel,
    compiled: CompiledModel,
    states: Sequence[State],
    theta: FloatArray,
    scale: float,
) -> list[Check]:
    """The ``compiled.<key>`` rows: each registry entry point with a ``check``, compiled C
    against the CasADi Function it was emitted from, or (``adjoint``) Yᵀ r against the
    compiled regressor's transpose."""
    regressor = registry.emitted_as("regressor").key
    rows = []
    for ep in registry.ENTRY_POINTS:
        if ep.check is None:
            continue
        if ep.key not in compiled.manifest.c_api:
            rows.append(
                Check(
                    f"compiled.{ep.key}",
                    0.0,
                    TOL_IDENTITY,
                    f"not generated; re-derive with `{compiled.manifest.command}`",
                )
            )
            continue
        errs, ref_max = [], 1.0
        for state in states:
            args = [theta if x == "theta" else state[_STATE_INPUT[x]] for x in ep.inputs]
            got = compiled_value(compiled, ep.key, args)
            if ep.check == "adjoint":
                want = compiled_value(compiled, regressor, list(state)).T @ args[-1]
            else:
                want = np.asarray(getattr(sym, ep.key)(*args)).reshape(got.shape)
            errs.append(float(np.abs(got - want).max()))
            ref_max = max(ref_max, float(np.abs(want).max()))
        rows.append(
            Check(
                f"compiled.{ep.key}",
                worst(errs) / (scale if ep.scale == "torque" else ref_max),
                TOL_IDENTITY,
            )
        )
    return rows
