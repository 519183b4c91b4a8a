"""The rows of ``armdyn verify`` that check the model's dynamics: the identities (M
symmetric positive definite, Ṁ − 2C skew, Christoffel symmetry, Y θ against Pinocchio's
Slotine–Li and rnea), the coupled model against Pinocchio's mimic model, and q̈ with the
derivatives against Pinocchio's aba and its derivatives. The friction torques are rebuilt
here by numpy, independently of the generated columns.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from . import entry_points as registry
from .arrays import FloatArray, IndexArray
from .errors import NotPositiveDefiniteError
from .floating import configuration_rate
from .loader import CompiledModel
from .reference import CoupledReference, PinocchioReference
from .regressor import SymbolicModel
from .verify_report import Check

TOL_IDENTITY = 1e-9
"""Tolerance of every identity, relative to the torque scale."""

State = tuple[FloatArray, ...]
"""A random state (q, q̇, v, a)."""


def worst(values: Sequence[float]) -> float:
    return float(max(values)) if values else 0.0


def compiled_value(compiled: CompiledModel, key: str, args: list[FloatArray]) -> FloatArray:
    """The compiled entry point's value, or NaN (the row fails, or is not applicable with
    massless links) where the C reports M not positive definite."""
    try:
        return np.asarray(getattr(compiled, key)(*args))
    except NotPositiveDefiniteError:
        return np.full(compiled.manifest.output_shapes(key)[0], np.nan)


def identity_checks(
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
        pd_min.append(pd_margin(M, light))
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
        tau_f = friction_torque(sym, dq, theta)
        sl_err.append(np.abs(Y @ theta - ref.slotine_li(q, dq, v, a) - tau_f).max())
        rnea_err.append(
            np.abs(compiled.regressor(q, dq, dq, a) @ theta - ref.rnea(q, dq, a) - tau_f).max()
        )
    rows = [
        Check("m_symmetric", worst(sym_err) / scale, TOL_IDENTITY),
        Check("m_positive_definite", -min(pd_min) / scale, 0.0),
        Check("m_vs_crba", worst(crba_err), TOL_IDENTITY),
        Check("skew", worst(skew_err) / scale, TOL_IDENTITY),
        Check("christoffel", worst(chr_err) / scale, TOL_IDENTITY),
        Check("yt_vs_pinocchio", worst(sl_err) / scale, TOL_IDENTITY),
        Check("yt_vs_rnea", worst(rnea_err) / scale, TOL_IDENTITY),
    ]
    # A floating base's C (Pinocchio's, base twist in the base frame) is not symmetric in
    # its two velocity arguments: there is no Christoffel row to check.
    return [r for r in rows if not (floating and r.id == "christoffel")]


def pd_margin(M: FloatArray, light: IndexArray) -> float:
    """min eigenvalue of M's symmetric part off the ``light`` coordinates, less the largest
    entry in their rows and columns (which must be zero): negative means not as it must be."""
    keep = np.setdiff1d(np.arange(len(M)), light)
    S = 0.5 * (M + M.T)
    off = np.abs(M[light]).max() + np.abs(M[:, light]).max() if light.size else 0.0
    low = float(np.linalg.eigvalsh(S[np.ix_(keep, keep)]).min()) if keep.size else 0.0
    return low - off  # nothing massive at all: M must be exactly zero


def mimic_checks(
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
        tau_f = friction_torque(sym, dq, theta)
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
        Check("mimic.rnea", worst(rnea_err) / scale, TOL_IDENTITY),
        Check("mimic.crba", worst(crba_err), TOL_IDENTITY),
    ]


def joint_rows(sym: SymbolicModel) -> IndexArray:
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
    rows = joint_rows(sym)
    tf = theta[len(theta) - len(kinds) * len(rows) :].reshape(len(rows), len(kinds))
    out[rows] = sum(tf[:, k] * basis[kind] for k, kind in enumerate(kinds))
    return out


def friction_torque(sym: SymbolicModel, dq: FloatArray, theta: FloatArray) -> FloatArray:
    """Friction torques (N m or N); the armature's I_a a is in Pinocchio's model.armature."""
    w, x = sym.coulomb_width, dq[joint_rows(sym)]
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


def dynamics_checks(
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
        f = friction_torque(sym, dq, theta)
        tau = ref.rnea(q, dq, a) + f
        ddq_ref = ref.aba(q, dq, tau - f)
        # compared through M (the backward error, in N m): a q̈ error of cond(M) ε is all
        # any solver can promise, and cond(M) reaches 1e11 on iCub's light hands
        ddq_got = compiled_value(compiled, fd, [q, dq, tau, theta])
        fd_err.append(np.abs(ref.mass_matrix(q) @ (ddq_got - ddq_ref)).max())
        fd_ref.append(np.abs(tau - f).max())
        if sym.tree.floating:  # no derivatives of a free-flyer model yet (docs/derive.md)
            continue
        d_q, d_dq, d_v, d_a = entry(dtau_key, q, dq, dq, a)
        r_q, r_v, r_a = ref.rnea_derivatives(q, dq, a)
        r_v = r_v + np.diag(friction_slope(sym, dq, theta))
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
        a_v = a_v - a_tau @ np.diag(friction_slope(sym, dq, theta))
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
    fd_row = Check("fd_vs_aba", worst(fd_err) / max(1.0, max(fd_ref)), TOL_IDENTITY)
    if sym.tree.floating:
        return [fd_row]
    return [
        fd_row,
        Check("dtau_vs_pinocchio", worst(td_err) / max(1.0, max(td_ref)), TOL_IDENTITY),
        Check("rnea_derivatives_vs_pinocchio", worst(rd_err) / max(1.0, max(td_ref)), TOL_IDENTITY),
        Check("dddq_vs_pinocchio", worst(fdd_err), TOL_IDENTITY),
    ]


def friction_slope(sym: SymbolicModel, dq: FloatArray, theta: FloatArray) -> FloatArray:
    """∂(friction torque)_i/∂q̇_i (the friction matrix is diagonal)."""
    w, x = sym.coulomb_width, dq[joint_rows(sym)]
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
