"""Base (minimal) parameters: the identifiable combinations of the standard ones.

Regressors stacked over seeded random states are factored by QR with column pivoting;
the first r pivoted columns (r = numerical rank) are independent and the others are exact
linear combinations of them, Y_2 = Y_1 β. Then Y θ = Y_1 (θ_1 + β θ_2), so the base
regressor is Y_b = Y_1 (a subset of Y's columns: cheaper code) and θ_b = K θ with
K = [I β] in the pivoted order. Coefficients that are rationals of small denominator within
rounding (the classic regrouping rules on decimal URDF geometry) are recorded exactly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from typing import Any, Protocol

import numpy as np

from .arrays import FloatArray
from .floating import FREE_FLYER, random_base
from .tree import KinematicTree

RANK_TOL = 1e-9
"""A pivot |R_kk| below RANK_TOL · |R_00| counts as zero (columns are scaled to unit norm)."""

N_STATES = 60
"""Random states stacked to identify the base parameters."""
_MAX_DENOMINATOR = 100_000
Sampler = Callable[[np.random.Generator, int], FloatArray]
"""``sample_q(rng, count) -> (count, nq)`` random configurations."""


class MappableRegressor(Protocol):
    """What :func:`base_parameters` calls: ``regressor.map(N)(q, dq, v, a)`` on (n, N)
    inputs gives the N regressors side by side (a CasADi Function, or identify's W_full)."""

    def map(self, n: int, /) -> Callable[..., Any]: ...


def position_range(tree: KinematicTree) -> tuple[FloatArray, FloatArray]:
    """(n,) lower and upper joint positions for random states: the limits, else ±π.

    Joints only: a free-flyer base has no range (:func:`random_configurations`);
    with coupled mimic joints, the independent joints' (the leaders' limits).
    """
    cp = tree.coupling
    joints = [tree.bodies[i] for i in (tree.joint_bodies if cp is None else cp.independent)]
    lo = np.array([b.lower if b.lower is not None else -np.pi for b in joints])
    hi = np.array([b.upper if b.upper is not None else np.pi for b in joints])
    return lo, hi


def random_configurations(tree: KinematicTree, rng: np.random.Generator, count: int) -> FloatArray:
    """(count, nq) random configurations of a tree: the base by
    :func:`derive.floating.random_base` (if it floats), each joint uniform within its limits
    (±π where it has none)."""
    joints = [b for b in tree.bodies if b.joint_type != FREE_FLYER]
    lo = np.array([b.lower if b.lower is not None else -np.pi for b in joints])
    hi = np.array([b.upper if b.upper is not None else np.pi for b in joints])
    q = rng.uniform(lo, hi, (count, len(joints)))
    return np.hstack([random_base(rng, count), q]) if tree.floating else q


@dataclass(frozen=True)
class BaseParameters:
    """The map from standard to base parameters.

    Attributes:
        columns: (r,) indices of the standard parameters kept as base columns of Y.
        K: (r, p) matrix with θ_b = K θ.
        K_exact: K's entries as strings: rationals (``"17/40"``) where exact, else repr.
        names: (r,) names, e.g. ``link2.Izz + 1/4 link3.m``: first the standard parameter
            whose column Y_b keeps, then what it absorbs.
        rank_tol: the relative rank tolerance used.
    """

    columns: tuple[int, ...]
    K: FloatArray
    K_exact: tuple[tuple[str, ...], ...]
    names: tuple[str, ...]
    rank_tol: float

    @property
    def rank(self) -> int:
        """Number of base parameters r."""
        return len(self.columns)


def base_parameters(
    regressor: MappableRegressor,
    n: int,
    param_names: list[str],
    q_range: tuple[FloatArray, FloatArray],
    seed: int = 0,
    n_states: int = N_STATES,
    rank_tol: float = RANK_TOL,
    sample_q: Sampler | None = None,
) -> BaseParameters:
    """Find the base parameters of a regressor numerically.

    Args:
        regressor: ``regressor(q, dq, v, a) -> Y`` (n, p).
        n: number of velocity coordinates (joints, + 6 for a free-flyer base).
        param_names: (p,) names of the standard parameters.
        q_range: lower and upper (n,) bounds of the random joint positions.
        seed: seed of the random states.
        n_states: number of states stacked.
        rank_tol: relative rank tolerance on the pivots of R.
        sample_q: ``sample_q(rng, count) -> (count, nq)`` configurations, instead of
            uniform ones within ``q_range`` (a free-flyer base needs unit quaternions).
    """
    rng = np.random.default_rng(seed)
    lo, hi = q_range
    mapped = regressor.map(n_states)
    if sample_q is None:
        q = rng.uniform(lo[:, None], hi[:, None], (n, n_states))
    else:
        q = np.asarray(sample_q(rng, n_states)).T
    dq, v, a = (rng.uniform(-2.0, 2.0, (n, n_states)) for _ in range(3))
    Y = np.asarray(mapped(q, dq, v, a))  # (n, p * n_states), blocks side by side
    p = len(param_names)
    W = np.vstack(np.hsplit(Y, n_states))
    norms = np.linalg.norm(W, axis=0)
    # Columns that are zero up to rounding stay zero: scaling them up would add noise rank.
    zero = norms <= rank_tol * max(norms.max(initial=0.0), 1e-300)
    scale = np.where(zero, 1.0, norms)
    W = np.where(zero[None, :], 0.0, W / scale)
    import scipy.linalg  # here: a derive with standard parameters never needs it (0.2 s)

    _, R, piv = scipy.linalg.qr(W, mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    r = int(np.sum(diag > rank_tol * diag[0])) if diag.size and diag[0] > 0 else 0
    indep, dep = piv[:r], piv[r:]
    beta_scaled = scipy.linalg.solve_triangular(R[:r, :r], R[:r, r:])
    beta = beta_scaled * scale[dep][None, :] / scale[indep][:, None]
    order = np.argsort(indep)  # base parameters in the standard order of their columns
    indep, beta = indep[order], beta[order]
    K = np.zeros((r, p))
    K[np.arange(r), indep] = 1.0
    K[:, dep] = beta
    exact = tuple(tuple(_exact(x) for x in row) for row in K)
    K = np.array(
        [
            [float(Fraction(s)) if "/" in s or s.lstrip("-").isdigit() else float(s) for s in row]
            for row in exact
        ]
    )
    names = tuple(_name(row, param_names, int(col)) for row, col in zip(exact, indep, strict=True))
    return BaseParameters(
        columns=tuple(int(i) for i in indep), K=K, K_exact=exact, names=names, rank_tol=rank_tol
    )


def _exact(x: float) -> str:
    """A rational of small denominator if it matches x to rounding, else x's repr."""
    if abs(x) < 1e-13:
        return "0"
    frac = Fraction(x).limit_denominator(_MAX_DENOMINATOR)
    if abs(float(frac) - x) <= 1e-11 * max(1.0, abs(x)):
        return str(frac)
    return repr(float(x))


def _name(row: tuple[str, ...], param_names: list[str], kept: int) -> str:
    """``kept + c1 other1 + ...``: the standard parameter whose column Y_b keeps comes first."""
    terms = [param_names[kept]]
    for j, (coef, pname) in enumerate(zip(row, param_names, strict=True)):
        if coef == "0" or j == kept:
            continue
        if coef == "1":
            terms.append(pname)
        elif coef == "-1":
            terms.append(f"-{pname}")
        else:
            terms.append(f"{coef} {pname}")
    return " + ".join(terms).replace("+ -", "- ")
