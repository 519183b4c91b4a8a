"""The identified URDF: the model's source URDF with estimated bodies and friction.

Each moving body's ``<inertial>`` (on the child link of its movable joint) is replaced by
the consistent estimate: mass, ``<origin xyz>`` = the COM in the link frame, ``rpy`` 0,
and the inertia about the COM in the link frame. Links merged into that body through
fixed joints lose their ``<inertial>``: the estimate is of the merged body. Each movable
joint's ``<dynamics>`` gets ``damping`` (viscous) and ``friction`` (Coulomb) from the
estimate when the model has those columns; an armature estimate, which URDF cannot hold
(``<dynamics>`` has damping and friction only; MJCF's ``armature`` and Drake's
``drake:rotor_inertia`` are not URDF), goes into a comment in the joint. Everything else
of the file is kept. Numbers are written with ``repr`` (round-trip exact).
"""

from __future__ import annotations

import numpy as np
from lxml import etree

from ..derive._xmlcheck import read_urdf_xml
from ..derive.arrays import FloatArray
from .regression import IdentModel


def body_of(theta: FloatArray) -> tuple[float, FloatArray, FloatArray]:
    """(mass kg, COM (3,) m, inertia about the COM (3, 3) kg m²) of one body's (10,) θ."""
    m = float(theta[0])
    c = np.asarray(theta[1:4]) / m
    i_o = np.array(
        [
            [theta[4], theta[5], theta[7]],
            [theta[5], theta[6], theta[8]],
            [theta[7], theta[8], theta[9]],
        ]
    )
    return m, c, i_o - m * (c @ c * np.eye(3) - np.outer(c, c))


def identified_urdf(im: IdentModel, theta: FloatArray) -> bytes:
    """The URDF bytes of the model's ``source.urdf`` with θ_full ``theta`` (consistent)."""
    _, root = read_urdf_xml(im.model.source_urdf)
    joints = im.model.manifest.joints
    bodies = {j.link for j in joints}
    parent_joint = {_link(j, "child"): j for j in root.findall("joint")}
    links = {link.get("name"): link for link in root.findall("link")}
    for name, link in links.items():  # fixed descendants of a body: merged into it
        node = name
        while (
            node not in bodies
            and node in parent_joint
            and parent_joint[node].get("type") == "fixed"
        ):
            node = _link(parent_joint[node], "parent")
        if node in bodies and node != name:
            for el in link.findall("inertial"):
                link.remove(el)
    for b, j in enumerate(joints):
        _set_inertial(links[j.link], theta[10 * b : 10 * b + 10])
    names = list(im.names)
    by_joint = {el.get("name"): el for el in root.findall("joint")}
    for j in joints:
        values = {
            attr: theta[names.index(f"{j.name}.{p}")]
            for attr, p in (("damping", "fv"), ("friction", "fc"))
            if f"{j.name}.{p}" in names
        }
        if values:
            el = by_joint[j.name]
            dyn = el.find("dynamics")
            if dyn is None:
                dyn = etree.SubElement(el, "dynamics")
            for attr, value in values.items():
                dyn.set(attr, repr(float(value)))
        if f"{j.name}.Ia" in names:  # URDF has no armature element: a comment says it
            value = theta[names.index(f"{j.name}.Ia")]
            by_joint[j.name].append(
                etree.Comment(
                    f" armdyn identify: armature (reflected rotor inertia) {float(value)!r} "
                    "kg m^2 (kg); URDF has no element for it, see estimates.json "
                )
            )
    return etree.tostring(root, xml_declaration=True, encoding="utf-8") + b"\n"


def _link(joint: etree._Element, end: str) -> str | None:
    """The link of a joint's ``<parent>`` or ``<child>`` (derive checked that both exist)."""
    el = joint.find(end)
    return None if el is None else el.get("link")


def _set_inertial(link: etree._Element, theta: FloatArray) -> None:
    m, c, ic = body_of(theta)
    for el in link.findall("inertial"):
        link.remove(el)
    inertial = etree.Element("inertial")
    link.insert(0, inertial)
    etree.SubElement(inertial, "origin", xyz=" ".join(repr(float(x)) for x in c), rpy="0 0 0")
    etree.SubElement(inertial, "mass", value=repr(m))
    etree.SubElement(
        inertial,
        "inertia",
        ixx=repr(float(ic[0, 0])),
        ixy=repr(float(ic[0, 1])),
        ixz=repr(float(ic[0, 2])),
        iyy=repr(float(ic[1, 1])),
        iyz=repr(float(ic[1, 2])),
        izz=repr(float(ic[2, 2])),
    )
