"""Mimic joints as constraints (``--mimic couple``): the map from reduced to full coordinates.

A URDF ``<mimic joint="l" multiplier="m" offset="o"/>`` on joint f says q_f = m q_l + o.
Under ``--mimic couple`` the generalized coordinates are the independent joints only (n_r of
them, in the tree's order with the followers left out: Pinocchio's order for its mimic model,
``buildModelFromUrdf(path, mimic=True)``). A chain of mimics resolves to its root leader
(q_f = m₁ (m₂ q_l + o₂) + o₁). With G the constant (n × n_r) matrix of the map and o its
offset,

    q = G q_r + o,   q̇ = G q̇_r,   q̈ = G q̈_r,

and by the principle of virtual work the reduced dynamics are the projections

    Y_r(q_r, q̇_r, v_r, a_r) = Gᵀ Y(G q_r + o, G q̇_r, G v_r, G a_r),
    M_r = Gᵀ M G,   C_r = Gᵀ C G,   g_r = Gᵀ g,   τ_r = Gᵀ τ.

C_r stays Christoffel-consistent (Ṁ_r − 2 C_r = Gᵀ (Ṁ − 2C) G is skew). See docs/derive.md,
"Mimic joints".
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, overload

import casadi as ca
import numpy as np

from .arrays import FloatArray


class _Body(Protocol):
    @property
    def joint(self) -> str: ...

    @property
    def parent(self) -> int: ...

    @property
    def mimic(self) -> str | None: ...

    @property
    def mimic_multiplier(self) -> float: ...

    @property
    def mimic_offset(self) -> float: ...


class _Tree(Protocol):
    """What this module reads of a :class:`derive.tree.KinematicTree` (which holds a
    :class:`Coupling`: the tree module imports this one, not the other way round)."""

    @property
    def bodies(self) -> Sequence[_Body]: ...

    @property
    def joint_names(self) -> list[str]: ...


@dataclass(frozen=True)
class Follower:
    """One coupled joint, resolved to its root leader: q_joint = multiplier q_leader + offset.

    Attributes:
        joint: the follower's URDF joint name.
        leader: the independent joint it follows (the end of a chain of mimics).
        multiplier: m (rad/rad, m/m, or m/rad between a prismatic and a revolute joint).
        offset: o (rad or m).
        mimics: the joint its ``<mimic>`` names (the leader, unless a chain).
        body: its index in the full tree.
    """

    joint: str
    leader: str
    multiplier: float
    offset: float
    mimics: str
    body: int

    def as_dict(self) -> dict[str, Any]:
        """The manifest's record: follower, leader, multiplier, offset (and the direct mimic)."""
        return {
            "follower": self.joint,
            "leader": self.leader,
            "multiplier": self.multiplier,
            "offset": self.offset,
            "mimics": self.mimics,
        }


@dataclass(frozen=True)
class Coupling:
    """q = G q_r + o for a tree with mimic joints (fixed base).

    Attributes:
        independent: full-tree body indices of the reduced coordinates, in order.
        followers: the coupled joints, in tree order.
        G: (n, n_r) constant map of velocities (and of positions, with ``offset``).
        offset: (n,) o, non-zero only on followers.
        dof_parents: (n_r,) parent of each reduced coordinate in M_r's sparsity (-1: none),
            the elimination tree of M_r's pattern (see :func:`_elimination_tree`), for the
            sparse factorization of :mod:`derive.forward`.
    """

    independent: tuple[int, ...]
    followers: tuple[Follower, ...]
    G: FloatArray
    offset: FloatArray
    dof_parents: list[int]

    @property
    def nv(self) -> int:
        """n_r, the number of reduced coordinates."""
        return len(self.independent)

    @overload
    def full(self, x: ca.SX, position: bool = False) -> ca.SX: ...
    @overload
    def full(self, x: FloatArray, position: bool = False) -> FloatArray: ...
    def full(self, x: ca.SX | FloatArray, position: bool = False) -> ca.SX | FloatArray:
        """G x (+ o for a position): full coordinates of reduced ones, SX or numpy (n_r,)."""
        if isinstance(x, ca.SX):
            sx = ca.mtimes(ca.sparsify(ca.DM(self.G)), x)
            return sx + ca.DM(self.offset) if position else sx
        out = self.G @ np.asarray(x, dtype=np.float64)
        return out + self.offset if position else out

    @overload
    def project(self, X: ca.SX) -> ca.SX: ...
    @overload
    def project(self, X: FloatArray) -> FloatArray: ...
    def project(self, X: ca.SX | FloatArray) -> ca.SX | FloatArray:
        """Gᵀ X: full-coordinate rows (forces, regressor rows) onto the reduced ones."""
        if isinstance(X, ca.SX):
            return ca.mtimes(ca.sparsify(ca.DM(self.G.T)), X)
        out: FloatArray = self.G.T @ np.asarray(X, dtype=np.float64)
        return out

    @overload
    def congruence(self, X: ca.SX) -> ca.SX: ...
    @overload
    def congruence(self, X: FloatArray) -> FloatArray: ...
    def congruence(self, X: ca.SX | FloatArray) -> ca.SX | FloatArray:
        """Gᵀ X G of an (n, n) matrix (M, C)."""
        if isinstance(X, ca.SX):
            return ca.mtimes(self.project(X), ca.sparsify(ca.DM(self.G)))
        out: FloatArray = self.G.T @ np.asarray(X, dtype=np.float64) @ self.G
        return out

    def as_dict(self, tree: _Tree) -> dict[str, Any]:
        """The manifest's ``mimic`` record: the couplings and the map q = G q_r + o."""
        return {
            "mode": "couple",
            "couplings": [f.as_dict() for f in self.followers],
            "full_joints": tree.joint_names,
            "G": [[float(x) for x in row] for row in self.G],
            "offset": [float(x) for x in self.offset],
            "note": "q_full = G @ q + offset, dq_full = G @ dq (v, a alike); "
            "tau = G^T tau_full; the entry points take the reduced vectors",
        }


def coupling_of(tree: _Tree) -> Coupling:
    """The coupling of a fixed-base tree whose mimic joints follow their leaders.

    The tree's loader has checked that every mimic names an existing movable joint and that
    no chain of mimics is a cycle.
    """
    index = {b.joint: i for i, b in enumerate(tree.bodies)}
    followers: list[Follower] = []
    for i, b in enumerate(tree.bodies):
        if b.mimic is None:
            continue
        m, o, j = b.mimic_multiplier, b.mimic_offset, index[b.mimic]
        nxt = tree.bodies[j]
        while nxt.mimic is not None:  # q_j = m_j q_k + o_j, so q_i = m m_j q_k + ...
            m, o, j = m * nxt.mimic_multiplier, m * nxt.mimic_offset + o, index[nxt.mimic]
            nxt = tree.bodies[j]
        followers.append(Follower(b.joint, tree.bodies[j].joint, float(m), float(o), b.mimic, i))
    leaders = {f.body: index[f.leader] for f in followers}
    independent = tuple(i for i in range(len(tree.bodies)) if i not in leaders)
    column = {i: c for c, i in enumerate(independent)}
    G = np.zeros((len(tree.bodies), len(independent)))
    offset = np.zeros(len(tree.bodies))
    for i, c in column.items():
        G[i, c] = 1.0
    for f in followers:
        G[f.body, column[leaders[f.body]]] = f.multiplier
        offset[f.body] = f.offset
    return Coupling(independent, tuple(followers), G, offset, _elimination_tree(tree, G))


def _elimination_tree(tree: _Tree, G: FloatArray) -> list[int]:
    """Parents of M_r = Gᵀ M G's coordinates such that eliminating from the last coordinate
    to the first (:func:`derive.forward.ltdl_factor`) fills in only ancestor pairs.

    M[i, j] ≠ 0 only where joint i is joint j, an ancestor or a descendant; M_r[r, s] ≠ 0
    where some joint of r's (a leader and its followers) and some of s's are so related.
    Eliminating coordinate k joins its lower neighbours; its parent is the highest of them
    (the elimination tree of the pattern). Without mimic joints it is the kinematic tree.
    """
    n, n_r = G.shape
    related = np.eye(n, dtype=bool)
    for i, b in enumerate(tree.bodies):
        j = b.parent
        while j >= 0:
            related[i, j] = related[j, i] = True
            j = tree.bodies[j].parent
    members = G != 0.0
    pattern = (members.T.astype(int) @ related.astype(int) @ members.astype(int)) > 0
    lower = [{j for j in range(k) if pattern[k, j]} for k in range(n_r)]
    parents = [-1] * n_r
    for k in reversed(range(n_r)):
        if lower[k]:
            parents[k] = max(lower[k])
            lower[parents[k]] |= lower[k] - {parents[k]}
    return parents
