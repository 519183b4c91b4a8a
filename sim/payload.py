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

from ..derive._xmlcheck import read_urdf_xml
from ..derive.inertia import pack_theta, point_mass_theta, transform_theta
from ..derive.loader import CompiledModel
from ..derive.urdf_model import Robot, parse_robot


@dataclass(frozen=True)
class Placement:
    """Where a payload sits on the model.

    Attributes:
        link: the URDF link named (or the tool's link).
        body: index of the model's body (q order) that carries the link.
        T: (4, 4) pose of the link's frame in the body's frame.
        depth: fixed joints between the link and the body's own link (0: the body's).
    """

    link: str
    body: int
    T: np.ndarray
    depth: int = 0


def _robot(model: CompiledModel) -> Robot:
    """The elements of the generated folder's ``source.urdf`` (checked when it was derived)."""
    _, root = read_urdf_xml(model.source_urdf)
    return parse_robot(root)


def link_placements(model: CompiledModel, robot: Robot | None = None) -> dict[str, Placement]:
    """Every link of the model's URDF that a body carries: link name -> Placement.

    Links fixed to the base (not moved by any joint) are left out: a payload there changes
    nothing. ``robot``: the URDF's elements, if already read.
    """
    robot = _robot(model) if robot is None else robot
    joint_of = {j.child: j for j in robot.joints}
    body_of = {b.link: i for i, b in enumerate(model.manifest.joints)}
    out: dict[str, Placement] = {}
    for link in joint_of:
        T, cur, depth = np.eye(4), link, 0
        while cur not in body_of:
            if cur not in joint_of:  # reached the base: fixed to the world
                break
            j = joint_of[cur]
            T = (np.eye(4) if j.origin is None else j.origin) @ T
            cur, depth = j.parent, depth + 1
        else:
            out[link] = Placement(link, body_of[cur], T, depth)
    for link, body in body_of.items():
        out[link] = Placement(link, body, np.eye(4))
    return out


def tool_body(model: CompiledModel) -> int:
    """The body of the tool: the deepest body on the path of every leaf body; where the
    leaves share none (branches from the base: two arms, an arm and a head), the leaf of
    the longest branch (the first of equals)."""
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
    if common:
        return paths[0][common - 1]
    return max(paths, key=len)[-1]  # branches from the base (two arms, a head): the longest


TIP = "tip"
"""A payload's ``link`` that names the chain's tip on any arm (:func:`tip_link`)."""


def tip_link(model: CompiledModel) -> str:
    """The chain's tip: of the leaf links fixed to the tool's body (:func:`tool_body`), the
    deepest (by fixed joints) that is a frame, not a part (no mass: UR's ``tool0`` or
    ``ee_link``, Panda's ``panda_hand_tcp``, Kinova's ``..._end_effector``); failing that the
    deepest leaf with mass, and failing that the body's own link. Ties go to the first in
    the URDF."""
    body = tool_body(model)
    robot = _robot(model)
    massless = {
        link.name
        for link in robot.links
        if link.inertial is None or not link.inertial.mass  # no <mass>, or 0 kg
    }
    parents = {j.parent for j in robot.joints}
    best: tuple[int, int, str] = (0, 0, model.manifest.joints[body].link)
    for place in link_placements(model, robot).values():
        if place.body != body or place.depth == 0 or place.link in parents:
            continue  # another body's link, the body's own, or a link that carries more
        rank = (1 if place.link in massless else 0, place.depth, place.link)
        if rank[:2] > best[:2]:
            best = rank
    return best[2]


NOMINAL_UNCERTAINTY = 0.1
"""The share of its own size by which each body's nominal parameters are taken to be
uncertain (:func:`prior_uncertainty`)."""
_MIN_LENGTH = 0.01
"""m: the smallest length scale of a body (a point mass at its joint axis has none)."""


def prior_uncertainty(
    model: CompiledModel, body: int, mass: float, point: Sequence[float]
) -> np.ndarray:
    """(p,) the prior standard deviation of each parameter, in the model's units.

    Body b of mass m_b and length ℓ_b (its radius of gyration about its origin,
    sqrt(tr I_o / 2 m_b), at least 1 cm) has its mass uncertain by
    :data:`NOMINAL_UNCERTAINTY` m_b, its first moments by that times m_b ℓ_b and its
    inertias by that times m_b ℓ_b²; the body carrying the payload adds the payload's
    size: ``mass``, ``mass`` ℓ and ``mass`` ℓ² with ℓ = max(|point|, ℓ_b), the point in the
    body's frame (m). Base parameters add the variances of the standard ones they combine;
    friction and offset parameters get 0 (not adapted by a derived Γ).
    """
    std = model.standard_theta
    sigma = np.zeros_like(std)
    for b in range(std.size // 10):
        blk = std[10 * b : 10 * b + 10]
        mb, trace = float(blk[0]), float(blk[4] + blk[6] + blk[9])
        lb = max(math.sqrt(max(trace, 0.0) / (2.0 * mb)) if mb > 0.0 else 0.0, _MIN_LENGTH)
        sig = NOMINAL_UNCERTAINTY * mb * np.array([1.0, lb, lb, lb] + [lb * lb] * 6)
        if b == body % model.nv and mass > 0.0:
            lp = max(float(np.linalg.norm(point)), lb)
            sig = sig + mass * np.array([1.0, lp, lp, lp] + [lp * lp] * 6)
        sigma[10 * b : 10 * b + 10] = sig
    if model.base_map is not None:
        sigma = np.sqrt(model.base_map**2 @ sigma**2)
    return np.concatenate([sigma, np.zeros(model.n_params - sigma.size)])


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
