"""The typed records nested in a manifest: joints and their limits, the URDF's source, the C
files and the layouts (the maps between coefficient spaces: :mod:`derive.manifest_maps`).

Each record reads its JSON object (``from_json``: checked, a :class:`ValueError` naming what
is wrong) and writes it back (``to_json``) with the same keys in the same order, so that a
manifest is byte-identical whether it was built or read. Defaults of absent limits live
here, in :class:`Limits`, and nowhere else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ._json_values import integer as _integer
from ._json_values import json_list as _list
from ._json_values import json_object as _object
from ._json_values import optional_number as _optional_number
from ._json_values import optional_text as _optional_text
from ._json_values import text as _text

FREE_RANGE = (-math.pi, math.pi)
"""Range (rad) a joint without position limits (continuous) is taken to cover where a range
is needed (random states, references, identification grids)."""


@dataclass(frozen=True)
class Limits:
    """What the URDF allows one joint (None: not given).

    A velocity or effort of 0 (or below) is taken as not given, as URDF files write 0 for
    "no limit"; a continuous joint has no range.
    """

    lower: float | None = None
    upper: float | None = None
    velocity: float | None = None
    effort: float | None = None

    @property
    def has_range(self) -> bool:
        """Both position limits given."""
        return self.lower is not None and self.upper is not None

    @property
    def range(self) -> tuple[float, float]:
        """(lower, upper) in rad or m; :data:`FREE_RANGE` without limits."""
        if self.lower is None or self.upper is None:
            return FREE_RANGE
        return (self.lower, self.upper)


@dataclass(frozen=True)
class Joint:
    """One joint of the model's coordinates, as the manifest lists it.

    Attributes:
        name, type: the URDF joint (``revolute``, ``continuous``, ``prismatic``, or
            ``free-flyer`` for a floating base).
        link: its child link (the body it moves).
        parent: the joint of the parent body, None at the root.
        lower, upper, velocity, effort: the URDF's ``<limit>`` as written (None: absent);
            :attr:`limits` applies the defaults.
        mimic: the joint it mimics (kept independent), or None.
    """

    name: str
    type: str
    link: str
    parent: str | None
    lower: float | None
    upper: float | None
    velocity: float | None
    effort: float | None
    mimic: str | None = None

    @property
    def limits(self) -> Limits:
        """The limits with the one set of defaults (:class:`Limits`)."""

        def positive(x: float | None) -> float | None:
            return x if x is not None and x > 0 else None

        return Limits(self.lower, self.upper, positive(self.velocity), positive(self.effort))

    @classmethod
    def from_json(cls, doc: object, what: str = "joint") -> Joint:
        d = _object(doc, what)
        name, kind = _text(d.get("name"), f"{what} name"), _text(d.get("type"), f"{what} type")
        link = _text(d.get("link"), f"{what} link")
        parent = _optional_text(d.get("parent"), f"{what} parent")
        lower, upper, velocity, effort = (
            _optional_number(d.get(k), f"{what} {k}")
            for k in ("lower", "upper", "velocity", "effort")
        )
        return cls(
            name,
            kind,
            link,
            parent,
            lower,
            upper,
            velocity,
            effort,
            mimic=_optional_text(d.get("mimic"), f"{what} mimic"),
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "type": self.type,
            "link": self.link,
            "parent": self.parent,
            "lower": self.lower,
            "upper": self.upper,
            "velocity": self.velocity,
            "effort": self.effort,
            "mimic": self.mimic,
        }


@dataclass(frozen=True)
class UrdfSource:
    """The URDF a folder was derived from: its label (as the user named it, never an
    absolute path) and the sha256 of its bytes."""

    path: str
    sha256: str

    @classmethod
    def from_json(cls, doc: object) -> UrdfSource:
        d = _object(doc, "urdf")
        return cls(_text(d.get("path"), "urdf path"), _text(d.get("sha256"), "urdf sha256"))

    def to_json(self) -> dict[str, Any]:
        return {"path": self.path, "sha256": self.sha256}


OPT_LEVELS = ("-O1", "-O2")
"""Optimization levels a manifest may ask for (appended to the loader's flags). Anything
else is refused: the manifest is not hashed, so it must not pass flags to the compiler."""


@dataclass(frozen=True)
class CFiles:
    """The C of a folder and how it is compiled.

    Attributes:
        header, source: file names.
        parts: function groups compiled at the same time (``-DARMDYN_PART=k``).
        opt: the optimization level of large files (:data:`OPT_LEVELS`), or None (the
            loader's).
        opt_from_part: the first part ``opt`` applies to (the parts before get -O2), or
            None: every part.
        regressor: ``loops`` when the regressor is the loop form, else None.
    """

    header: str
    source: str
    parts: int = 1
    opt: str | None = None
    opt_from_part: int | None = None
    regressor: str | None = None

    @classmethod
    def from_json(cls, doc: object) -> CFiles:
        d = _object(doc, "c_files")
        parts = _integer(d.get("parts", 1), "c_files parts")
        opt = _optional_text(d.get("opt"), "c_files opt")
        if opt is not None and opt not in OPT_LEVELS:
            raise ValueError(f"c_files opt {opt[:20]!r} is not one of {', '.join(OPT_LEVELS)}")
        first = d.get("opt_from_part")
        if first is not None and not (
            not isinstance(first, bool) and isinstance(first, int) and 2 <= first <= parts
        ):
            raise ValueError(
                f"c_files opt_from_part {str(first)[:20]!r} is not a part from 2 to {parts}"
            )
        return cls(
            _text(d.get("header"), "c_files header"),
            _text(d.get("source"), "c_files source"),
            parts,
            opt,
            first,
            _optional_text(d.get("regressor"), "c_files regressor"),
        )

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"header": self.header, "source": self.source, "parts": self.parts}
        for key in ("opt", "opt_from_part", "regressor"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        return out


@dataclass(frozen=True)
class EntryLayout:
    """How one entry point's arguments are laid out: input names, each output's name and
    shape (row-major; a single output's name is not recorded: ""), and a note."""

    inputs: tuple[str, ...]
    outputs: tuple[tuple[str, tuple[int, ...]], ...]
    single: bool
    note: str | None = None
    order: str = "row-major"

    @property
    def shapes(self) -> list[tuple[int, ...]]:
        """The outputs' shapes, in C argument order."""
        return [shape for _, shape in self.outputs]

    @classmethod
    def from_json(cls, doc: object, key: str) -> EntryLayout:
        d = _object(doc, f"layout {key}")
        inputs = tuple(
            _text(x, f"layout {key} input") for x in _list(d.get("inputs"), f"layout {key} inputs")
        )
        if "outputs" in d:
            outs = tuple(
                (
                    _text(_object(o, f"layout {key} output").get("name"), "output name"),
                    _shape(o.get("shape"), key),
                )
                for o in _list(d["outputs"], f"layout {key} outputs")
            )
            single = False
        else:
            outs, single = (("", _shape(d.get("shape"), key)),), True
        return cls(
            inputs,
            outs,
            single,
            _optional_text(d.get("note"), f"layout {key} note"),
            _text(d.get("order", "row-major"), f"layout {key} order"),
        )

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = (
            {"shape": list(self.outputs[0][1])}
            if self.single
            else {"outputs": [{"name": n, "shape": list(s)} for n, s in self.outputs]}
        )
        out.update({"order": self.order, "inputs": list(self.inputs)})
        if self.note is not None:
            out["note"] = self.note
        return out


def _shape(value: object, key: str) -> tuple[int, ...]:
    return tuple(_integer(x, f"layout {key} shape") for x in _list(value, f"layout {key} shape"))


@dataclass(frozen=True)
class Layouts:
    """The manifest's ``layouts``: per entry point its :class:`EntryLayout`, per input name
    its size in doubles, and the batch entry point's record (kept as written)."""

    entries: dict[str, EntryLayout] = field(default_factory=dict)
    inputs: dict[str, int] = field(default_factory=dict)
    batch: dict[str, dict[str, Any]] = field(default_factory=dict)

    @classmethod
    def from_json(cls, doc: object) -> Layouts:
        d = _object(doc, "layouts")
        entries, inputs, batch = {}, {}, {}
        for key, value in d.items():
            if isinstance(value, list):  # an input: [size]
                if len(value) != 1:
                    raise ValueError(f"layout {key} is not [size]")
                inputs[key] = _integer(value[0], f"layout {key} size")
            elif isinstance(value, dict) and "symbol" in value:
                batch[key] = value
            else:
                entries[key] = EntryLayout.from_json(value, key)
        return cls(entries, inputs, batch)

    def to_json(self) -> dict[str, Any]:
        return {
            **{k: e.to_json() for k, e in self.entries.items()},
            **{k: [n] for k, n in self.inputs.items()},
            **self.batch,
        }
