"""The URDF elements the tree is built from, read from the checked XML with lxml.

:func:`derive.reader.load_tree` used to hand the XML to yourdfpy, whose import alone takes
about 0.6 s (it loads trimesh for meshes armdyn never reads): a fifth of a Panda derive
(docs/performance.md, "Derive time"). The few elements the dynamics need are read here
instead, as yourdfpy reads them (its ``URDF._parse_*``: the first of repeated elements, the
same defaults); ``tests/test_urdf_model.py`` keeps yourdfpy as the reference on every URDF
of example-robot-data and the test corpus. The XML has passed :mod:`derive._xmlcheck` and
:mod:`derive.tree_checks` first: numbers are plain decimals, required elements exist.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from lxml import etree

from .arrays import FloatArray


@dataclass(frozen=True)
class Inertial:
    """``<inertial>``: the COM frame (4, 4) or None, the mass (kg) or None, the rotational
    inertia about the COM (3, 3) kg m² or None."""

    origin: FloatArray | None
    mass: float | None
    inertia: FloatArray | None


@dataclass(frozen=True)
class Link:
    """``<link>``: its name and inertial."""

    name: str
    inertial: Inertial | None


@dataclass(frozen=True)
class Limit:
    """``<limit>``: each attribute as written (None: absent)."""

    effort: float | None
    velocity: float | None
    lower: float | None
    upper: float | None


@dataclass(frozen=True)
class Dynamics:
    """``<dynamics>``: damping and friction as written (None: absent)."""

    damping: float | None
    friction: float | None


@dataclass(frozen=True)
class Mimic:
    """``<mimic>``: the joint followed, the multiplier and offset (defaults 1 and 0)."""

    joint: str
    multiplier: float
    offset: float


@dataclass(frozen=True)
class Joint:
    """``<joint>``: as the tree needs it (``origin`` (4, 4) or None; ``axis`` (3,), default
    x)."""

    name: str
    type: str
    parent: str
    child: str
    origin: FloatArray | None
    axis: FloatArray
    limit: Limit | None
    dynamics: Dynamics | None
    mimic: Mimic | None


@dataclass(frozen=True)
class Robot:
    """``<robot>``: its name, links and joints in file order."""

    name: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]


def parse_robot(root: etree._Element) -> Robot:
    """The robot of a checked ``<robot>`` element (its name set)."""
    return Robot(
        str(root.get("name")),
        tuple(_link(el) for el in root.findall("link")),
        tuple(_joint(el) for el in root.findall("joint")),
    )


def origin_matrix(xyz: tuple[float, ...], rpy: tuple[float, ...]) -> FloatArray:
    """The (4, 4) transform of an ``<origin>``: translation xyz, then fixed-axis roll, pitch
    and yaw, R = Rz(yaw) Ry(pitch) Rx(roll) (the URDF specification's convention)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    T = np.eye(4)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    T[:3, 3] = xyz
    return T


def _floats(text: str | None, default: str) -> tuple[float, ...]:
    return tuple(float(x) for x in (default if text is None else text).split())


def _number(el: etree._Element, attr: str, default: float | None = None) -> float | None:
    text = el.get(attr)
    return default if text is None else float(text)


def _origin(el: etree._Element | None) -> FloatArray | None:
    if el is None:
        return None
    return origin_matrix(_floats(el.get("xyz"), "0 0 0"), _floats(el.get("rpy"), "0 0 0"))


def _link(el: etree._Element) -> Link:
    inertial = el.find("inertial")
    return Link(str(el.get("name")), None if inertial is None else _inertial(inertial))


def _inertial(el: etree._Element) -> Inertial:
    mass, inertia = el.find("mass"), el.find("inertia")
    ic = None
    if inertia is not None:
        xx, xy, xz, yy, yz, zz = (
            float(inertia.get(k, d))
            for k, d in (
                ("ixx", "1"),
                ("ixy", "0"),
                ("ixz", "0"),
                ("iyy", "1"),
                ("iyz", "0"),
                ("izz", "1"),
            )
        )
        ic = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    return Inertial(
        _origin(el.find("origin")), None if mass is None else _number(mass, "value", 0.0), ic
    )


def _joint(el: etree._Element) -> Joint:
    parent, child = el.find("parent"), el.find("child")
    axis, limit, dynamics, mimic = (el.find(t) for t in ("axis", "limit", "dynamics", "mimic"))
    return Joint(
        str(el.get("name")),
        str(el.get("type")),
        str(None if parent is None else parent.get("link")),
        str(None if child is None else child.get("link")),
        _origin(el.find("origin")),
        np.array(_floats(None if axis is None else axis.get("xyz"), "1 0 0")),
        None
        if limit is None
        else Limit(*(_number(limit, k) for k in ("effort", "velocity", "lower", "upper"))),
        None
        if dynamics is None
        else Dynamics(_number(dynamics, "damping"), _number(dynamics, "friction")),
        None
        if mimic is None
        else Mimic(
            str(mimic.get("joint")),
            float(mimic.get("multiplier", "1")),
            float(mimic.get("offset", "0")),
        ),
    )
