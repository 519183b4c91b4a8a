"""Each body's joint: its pose from q and its unit motions, for 1-dof joints and the
free-flyer base alike (one place, shared by the regressor and the Coriolis matrix)."""

from __future__ import annotations

import casadi as ca

from .floating import FREE_FLYER, NQ_FREE_FLYER, free_flyer_axes, free_flyer_pose
from .spatial import Pair, add, joint_transform, motion_axis, scale
from .tree import KinematicTree


def body_pose(tree: KinematicTree, i: int, q: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Pose (R, p) of body i in its parent's frame (the world's for the free-flyer)."""
    body, k = tree.bodies[i], tree.q_index(i)
    if body.joint_type == FREE_FLYER:
        return free_flyer_pose(q[k : k + NQ_FREE_FLYER])
    return joint_transform(body.placement, body.axis, body.joint_type, q[k])


def body_axes(tree: KinematicTree, i: int) -> list[Pair]:
    """Body i's unit joint motions S in its frame: one per velocity coordinate."""
    body = tree.bodies[i]
    if body.joint_type == FREE_FLYER:
        return free_flyer_axes()
    return [motion_axis(body.axis, body.joint_type)]


def joint_motion(axes: list[Pair], x: ca.SX, first: int) -> Pair:
    """Σ_c S_c x[first + c]: a joint's motion for its coordinates of x."""
    return add(*(scale(S, x[first + c]) for c, S in enumerate(axes)))
