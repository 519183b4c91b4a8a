"""Which elements a URDF may hold where: misspelled, misplaced and repeated elements.

URDF parsers (urdfdom, yourdfpy) look up the children they know by name and skip every
other element, so ``<axsi>`` for ``<axis>`` silently gives the default axis. This module
compares a file's elements with the URDF specification (ROS wiki urdf/XML, and urdfdom's
``model.cpp``, ``link.cpp``, ``joint.cpp``) plus the extensions vendor files use, and
describes each difference as an :class:`ElementFinding`: a note, or an error.

A near-miss of an element that decides the dynamics (``<axsi>`` for ``<axis>``,
``<inertail>`` for ``<inertial>``: :data:`DYNAMICS`) is an error by default, since the model
would silently take a default; ``--lenient-urdf`` makes it a warning. Every other finding
(vendor extensions such as ``<joint_properties>``, a misspelled ``<visual>`` child, a
repeated element) is a note, and an error under ``--strict-urdf``.
"""

from __future__ import annotations

import difflib
from collections import Counter
from dataclasses import dataclass

from lxml import etree

from ._xmlcheck import quote_name
from .errors import DuplicateElementError, UnknownElementError, URDFError

_SHAPES = frozenset({"box", "cylinder", "sphere", "mesh", "capsule"})
CHILDREN: dict[str, frozenset[str]] = {
    "robot": frozenset(
        {
            "link",
            "joint",
            "material",
            "transmission",
            "gazebo",
            "sensor",
            "model_state",
            "ros2_control",
        }
    ),
    "link": frozenset(
        {"inertial", "visual", "collision", "contact", "self_filter", "collision_checking"}
    ),
    "joint": frozenset(
        {
            "origin",
            "parent",
            "child",
            "axis",
            "calibration",
            "dynamics",
            "limit",
            "mimic",
            "safety_controller",
        }
    ),
    "inertial": frozenset({"origin", "mass", "inertia"}),
    "visual": frozenset({"origin", "geometry", "material"}),
    "collision": frozenset({"origin", "geometry", "material", "verbose"}),
    "geometry": _SHAPES,
    "material": frozenset({"color", "texture"}),
}
"""The children each URDF element may have. Beyond the specification: in ``<link>`` the
PyBullet ``<contact>``, robot_self_filter's ``<self_filter>`` and the old
``<collision_checking>``; in ``<collision>`` a ``<material>`` (exporters write it) and the
old ``<verbose>``; ``<capsule>`` (Drake, sdformat). ``ros2_control`` at the top level."""

OPAQUE = frozenset(
    {
        "transmission",
        "gazebo",
        "sensor",
        "model_state",
        "ros2_control",
        "contact",
        "self_filter",
        "collision_checking",
    }
)
"""Extension elements whose content belongs to other tools: never looked into."""

_LEAVES = frozenset().union(*CHILDREN.values()) - set(CHILDREN) - OPAQUE
"""URDF elements without child elements (``origin``, ``mass``, ``axis``, shapes, ...)."""

_GAZEBO = frozenset(
    {
        "kinematic",
        "gravity",
        "surface",
        "mu1",
        "mu2",
        "kp",
        "kd",
        "fdir1",
        "selfCollide",
        "maxVel",
        "minDepth",
        "maxContacts",
        "dampingFactor",
        "turnGravityOff",
        "provideFeedback",
        "implicitSpringDamper",
        "stopCfm",
        "stopErp",
        "springStiffness",
        "springReference",
        "laserRetro",
        "sensor",
        "plugin",
    }
)
"""Link and joint properties of Gazebo's ``<gazebo reference=...>`` blocks, sometimes
written straight into a link."""

SINGLE: dict[str, frozenset[str]] = {
    "link": frozenset({"inertial"}),
    "inertial": CHILDREN["inertial"],
    "joint": CHILDREN["joint"],
}
"""Children that may appear once: urdfdom and yourdfpy read the first and skip the rest."""

_DEFAULTS = {
    ("joint", "axis"): "the axis defaults to (1, 0, 0)",
    ("joint", "origin"): "the joint origin defaults to the identity",
    ("joint", "limit"): "the joint has no limits",
    ("joint", "dynamics"): "damping and friction default to 0",
    ("joint", "mimic"): "the joint is not a mimic",
    ("link", "inertial"): "the link has no mass",
    ("inertial", "origin"): "the centre of mass defaults to the link origin, axes aligned",
    ("inertial", "mass"): "the mass defaults to 0",
    ("inertial", "inertia"): "the rotational inertia defaults to 0",
}
"""What a model silently gets when the element meant is absent."""

DYNAMICS = frozenset({*_DEFAULTS, ("joint", "parent"), ("joint", "child")})
"""(parent, child) pairs that decide the dynamics: a near-miss of one is an error by default."""


@dataclass(frozen=True)
class ElementFinding:
    """One element that a URDF parser would skip or that is ambiguous.

    Attributes:
        element: where, e.g. ``joint 'j2' <axsi>`` or ``link 'l1' <inertial>``.
        problem: what is wrong, e.g. ``is not a URDF element (did you mean <axis>?)``.
        effect: what armdyn does with it, e.g. ``it is ignored; the axis defaults to ...``.
        tag: the element's tag (the repeated tag for a duplicate).
        suggestion: the likely intended tag, or None.
        count: how often ``tag`` appears (2 or more for a duplicate, else 1).
        line: the element's line in the file (None if unknown).
        decides_dynamics: a near-miss of an element in :data:`DYNAMICS` (an error unless
            ``--lenient-urdf``).
    """

    element: str
    problem: str
    effect: str
    tag: str
    suggestion: str | None = None
    count: int = 1
    line: int | None = None
    decides_dynamics: bool = False

    @property
    def where(self) -> str:
        """The element and its line: ``joint 'j2' <axsi> (line 23)``."""
        return self.element if self.line is None else f"{self.element} (line {self.line})"

    def warning(self) -> str:
        """The one-line note. It names no file: the same URDF gives the same text wherever
        it lies (the manifest records it; the command line prefixes the file)."""
        return f"{self.where}: {self.problem}; {self.effect}"

    def error(self, path: object, strict: bool = False) -> URDFError:
        """The error raised instead of the note: by default for :attr:`decides_dynamics`,
        for every finding under ``--strict-urdf`` (``strict``)."""
        if self.count > 1:
            return DuplicateElementError(path, self.where, self.problem, self.tag, self.count)
        other = (
            "or derive without --strict-urdf"
            if not self.decides_dynamics
            else "or derive with --lenient-urdf"
            + (" instead of --strict-urdf" if strict else "")
            + " to keep it as a warning (the model then takes the default)"
        )
        return UnknownElementError(path, self.where, self.problem, self.tag, self.suggestion, other)


def element_findings(root: etree._Element) -> list[ElementFinding]:
    """Every unknown, misplaced or repeated element below ``<robot>``, parents first.

    Elements in an XML namespace and the content of extension elements (:data:`OPAQUE`)
    are not looked at. Linear in the number of elements; labels are made for findings only.
    """
    findings: list[ElementFinding] = []
    stack = [root]
    while stack:
        el = stack.pop()
        parent = _tag(el)
        allowed = CHILDREN.get(parent, frozenset())
        kids = [c for c in el if isinstance(c.tag, str) and c.tag[:1] != "{"]
        odd = [c for c in kids if c.tag not in allowed]
        if odd:
            present = {_tag(c) for c in kids}
            findings += [_unknown(_label(el), parent, c, allowed, present) for c in odd]
        if parent in SINGLE:
            for tag, n in Counter(_tag(c) for c in kids).items():
                if n > 1 and tag in SINGLE[parent]:
                    second = [c for c in kids if c.tag == tag][1]
                    findings.append(
                        ElementFinding(
                            _label(el),
                            f"has {n} <{tag}> elements",
                            "armdyn uses the first, as urdfdom does",
                            tag,
                            count=n,
                            line=second.sourceline,
                        )
                    )
        stack += [c for c in reversed(kids) if c.tag in allowed and c.tag not in OPAQUE]
    return findings


def _unknown(
    label: str, parent: str, el: etree._Element, allowed: frozenset[str], present: set[str]
) -> ElementFinding:
    tag, line = _tag(el), el.sourceline
    where = f"{label} <{tag}>"
    if parent in _LEAVES:
        return ElementFinding(
            where,
            f"is inside <{parent}>, which has no child elements",
            "it is ignored",
            tag,
            line=line,
        )
    guess = difflib.get_close_matches(tag.lower(), sorted(allowed), n=1, cutoff=0.6)
    suggestion = guess[0] if guess else None
    known = tag in CHILDREN or tag in _LEAVES or tag in OPAQUE
    problem = f"is not allowed in <{parent}>" if known else "is not a URDF element"
    if suggestion is not None:
        problem += f" (did you mean <{suggestion}>?)"
    effect = "it is ignored"
    if parent in ("link", "joint") and tag in _GAZEBO and suggestion is None:
        problem = "is a Gazebo property outside <gazebo>"
        effect = "it is ignored (Gazebo reads it only inside <gazebo reference=...>)"
    if suggestion is not None and suggestion not in present and (parent, suggestion) in _DEFAULTS:
        effect += f", so {_DEFAULTS[parent, suggestion]}"
    near_miss = (
        suggestion is not None
        and not known
        and suggestion not in present
        and (parent, suggestion) in DYNAMICS
    )
    return ElementFinding(
        where, problem, effect, tag, suggestion, line=line, decides_dynamics=near_miss
    )


def _label(el: etree._Element) -> str:
    """``link 'l1' <inertial>``: the nearest link or joint, then the tags down to ``el``."""
    tags: list[str] = []
    node: etree._Element | None = el
    while node is not None and node.tag not in ("link", "joint", "robot"):
        tags.append(f"<{_tag(node)}>")
        node = node.getparent()
    head = (
        "<robot>"
        if node is None or node.tag == "robot"
        else (f"{_tag(node)} {quote_name(node.get('name'))}")
    )
    return " ".join([head, *reversed(tags)])


def _tag(el: etree._Element) -> str:
    """An element's tag: a str for the parsed elements looked at here (lxml types it wider)."""
    return el.tag if isinstance(el.tag, str) else str(el.tag)
