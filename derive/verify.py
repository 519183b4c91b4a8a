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

import casadi as ca
import numpy as np

from . import entry_points as registry
from .arrays import FloatArray, IndexArray
from .errors import GeneratedCodeError, NotPositiveDefiniteError
from .floating import configuration_rate, random_configurations
from .library import edited_files
from .loader import CompiledModel, load
from .manifest import SOURCE_URDF, Manifest
from .manifest_of import tool_versions
from .options import DeriveOptions
from .params import position_range
from .pipeline import derive, folder_model, generate_code, stale_files
from .reference import (
    CoupledReference,
    PinocchioReference,
    coupled_reference,
    pinocchio_reference,
)
from .regressor import SymbolicModel
from .tree import KinematicTree, massless_bodies
from .verify_report import Check, VerifyReport

TOL_IDENTITY = 1e-9
"""Tolerance of every identity, relative to the torque scale."""

State = tuple[FloatArray, ...]
"""A random state (q, q̇, v, a)."""


def random_states(tree: KinematicTree, n_states: int, seed: int) -> list[State]:
    """Seeded random (q, q̇, v, a): q within limits (±π where unbounded), the rest in ±2.

    A free-flyer base gets a position within ±1 m and a random unit quaternion
    (:func:`derive.floating.random_configurations`).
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
        armature[_joint_rows(sym)] = theta[len(theta) - n_f :].reshape(-1, kinds)[
            :, sym.friction.index("armature")
        ]
        ref.set_armature(armature)
    checks = [*_parser_checks(tree, ref)]
    if folder is not None:
        checks.append(Check("files", float(edited), 0.0))  # error: files that differ
        checks.append(_staleness(urdf, folder, sym, notes if notes is not None else []))
    scale = _torque_scale(ref, states)
    light = _massless_coordinates(tree)
    checks += _identity_checks(sym, compiled, ref, states, theta, scale, light)
    if isinstance(ref, CoupledReference) and ref.mimic_model is not None:
        checks += _mimic_checks(sym, compiled, ref, states, theta, scale)
    checks += _compiled_vs_casadi(sym, compiled, states, theta, scale)
    checks += _dynamics_checks(sym, compiled, ref, states, theta)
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
"""Checks of q̈ = M⁻¹(...), which do not apply when M is singular by construction."""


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


def _worst(values: Sequence[float]) -> float:
    return float(max(values)) if values else 0.0


def _parser_checks(tree: KinematicTree, ref: PinocchioReference) -> list[Check]:
    same_names = tree.joint_names == ref.joint_names
    same_parents = [b.parent for b in tree.bodies] == [
        ref.joint_parent(i) for i in range(ref.n_joints)
    ]
    theta_err = float(np.abs(tree.theta - ref.theta).max()) if same_names else np.inf
    scale = max(1.0, float(np.abs(ref.theta).max()))
    place_err = (
        _worst(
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


def _identity_checks(
    sym: SymbolicModel,
    compiled: CompiledModel,
    ref: PinocchioReference,
    states: Sequence[State],
    theta: FloatArray,
    scale: float,
    light: IndexArray,
) -> list[Check]:
    """The identities; with massless joints (``light``: their coordinates), M is checked
    positive definite on the other coordinates and exactly zero on theirs."""
    floating = sym.tree.floating
    q_s = ca.SX.sym("q", sym.nq)
    dq_s = ca.SX.sym("dq", sym.nv)
    M_s = sym.mass_matrix(q_s, theta)
    # Ṁ along the motion: q's rate is q̇ for joints, (R v, ½ quat ⊗ ω) for a free-flyer base
    rate = configuration_rate(q_s, dq_s, len(sym.tree.joint_bodies)) if floating else dq_s
    mdot = ca.Function("mdot", [q_s, dq_s], [ca.jtimes(ca.vec(M_s), q_s, rate)])
    sym_err, pd_min, skew_err, chr_err, sl_err, rnea_err, crba_err = ([] for _ in range(7))
    rng = np.random.default_rng(1)
    for q, dq, v, a in states:
        M = compiled.mass_matrix(q, theta)
        sym_err.append(np.abs(M - M.T).max())
        pd_min.append(_pd_margin(M, light))
        M_ref = ref.mass_matrix(q)
        crba_err.append(np.abs(M - M_ref).max() / max(1.0, np.abs(M_ref).max()))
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
        rnea_err.append(
            np.abs(compiled.regressor(q, dq, dq, a) @ theta - ref.rnea(q, dq, a) - tau_f).max()
        )
    rows = [
        Check("m_symmetric", _worst(sym_err) / scale, TOL_IDENTITY),
        Check("m_positive_definite", -min(pd_min) / scale, 0.0),
        Check("m_vs_crba", _worst(crba_err), TOL_IDENTITY),
        Check("skew", _worst(skew_err) / scale, TOL_IDENTITY),
        Check("christoffel", _worst(chr_err) / scale, TOL_IDENTITY),
        Check("yt_vs_pinocchio", _worst(sl_err) / scale, TOL_IDENTITY),
        Check("yt_vs_rnea", _worst(rnea_err) / scale, TOL_IDENTITY),
    ]
    # A floating base's C (Pinocchio's, base twist in the base frame) is not symmetric in
    # its two velocity arguments: there is no Christoffel row to check.
    return [r for r in rows if not (floating and r.id == "christoffel")]


def _pd_margin(M: FloatArray, light: IndexArray) -> float:
    """min eigenvalue of M's symmetric part off the ``light`` coordinates, less the largest
    entry in their rows and columns (which must be zero): negative means not as it must be."""
    keep = np.setdiff1d(np.arange(len(M)), light)
    S = 0.5 * (M + M.T)
    off = np.abs(M[light]).max() + np.abs(M[:, light]).max() if light.size else 0.0
    low = float(np.linalg.eigvalsh(S[np.ix_(keep, keep)]).min()) if keep.size else 0.0
    return low - off  # nothing massive at all: M must be exactly zero


def _mimic_checks(
    sym: SymbolicModel,
    compiled: CompiledModel,
    ref: CoupledReference,
    states: Sequence[State],
    theta: FloatArray,
    scale: float,
) -> list[Check]:
    """The coupled model against Pinocchio's own mimic model: rnea (which returns the reduced
    τ_r = Gᵀ τ) and crba (M_r = Gᵀ M G)."""
    rnea_err, crba_err = [], []
    for q, dq, _v, a in states:
        tau_f = _friction(sym, dq, theta)
        rnea_err.append(
            np.abs(
                compiled.regressor(q, dq, dq, a) @ theta - ref.mimic_rnea(q, dq, a) - tau_f
            ).max()
        )
        M_ref = ref.mimic_crba(q)
        crba_err.append(
            np.abs(compiled.mass_matrix(q, theta) - M_ref).max() / max(1.0, np.abs(M_ref).max())
        )
    return [
        Check("mimic.rnea", _worst(rnea_err) / scale, TOL_IDENTITY),
        Check("mimic.crba", _worst(crba_err), TOL_IDENTITY),
    ]


def _joint_rows(sym: SymbolicModel) -> IndexArray:
    """Velocity coordinates with friction: the joints' (not a free-flyer base's six)."""
    return np.array(sym.joint_rows, dtype=int)


def _joint_space(
    sym: SymbolicModel, dq: FloatArray, theta: FloatArray, basis: dict[str, FloatArray]
) -> FloatArray:
    """Σ_kind θ_kind · basis[kind] on the joints' rows (zero on a free-flyer base's six), by
    numpy, independent of the generated columns; ``basis`` is evaluated at q̇ of those rows."""
    kinds = sym.friction
    out = np.zeros_like(dq)
    if not kinds:
        return out
    rows = _joint_rows(sym)
    tf = theta[len(theta) - len(kinds) * len(rows) :].reshape(len(rows), len(kinds))
    out[rows] = sum(tf[:, k] * basis[kind] for k, kind in enumerate(kinds))
    return out


def _friction(sym: SymbolicModel, dq: FloatArray, theta: FloatArray) -> FloatArray:
    """Friction torques (N m or N); the armature's I_a a is in Pinocchio's model.armature."""
    w, x = sym.coulomb_width, dq[_joint_rows(sym)]
    return _joint_space(
        sym,
        dq,
        theta,
        {
            "viscous": x,
            "coulomb": np.tanh(x / w) if w > 0 else np.sign(x),
            "armature": np.zeros_like(x),
        },
    )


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
            got = _compiled(compiled, ep.key, args)
            if ep.check == "adjoint":
                want = _compiled(compiled, regressor, list(state)).T @ args[-1]
            else:
                want = np.asarray(getattr(sym, ep.key)(*args)).reshape(got.shape)
            errs.append(float(np.abs(got - want).max()))
            ref_max = max(ref_max, float(np.abs(want).max()))
        rows.append(
            Check(
                f"compiled.{ep.key}",
                _worst(errs) / (scale if ep.scale == "torque" else ref_max),
                TOL_IDENTITY,
            )
        )
    return rows


def _compiled(compiled: CompiledModel, key: str, args: list[FloatArray]) -> FloatArray:
    """The compiled entry point's value, or NaN (the row fails, or is not applicable with
    massless links) where the C reports M not positive definite."""
    try:
        return np.asarray(getattr(compiled, key)(*args))
    except NotPositiveDefiniteError:
        return np.full(compiled.manifest.output_shapes(key)[0], np.nan)


def _dynamics_checks(
    sym: SymbolicModel,
    compiled: CompiledModel,
    ref: PinocchioReference,
    states: Sequence[State],
    theta: FloatArray,
) -> list[Check]:
    """q̈ and the derivatives against Pinocchio at τ = rnea(q, q̇, a) + friction (v = q̇).

    Pinocchio has the URDF's inertias (θ's inertial part is theirs, or K θ for base
    parameters: the same dynamics) and gets the torque net of friction; errors are relative
    to the largest reference entry (at least 1).
    """
    fd, dtau_key, rnea_key, dddq_key = (
        registry.checked_by(row).key
        for row in (
            "fd_vs_aba",
            "dtau_vs_pinocchio",
            "rnea_derivatives_vs_pinocchio",
            "dddq_vs_pinocchio",
        )
    )

    def entry(key: str, *args: FloatArray) -> tuple[FloatArray, ...]:
        """The compiled entry point, or (a folder without --derivatives) the CasADi
        Function of the same graph."""
        if key in compiled.manifest.c_api:
            outs: tuple[FloatArray, ...] = getattr(compiled, key)(*args, theta)
            return outs
        out = getattr(sym, key)(*args, theta)
        return tuple(
            np.asarray(x.full()).reshape(x.shape if x.shape[1] > 1 else (-1,)) for x in out
        )

    has_rnea = rnea_key in compiled.manifest.c_api

    fd_err, fd_ref, td_err, td_ref, fdd_err, rd_err = ([] for _ in range(6))
    for q, dq, _v, a in states:
        f = _friction(sym, dq, theta)
        tau = ref.rnea(q, dq, a) + f
        ddq_ref = ref.aba(q, dq, tau - f)
        # compared through M (the backward error, in N m): a q̈ error of cond(M) ε is all
        # any solver can promise, and cond(M) reaches 1e11 on iCub's light hands
        ddq_got = _compiled(compiled, fd, [q, dq, tau, theta])
        fd_err.append(np.abs(ref.mass_matrix(q) @ (ddq_got - ddq_ref)).max())
        fd_ref.append(np.abs(tau - f).max())
        if sym.tree.floating:  # no derivatives of a free-flyer model yet (docs/derive.md)
            continue
        d_q, d_dq, d_v, d_a = entry(dtau_key, q, dq, dq, a)
        r_q, r_v, r_a = ref.rnea_derivatives(q, dq, a)
        r_v = r_v + np.diag(_friction_slope(sym, dq, theta))
        td_err.append(
            max(np.abs(d_q - r_q).max(), np.abs(d_dq + d_v - r_v).max(), np.abs(d_a - r_a).max())
        )
        td_ref.append(max(np.abs(r).max() for r in (r_q, r_v, r_a)))
        # without --derivatives its graph is dtau's at v = q̇: no second symbolic build
        rnea_d = entry(rnea_key, q, dq, a) if has_rnea else (d_q, d_dq + d_v, d_a)
        rd_err.append(
            max(np.abs(x - r).max() for x, r in zip(rnea_d, (r_q, r_v, r_a), strict=True))
        )
        ddq, f_q, f_dq, f_tau = entry(dddq_key, q, dq, tau)
        a_q, a_v, a_tau = ref.aba_derivatives(q, dq, tau - f)
        a_v = a_v - a_tau @ np.diag(_friction_slope(sym, dq, theta))
        # through M too, as fd_vs_aba (normwise backward errors): ∂q̈/∂x = −M⁻¹ ∂τ/∂x, so
        # M (got − ref) is compared with |M| |ref|; a forward error of cond(M) ε is all any
        # solver can promise (iCub: cond(M) 6e7, forward errors 1.3e-9)
        M_ref = ref.mass_matrix(q)
        m_norm = np.abs(M_ref).max()
        fdd_err.append(
            max(
                np.abs(M_ref @ (ddq - ddq_ref)).max() / max(1.0, np.abs(tau - f).max()),
                *(
                    np.abs(M_ref @ (x - y)).max() / max(1.0, m_norm * np.abs(y).max())
                    for x, y in ((f_q, a_q), (f_dq, a_v), (f_tau, a_tau))
                ),
            )
        )
    fd_row = Check("fd_vs_aba", _worst(fd_err) / max(1.0, max(fd_ref)), TOL_IDENTITY)
    if sym.tree.floating:
        return [fd_row]
    return [
        fd_row,
        Check("dtau_vs_pinocchio", _worst(td_err) / max(1.0, max(td_ref)), TOL_IDENTITY),
        Check(
            "rnea_derivatives_vs_pinocchio", _worst(rd_err) / max(1.0, max(td_ref)), TOL_IDENTITY
        ),
        Check("dddq_vs_pinocchio", _worst(fdd_err), TOL_IDENTITY),
    ]


def _friction_slope(sym: SymbolicModel, dq: FloatArray, theta: FloatArray) -> FloatArray:
    """∂(friction torque)_i/∂q̇_i (the friction matrix is diagonal)."""
    w, x = sym.coulomb_width, dq[_joint_rows(sym)]
    return _joint_space(
        sym,
        dq,
        theta,
        {
            "viscous": np.ones_like(x),
            "coulomb": (1.0 - np.tanh(x / w) ** 2) / w if w > 0 else np.zeros_like(x),
            "armature": np.zeros_like(x),
        },
    )
