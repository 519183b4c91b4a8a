"""Standard inertial parameters of one body: packing and change of frame.

θ = [m, m cx, m cy, m cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] with the rotational inertia about
the frame's origin, in the frame's axes: Pinocchio's ``Inertia.toDynamicParameters`` order.
"""

from __future__ import annotations

import numpy as np

from .arrays import FloatArray


def pack_theta(m: float, h: FloatArray, i_o: FloatArray) -> FloatArray:
    """(10,) θ from mass m (kg), first moment h = m c (3,) and inertia about the origin (3, 3)."""
    return np.array(
        [m, h[0], h[1], h[2], i_o[0, 0], i_o[0, 1], i_o[1, 1], i_o[0, 2], i_o[1, 2], i_o[2, 2]]
    )


def transform_theta(theta: FloatArray, T: FloatArray) -> FloatArray:
    """Express a body's (10,) parameters, given in a child frame, in a parent frame.

    Args:
        theta: parameters about the child frame's origin, child axes.
        T: (4, 4) pose of the child frame in the parent frame.
    """
    m, h = theta[0], theta[1:4]
    i_o = np.array(
        [
            [theta[4], theta[5], theta[7]],
            [theta[5], theta[6], theta[8]],
            [theta[7], theta[8], theta[9]],
        ]
    )
    R, p = T[:3, :3], T[:3, 3]
    h_rot = R @ h
    i_rot = R @ i_o @ R.T
    # Parallel axis theorem for a shift of the reference point by -p.
    i_new = (
        i_rot
        + m * (p @ p * np.eye(3) - np.outer(p, p))
        + (2 * (p @ h_rot) * np.eye(3) - np.outer(p, h_rot) - np.outer(h_rot, p))
    )
    return pack_theta(m, h_rot + m * p, i_new)


def point_mass_theta(mass: float, point: FloatArray) -> FloatArray:
    """(10,) θ of a point mass (kg) at ``point`` (3,, m) of a frame."""
    p = np.asarray(point, dtype=float)
    return pack_theta(mass, mass * p, mass * (p @ p * np.eye(3) - np.outer(p, p)))
