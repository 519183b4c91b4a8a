"""The free-flyer root joint: Pinocchio's conventions for a floating base.

With ``--root free-flyer`` the URDF's root link (with every link fixed to it) becomes body 0,
attached to the world by a 6-dof joint named ``root_joint``, as
``pinocchio.buildModelFromUrdf(path, pinocchio.JointModelFreeFlyer())`` builds it:

- configuration q = [x, y, z, qx, qy, qz, qw, joints...] (nq = n + 7): the base position in
  the world (m) and its orientation as a unit quaternion (x, y, z, w order, Eigen's);
- velocity q̇ = [v_x, v_y, v_z, ω_x, ω_y, ω_z, joints...] (nv = n + 6): the base twist in
  the base frame, linear part first (Pinocchio's motion order), and the first six rows of
  τ are the base wrench in the base frame, force first.

The rotation is computed from the quaternion divided by its norm, so a quaternion off unit
norm by rounding gives the rotation it represents; one further from unit norm than
:data:`QUAT_TOL` is refused (the generated C returns :data:`QUAT_STATUS`).
"""

from __future__ import annotations

from typing import overload

import casadi as ca
import numpy as np

from .arrays import FloatArray

FREE_FLYER = "free-flyer"
"""``Body.joint_type`` of the floating base (and the ``--root`` choice)."""
ROOT_JOINT = "root_joint"
"""Pinocchio's name of the free-flyer joint."""
NQ_FREE_FLYER, NV_FREE_FLYER = 7, 6
QUAT_SLICE = slice(3, 7)
"""Where the base quaternion (x, y, z, w) sits in q."""
QUAT_TOL = 1e-6
"""Largest accepted |‖quat‖² − 1|: a quaternion normalized in float32 (errors ~1e-7)
passes, one that was never normalized does not."""
QUAT_STATUS = -2
"""What a generated entry point returns for a base quaternion off unit norm (outputs
untouched)."""

BASE_POSITION_RANGE = 1.0
"""Random states put the base within ±1 m of the origin on each axis."""


def quaternion_rotation(quat: ca.SX) -> ca.SX:
    """R(quat / ‖quat‖) (3, 3) of a quaternion (x, y, z, w), Eigen's ``toRotationMatrix``.

    The homogeneous form R = I + s [w [u]× + [u]×²] with u = (x, y, z), s = 2 / ‖quat‖²
    (one division; exact for unit and non-unit quaternions).
    """
    x, y, z, w = (quat[k] for k in range(4))
    s = 2.0 / (x * x + y * y + z * z + w * w)
    return ca.vertcat(
        ca.horzcat(1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)),
        ca.horzcat(s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)),
        ca.horzcat(s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)),
    )


def free_flyer_pose(q7: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Pose (R, p) of the base in the world for its 7 coordinates [x, y, z, qx, qy, qz, qw]."""
    return quaternion_rotation(q7[3:7]), q7[0:3]


def free_flyer_axes() -> list[tuple[ca.SX, ca.SX]]:
    """The six unit motions of the base in its frame, Pinocchio's order: linear x, y, z, then
    angular x, y, z (armdyn's pairs are (angular, linear))."""
    zero = ca.SX.zeros(3, 1)
    units = [ca.SX(np.eye(3)[:, k]) for k in range(3)]
    return [(zero, u) for u in units] + [(u, zero) for u in units]


def random_quaternions(rng: np.random.Generator, count: int) -> FloatArray:
    """(count, 4) unit quaternions (x, y, z, w), uniform on the rotations."""
    quat = rng.normal(size=(count, 4))
    norm: FloatArray = np.linalg.norm(quat, axis=1, keepdims=True)
    return quat / norm


def random_base(rng: np.random.Generator, count: int) -> FloatArray:
    """(count, 7) random base configurations: position within ±1 m, a unit quaternion."""
    pos = rng.uniform(-BASE_POSITION_RANGE, BASE_POSITION_RANGE, (count, 3))
    return np.hstack([pos, random_quaternions(rng, count)])


@overload
def configuration_rate(q: ca.SX, v: ca.SX, n_joints: int) -> ca.SX: ...
@overload
def configuration_rate(q: FloatArray, v: FloatArray, n_joints: int) -> FloatArray: ...
def configuration_rate(
    q: FloatArray | ca.SX, v: FloatArray | ca.SX, n_joints: int
) -> FloatArray | ca.SX:
    """q̇ (nq,) of a free-flyer model moving with velocity v (nv,).

    ṗ = R v_lin, quaṫ = ½ quat ⊗ (ω, 0), the joints' rates are their velocities. Works on
    numpy arrays and on CasADi SX (for Ṁ by AD).
    """
    if isinstance(q, ca.SX) or isinstance(v, ca.SX):
        return _configuration_rate_sx(ca.SX(q), ca.SX(v), n_joints)
    quat, lin, w = q[3:7], v[0:3], v[3:6]
    xyz, qw = quat[0:3], quat[3]
    R = _rotation_numpy(np.asarray(quat, dtype=float))
    dquat = np.concatenate([0.5 * (qw * w + np.cross(xyz, w)), [-0.5 * np.dot(xyz, w)]])
    return np.concatenate([R @ lin, dquat, v[6 : 6 + n_joints]])


def _configuration_rate_sx(q: ca.SX, v: ca.SX, n_joints: int) -> ca.SX:
    quat, lin, w = q[3:7], v[0:3], v[3:6]
    xyz, qw = quat[0:3], quat[3]
    R = quaternion_rotation(quat)
    dquat_v = 0.5 * (qw * w + ca.cross(xyz, w))
    dquat_w = -0.5 * ca.dot(xyz, w)
    return ca.vertcat(R @ lin, dquat_v, dquat_w, v[6 : 6 + n_joints])


def _rotation_numpy(quat: FloatArray) -> FloatArray:
    x, y, z, w = quat / np.linalg.norm(quat)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def quaternion_problem(q: FloatArray) -> str | None:
    """Why q's base quaternion is refused (one phrase), or None if it is within tolerance."""
    quat = np.asarray(q, dtype=float).reshape(-1)[QUAT_SLICE]
    norm2 = float(quat @ quat)
    if abs(norm2 - 1.0) <= QUAT_TOL:
        return None
    return (
        f"the base quaternion q[3:7] = {np.array2string(quat, precision=6)} has squared "
        f"norm {norm2:.9g}, not 1 within {QUAT_TOL:g}"
    )


def quaternion_check_c(arg: str = "q") -> str:
    """The C statement that refuses a base quaternion off unit norm (NaN included)."""
    n2 = " + ".join(f"{arg}[{k}] * {arg}[{k}]" for k in range(3, 7))
    return (
        f"  if (!(fabs({n2} - 1.0) <= {QUAT_TOL!r})) return {QUAT_STATUS};"
        "  /* base quaternion not of unit norm */"
    )
