"""A payload at a named link: where it sits on the model's bodies, and its parameters.

The generated model has one body per movable joint, with the links fixed to it merged in
(``derive.tree``). A payload may be attached to any URDF link, a merged one included (a tool
flange such as UR's ``tool0`` or Panda's ``panda_hand``): its frame is found by composing
the fixed joints' origins of the generated folder's ``source.urdf`` up to the body.

The default place is the tool: the origin of the last body of a chain, or, for a tree such
as an arm with two fingers, of the deepest body that carries every leaf body (Panda's
``panda_link7``, which carries the hand and both fingers).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..derive._xmlcheck import parse_floats, read_urdf_xml
from ..derive.inertia import pack_theta, point_mass_theta, transform_theta
from ..derive.loader import CompiledModel

SOURCE_URDF = "source.urdf"


@dataclass(frozen=True)
class Placement:
    """Where a payload sits on the model.

    Attributes:
        link: the URDF link named (or the tool's link).
        body: index of the model's body (q order) that carries the link.
        T: (4, 4) pose of the link's frame in the body's frame.
    """

    link: str
    body: int
    T: np.ndarray


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _origin(path: object, joint) -> np.ndarray:
    T = np.eye(4)
    el = joint.find("origin")
    if el is not None:
        xyz = parse_floats(path, el, "xyz", 3) or [0.0, 0.0, 0.0]
        rpy = parse_floats(path, el, "rpy", 3) or [0.0, 0.0, 0.0]
        T[:3, :3] = _rpy(*rpy)
        T[:3, 3] = xyz
    return T


def link_placements(model: CompiledModel) -> dict[str, Placement]:
    """Every link of the model's URDF that a body carries: link name -> Placement.

    Links fixed to the base (not moved by any joint) are left out: a payload there changes
    nothing.
    """
    path = model.folder / SOURCE_URDF
    _, root = read_urdf_xml(path)
    joints: dict[str, tuple] = {}
    for j in root.findall("joint"):
        child = j.find("child")
        parent = j.find("parent")
        name = None if child is None else child.get("link")
        if name is not None and parent is not None:
            joints[name] = (j, parent.get("link"))
    body_of = {b.link: i for i, b in enumerate(model.manifest.joints)}
    out: dict[str, Placement] = {}
    for link in joints:
        T, cur = np.eye(4), link
        while cur not in body_of:
            if cur not in joints:  # reached the base: fixed to the world
                break
            j, parent = joints[cur]
            T = _origin(path, j) @ T
            cur = parent
        else:
            out[link] = Placement(link, body_of[cur], T)
    for link, body in body_of.items():
        out[link] = Placement(link, body, np.eye(4))
    return out


def tool_body(model: CompiledModel) -> int:
    """The body of the tool: the deepest body on the path of every leaf body."""
    joints = model.manifest.joints
    parents = {j.name: j.parent for j in joints}
    index = {j.name: i for i, j in enumerate(joints)}
    has_child = {p for p in parents.values() if p is not None}
    leaves = [name for name in parents if name not in has_child]

    def chain(name: str | None) -> list[int]:
        out = []
        while name is not None:
            out.append(index[name])
            name = parents[name]
        return out[::-1]

    paths = [chain(leaf) for leaf in leaves]
    common = 0
    while all(len(p) > common for p in paths) and len({p[common] for p in paths}) == 1:
        common += 1
    return paths[0][common - 1] if common else paths[0][-1]


def robot_mass(model: CompiledModel) -> float:
    """Mass of the moving bodies, kg (links fixed to the base are not counted)."""
    return float(np.sum(model.standard_theta[0::10]))


def payload_block(
    mass: float, point: Sequence[float], T: np.ndarray, inertia: Sequence[float] | None = None
) -> np.ndarray:
    """(10,) standard parameters, in a body's frame, of a payload given in a link's frame.

    Args:
        mass: kg (>= 0).
        point: (3,) its centre of mass in the link's frame, m.
        T: (4, 4) the link's frame in the body's frame.
        inertia: its rotational inertia about its centre of mass, link axes, as
            [ixx, ixy, ixz, iyy, iyz, izz] (kg m^2, URDF's order); None for a point mass.
    """
    p = np.asarray(point, dtype=float)
    theta = point_mass_theta(float(mass), p)
    if inertia is not None:
        ixx, ixy, ixz, iyy, iyz, izz = (float(x) for x in inertia)
        ic = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        theta = theta + pack_theta(0.0, np.zeros(3), ic)
    if np.array_equal(T, np.eye(4)):  # the body's own frame: no rounding at all
        return theta
    return transform_theta(theta, T)


def add_to_body(model: CompiledModel, body: int, block: np.ndarray) -> np.ndarray:
    """θ of the model's arm with ``block`` (10,) added to body ``body``'s standard block.

    Returns:
        (p,) in the model's own parameterization: for base parameters K (θ_standard +
        block), then any friction parameters unchanged.
    """
    std = model.standard_theta.copy()
    b = body % model.nv
    std[10 * b : 10 * b + 10] += block
    inertial = std if model.base_map is None else model.base_map @ std
    return np.concatenate([inertial, model.theta[inertial.size :]])
