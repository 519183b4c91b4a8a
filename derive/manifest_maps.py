"""The maps between coefficient spaces that a manifest records: base parameters
(θ_b = K θ), the friction columns, and the mimic coupling (q_full = G q + offset).

As in :mod:`derive.manifest_fields`, each record reads its JSON object (``from_json``) and
writes it back (``to_json``) with the same keys in the same order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ._json_values import integer as _integer
from ._json_values import json_list as _list
from ._json_values import json_object as _object
from ._json_values import number as _number
from ._json_values import text as _text


@dataclass(frozen=True)
class BaseMap:
    """Base parameters θ_b = K θ_standard: the standard columns kept, K (r, 10 n), its exact
    rational form, the rank tolerance that found them."""

    columns: tuple[int, ...]
    K: tuple[tuple[float, ...], ...]
    K_exact: tuple[tuple[str, ...], ...]
    rank_tol: float
    note: str = "theta_base = K @ standard_theta; Y_base = Y_standard[:, columns]"

    @classmethod
    def from_json(cls, doc: object) -> BaseMap:
        d = _object(doc, "base")
        return cls(
            tuple(_integer(c, "base column") for c in _list(d.get("columns"), "base")),
            tuple(
                tuple(_number(x, "base K") for x in _list(row, "base K"))
                for row in _list(d.get("K"), "base K")
            ),
            tuple(
                tuple(str(x) for x in _list(row, "base K_exact"))
                for row in _list(d.get("K_exact"), "base K_exact")
            ),
            _number(d.get("rank_tol"), "base rank_tol"),
            _text(d.get("note", cls.note), "base note"),
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "columns": list(self.columns),
            "K": [list(r) for r in self.K],
            "K_exact": [list(r) for r in self.K_exact],
            "rank_tol": self.rank_tol,
            "note": self.note,
        }


@dataclass(frozen=True)
class FrictionColumns:
    """The joint-space columns: kinds per joint, the Coulomb width and its form."""

    kinds: tuple[str, ...]
    coulomb_width: float
    coulomb: str
    columns_per_joint: int

    @classmethod
    def from_json(cls, doc: object) -> FrictionColumns:
        d = _object(doc, "friction")
        return cls(
            tuple(_text(k, "friction kind") for k in _list(d.get("kinds"), "friction")),
            _number(d.get("coulomb_width"), "friction coulomb_width"),
            _text(d.get("coulomb"), "friction coulomb"),
            _integer(d.get("columns_per_joint"), "friction columns_per_joint"),
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "kinds": list(self.kinds),
            "coulomb_width": self.coulomb_width,
            "coulomb": self.coulomb,
            "columns_per_joint": self.columns_per_joint,
        }


@dataclass(frozen=True)
class MimicFollower:
    """One coupled joint: q_follower = multiplier q_leader + offset (``mimics``: the joint
    its ``<mimic>`` names, which may itself follow ``leader``)."""

    follower: str
    leader: str
    multiplier: float
    offset: float
    mimics: str

    def to_json(self) -> dict[str, Any]:
        return {
            "follower": self.follower,
            "leader": self.leader,
            "multiplier": self.multiplier,
            "offset": self.offset,
            "mimics": self.mimics,
        }


@dataclass(frozen=True)
class MimicMap:
    """``--mimic couple``: q_full = G q + offset over the full tree's joints."""

    couplings: tuple[MimicFollower, ...]
    full_joints: tuple[str, ...]
    G: tuple[tuple[float, ...], ...]
    offset: tuple[float, ...]
    mode: str = "couple"
    note: str = (
        "q_full = G @ q + offset, dq_full = G @ dq (v, a alike); tau = G^T tau_full; "
        "the entry points take the reduced vectors"
    )

    @classmethod
    def from_json(cls, doc: object) -> MimicMap:
        d = _object(doc, "mimic")
        couplings = tuple(
            MimicFollower(
                _text(c.get("follower"), "mimic follower"),
                _text(c.get("leader"), "mimic leader"),
                _number(c.get("multiplier"), "mimic multiplier"),
                _number(c.get("offset"), "mimic offset"),
                _text(c.get("mimics"), "mimic mimics"),
            )
            for c in (
                _object(x, "mimic coupling") for x in _list(d.get("couplings"), "mimic couplings")
            )
        )
        return cls(
            couplings,
            tuple(_text(j, "mimic joint") for j in _list(d.get("full_joints"), "mimic")),
            tuple(
                tuple(_number(x, "mimic G") for x in _list(r, "mimic G"))
                for r in _list(d.get("G"), "mimic G")
            ),
            tuple(_number(x, "mimic offset") for x in _list(d.get("offset"), "mimic")),
            _text(d.get("mode", "couple"), "mimic mode"),
            _text(d.get("note", cls.note), "mimic note"),
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "mode": self.mode,
            "couplings": [c.to_json() for c in self.couplings],
            "full_joints": list(self.full_joints),
            "G": [list(r) for r in self.G],
            "offset": list(self.offset),
            "note": self.note,
        }
