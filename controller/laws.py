"""The control laws, each defined once, symbolically, on the symbolic model.

A law is a CasADi SX ``kernel``: the measured state (q, q̇), the reference (q_d, q̇_d, q̈_d),
the law's state x and its parameters P in; the unclamped torque τ, the next state and a
monitor record out. The generated C (:mod:`controller.emit`) and through it the simulator run
exactly this kernel; the numpy laws in ``tests/law_oracles.py`` are independent oracles
written from the paper's equations.

With e = q − q_d, ė = q̇ − q̇_d (Eq. 6, dots restored; docs/controller.md):

    v = q̇_d − Λ e,   a = q̈_d − Λ ė,   r = q̇ − v = ė + Λ e,   K_D(q) = K_d [+ k_M M0(q)]
    spong            w = Y(q, q̇, v, a)ᵀ r, ε' = ε or, with the layer guard, at least
                     ρ̂² |L0⁻¹ Y|_F² / room (M0 = L0 L0ᵀ); u = −ρ̂ w/|w| if ρ̂ |w| > ε' else
                     −(ρ̂²/ε') w (Eq. 9); τ = Y (θ0 + u) − K_D r (Eq. 7);
                     ρ̂ ← ρ̂ + dt L |w|, ε ← max(ε e^(−k dt), ε_min) (Eq. 10)
    slotine-li       τ = Y θ̂ − K_D r,  θ̂ ← θ̂ − dt Γ Yᵀ r
    computed-torque  τ = M0 (q̈_d − 2 Λ ė − Λ² e) + C0 q̇ + G0
    pd-gravity       τ = G0(q) − K_D r

Y θ is always the O(n) recursion ``torque`` and Yᵀ r its reverse mode
(``regressor_transpose``); Y itself is formed only for the layer guard. Spong's fuzzy L is
L_min + (L_max − L_min) y, y the fuzzy inference of Table 1 on the kernel's ``features``
output (the inference itself is sim/csrc/fuzzy.c, called by the generated step:
docs/controller.md, "Generated controllers").
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..derive.regressor import SymbolicModel
from .law_spec import LawSpec, Structure, law_spec

MONITOR = ("L", "rho_hat", "eps_used", "w_norm")
"""The monitor record of every kernel: Spong's gain L, ρ̂ and ε used at this step and |Yᵀ r|
(0 for the laws that have none)."""


@dataclass(frozen=True)
class LawFunctions:
    """A law's symbolic functions.

    Attributes:
        spec: what the law reads and keeps (:class:`controller.law_spec.LawSpec`).
        kernel: ``kernel(q, dq, qd, dqd, ddqd[, x], P[, y]) -> (tau, [x_next,] monitor)``,
            P the context's parameters: the fields, then the derived ones.
        prepare: ``prepare(P) -> derived``, the derived parameters from the fields (init
            calls it once), or None for a law without.
        features: ``features(q, dq, qd, dqd, P) -> xf`` (2,), the fuzzy inference's
            normalized inputs in [0, 1]; None unless the law has a fuzzy L.
    """

    spec: LawSpec
    kernel: ca.Function
    features: ca.Function | None
    prepare: ca.Function | None = None

    def context_params(self, fields: np.ndarray) -> np.ndarray:
        """The context's parameter array (the fields, flat, then the derived ones)."""
        fields = np.asarray(fields, float).ravel()
        if self.prepare is None:
            return fields
        return np.concatenate([fields, np.asarray(self.prepare(fields)).ravel()])


class _Params:
    """The kernel's parameter vector P, read by field name."""

    def __init__(self, spec: LawSpec, P: ca.SX, n: int, derived: bool = True) -> None:
        self._fields: dict[str, ca.SX] = {}
        for f, start, size in spec.offsets(derived):
            block = P[start : start + size]
            self._fields[f.name] = ca.reshape(block, n, n).T if f.shape == ("n", "n") else block

    def __getitem__(self, name: str) -> ca.SX:
        return self._fields[name]


def _norm(x: ca.SX) -> ca.SX:
    return ca.sqrt(ca.sumsqr(x))


def _max(a: ca.SX, b: ca.SX | float) -> ca.SX:
    """max(a, b) as a comparison and a select: C's fmax is a libm call without
    -ffinite-math-only (Panda's fuzzy features took eight), and the step's inputs and state
    are finite (checked), where the two agree."""
    return ca.if_else(a > b, a, b)


def _min(a: ca.SX, b: ca.SX | float) -> ca.SX:
    """min(a, b), as :func:`_max`."""
    return ca.if_else(a < b, a, b)


def _mmax(x: ca.SX) -> ca.SX:
    """The largest entry of x, by :func:`_max`."""
    out = x[0]
    for i in range(1, x.numel()):
        out = _max(x[i], out)
    return out


def _whitened_norm2(M: ca.SX, Y: ca.SX) -> ca.SX:
    """|L⁻¹ Y|_F² with M = L Lᵀ, by Cholesky and column-wise forward substitution (a
    matrix that is not positive definite gives NaN)."""
    n = M.size1()
    L = [[ca.SX(0) for _ in range(n)] for _ in range(n)]
    inv = []
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d = d - L[j][k] * L[j][k]
        ljj = ca.sqrt(d)
        inv.append(1.0 / ljj)
        L[j][j] = ljj
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s = s - L[i][k] * L[j][k]
            L[i][j] = s * inv[j]
    total = ca.SX(0)
    for col in range(Y.size2()):
        z: list[ca.SX] = []
        for i in range(n):
            t = Y[i, col]
            for k in range(i):
                t = t - L[i][k] * z[k]
            z.append(t * inv[i])
            total = total + z[i] * z[i]
    return total


def _features(e: ca.SX, de: ca.SX, P: _Params, axes: str) -> ca.SX:
    """The fuzzy inference's inputs (x1, x2) in axes mode ``axes`` (sim.fuzzy.FuzzyConfig:
    error-rate, error-r, e1-e2, max-mean), each clipped to 1."""
    n = e.numel()
    e_max, de_max = P["e_max"], P["de_max"]
    ae = ca.fabs(e)
    if axes == "error-rate":
        x1, x2 = _norm(e) / e_max, _norm(de) / de_max
    elif axes == "error-r":
        x1, x2 = _norm(e) / e_max, _norm(de + P["f_lam"] * e) / de_max
    elif axes == "e1-e2":
        x1, x2 = ae[0] / e_max, ae[1] / e_max
    else:  # max-mean
        x1, x2 = _mmax(ae) / e_max, ca.sum1(ae) / n / e_max
    return ca.vertcat(_min(x1, 1.0), _min(x2, 1.0))


def build_law(model: SymbolicModel, law: str, structure: Structure | None = None) -> LawFunctions:
    """The symbolic functions of ``law`` on ``model``.

    Args:
        model: the symbolic model (any parameterization; θ has p entries).
        law: a name of :data:`controller.law_spec.LAW_NAMES`.
        structure: generation-time choices (:class:`controller.law_spec.Structure`).

    Raises:
        OptionError: an unknown law, or a structure the law does not have.
    """
    n, p = model.nv, model.n_params
    spec = law_spec(law, structure, n, p)
    q, dq, qd, dqd, ddqd = (ca.SX.sym(s, n) for s in ("q", "dq", "qd", "dqd", "ddqd"))
    Psym = ca.SX.sym("P", spec.n_context)
    x = ca.SX.sym("x", spec.n_state)
    y = ca.SX.sym("y", 1)
    P = _Params(spec, Psym, n)
    theta0 = P["theta0"]
    e, de = q - qd, dq - dqd
    Lam = P["Lam"]
    v = dqd - Lam * e
    a = ddqd - Lam * de
    r = dq - v
    # M0(q) in its cheapest exact form: the composite-body M that q̈ factors where there
    # is one (Panda: 1,041 operations against 3,122 for ∂τ/∂a), equal to rounding
    mass = model.factored_mass_matrix or model.mass_matrix
    M0 = None
    if spec.structure.kd_form == "mass" and spec.name != "computed-torque":
        M0 = mass(q, theta0)
    K = ca.SX.zeros(n, n) if spec.name == "computed-torque" else P["Kd"]  # CT has none
    if M0 is not None:
        K = K + P["kd_mass"] * M0
    zero = ca.SX(0)
    monitor = [zero] * len(MONITOR)
    x_next: ca.SX | None = None
    if spec.name in ("fixed", "fuzzy"):
        rho, eps = x[0], x[1]
        w = model.regressor_transpose(q, dq, v, a, r)
        nw = _norm(w)
        eps_used = eps
        if spec.structure.layer_guard:
            Y = model.regressor(q, dq, v, a)
            M = M0 if M0 is not None else mass(q, theta0)
            room = P["layer_room"]
            floor = rho * rho * _whitened_norm2(M, Y) / room
            guarded = ca.if_else(floor > eps, floor, eps)
            eps_used = ca.if_else(ca.logic_and(room > 0, rho > 0), guarded, eps)
        u_sat = -rho * (w / nw)
        u_layer = ca.if_else(eps_used > 0, -(rho * rho / eps_used) * w, ca.SX.zeros(p))
        u = ca.if_else(rho * nw > eps_used, u_sat, u_layer)
        tau = model.torque(q, dq, v, a, theta0 + u) - ca.mtimes(K, r)
        L = P["L"] if spec.name == "fixed" else P["L_min"] + (P["L_max"] - P["L_min"]) * y
        eps_next = _max(eps * P["eps_decay"], P["eps_min"])
        x_next = ca.vertcat(rho + P["dt"] * L * nw, eps_next)
        monitor = [L, rho, eps_used, nw]
    elif spec.name == "slotine-li":
        w = model.regressor_transpose(q, dq, v, a, r)
        tau = model.torque(q, dq, v, a, x) - ca.mtimes(K, r)
        x_next = x - P["dt"] * P["gamma"] * w
        monitor = [zero, zero, zero, _norm(w)]
    elif spec.name == "computed-torque":
        acc = ddqd - 2.0 * Lam * de - Lam * Lam * e
        tau = model.torque(q, dq, dq, acc, theta0)
    else:  # pd-gravity
        tau = model.gravity(q, theta0) - ca.mtimes(K, r)
    ins = [q, dq, qd, dqd, ddqd]
    in_names = ["q", "dq", "qd", "dqd", "ddqd"]
    if spec.n_state:
        ins.append(x)
        in_names.append("x")
    ins.append(Psym)
    in_names.append("P")
    if spec.name == "fuzzy":
        ins.append(y)
        in_names.append("y")
    outs = [ca.densify(tau)]
    out_names = ["tau"]
    if x_next is not None:
        outs.append(ca.densify(x_next))
        out_names.append("x_next")
    outs.append(ca.densify(ca.vertcat(*monitor)))
    out_names.append("monitor")
    kernel = ca.Function(f"{spec.c_name}_kernel", ins, outs, in_names, out_names)
    features = None
    if spec.name == "fuzzy":
        features = ca.Function(
            f"{spec.c_name}_features",
            [q, dq, qd, dqd, Psym],
            [_features(e, de, P, spec.structure.fuzzy_axes)],
            ["q", "dq", "qd", "dqd", "P"],
            ["xf"],
        )
    prepare = None
    if spec.derived:
        fields = ca.SX.sym("F", spec.n_params)
        F = _Params(spec, fields, n, derived=False)
        values = {"eps_decay": ca.exp(-F["eps_k"] * F["dt"])}
        prepare = ca.Function(
            f"{spec.c_name}_prepare",
            [fields],
            [ca.vertcat(*(values[f.name] for f in spec.derived))],
            ["fields"],
            ["derived"],
        )
    return LawFunctions(spec=spec, kernel=kernel, features=features, prepare=prepare)
