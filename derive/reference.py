"""Pinocchio's numerical dynamics: the independent reference for every check.

Pinocchio builds its model from the same URDF with its own parser (urdfdom); armdyn's
parser (yourdfpy) is cross-checked against it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .errors import URDFStructureError


@dataclass
class PinocchioReference:
    """A Pinocchio model and data with the dynamics armdyn checks against.

    Every method takes armdyn's q (one coordinate per joint, after the free-flyer's 7 if
    the base floats) and converts it.

    Attributes:
        model: ``pin.Model`` built from the URDF (fixed base, or with Pinocchio's
            ``JointModelFreeFlyer`` root).
        data: its ``pin.Data``.
    """

    model: pin.Model
    data: pin.Data

    @property
    def floating(self) -> bool:
        """Whether joint 1 is a free-flyer."""
        return self.model.njoints > 1 and self.model.joints[1].shortname() == \
            "JointModelFreeFlyer"

    @property
    def n_joints(self) -> int:
        """Number of joints n, the free-flyer counted once (a continuous joint has 2 position
        coordinates)."""
        return self.model.njoints - 1

    def config(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's configuration for armdyn's q (one angle or length per joint).

        A continuous joint is (cos q_i, sin q_i) in Pinocchio (a unit complex number); a
        free-flyer's 7 coordinates are the same in both.
        """
        q = np.asarray(q, dtype=float)
        out = np.zeros(self.model.nq)
        shift = 1 if self.floating else 0  # armdyn's q index of a joint = idx_v + shift
        for i in range(1, self.model.njoints):
            jm = self.model.joints[i]
            if jm.nq == 7:
                out[jm.idx_q:jm.idx_q + 7] = q[0:7]
            elif jm.nq == 2:
                k = jm.idx_v + shift
                out[jm.idx_q:jm.idx_q + 2] = np.cos(q[k]), np.sin(q[k])
            else:
                out[jm.idx_q] = q[jm.idx_v + shift]
        return out

    @property
    def joint_names(self) -> list[str]:
        """Joint names in q order (without ``universe``)."""
        return list(self.model.names)[1:]

    @property
    def theta(self) -> np.ndarray:
        """(10 n,) standard parameters, from ``Inertia.toDynamicParameters``."""
        return np.concatenate([self.model.inertias[i].toDynamicParameters()
                               for i in range(1, self.model.njoints)])

    def set_theta(self, theta: np.ndarray) -> None:
        """Replace the bodies' inertias by (10 n,) standard parameters."""
        for i in range(1, self.model.njoints):
            self.model.inertias[i] = pin.Inertia.FromDynamicParameters(
                np.asarray(theta[10 * (i - 1):10 * i], dtype=float))
        self.data = self.model.createData()

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) (n, n), symmetrized (``crba`` fills the upper triangle)."""
        M = pin.crba(self.model, self.data, self.config(q))
        return np.triu(M) + np.triu(M, 1).T

    def coriolis(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Christoffel-consistent C(q, q̇) (n, n)."""
        return pin.computeCoriolisMatrix(self.model, self.data, self.config(q), dq).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q) (n,)."""
        return pin.computeGeneralizedGravity(self.model, self.data, self.config(q)).copy()

    def slotine_li(self, q, dq, v, a) -> np.ndarray:
        """M(q) a + C(q, q̇) v + G(q) (n,)."""
        return self.mass_matrix(q) @ a + self.coriolis(q, dq) @ v + self.gravity(q)

    def rnea(self, q, dq, ddq) -> np.ndarray:
        """Inverse dynamics τ(q, q̇, q̈) (n,)."""
        return pin.rnea(self.model, self.data, self.config(q), dq, ddq).copy()

    def aba(self, q, dq, tau) -> np.ndarray:
        """Forward dynamics q̈(q, q̇, τ) (n,)."""
        return pin.aba(self.model, self.data, self.config(q), dq, tau).copy()

    def joint_placement(self, i: int) -> np.ndarray:
        """(4, 4) placement of joint i (0-based) in its parent joint's frame."""
        return self.model.jointPlacements[i + 1].homogeneous.copy()

    def joint_parent(self, i: int) -> int:
        """Index (0-based) of joint i's parent, -1 for the base."""
        return int(self.model.parents[i + 1]) - 1


def pinocchio_reference(urdf: str | os.PathLike, root: str = "fixed") -> PinocchioReference:
    """Build Pinocchio's model of a URDF.

    Args:
        root: ``fixed``, or ``free-flyer`` for ``buildModelFromUrdf(urdf,
            JointModelFreeFlyer())``.

    Raises:
        URDFStructureError: Pinocchio's parser refuses the file.
    """
    try:
        if root == "free-flyer":
            model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
        else:
            model = pin.buildModelFromUrdf(str(urdf))
    except (RuntimeError, ValueError) as err:
        raise URDFStructureError(urdf, "<robot>", "Pinocchio's parser refuses it",
                                 "check the file against the URDF specification") from err
    return PinocchioReference(model, model.createData())
