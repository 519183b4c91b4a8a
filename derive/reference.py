"""Pinocchio's numerical dynamics: the independent reference for every check.

Pinocchio builds its model from the same URDF with its own parser (urdfdom); armdyn's
reader (lxml, :mod:`derive.urdf_model`) is cross-checked against it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import pinocchio as pin

from .arrays import FloatArray
from .errors import URDFStructureError
from .mimic import Coupling


def _copy(x: Any) -> FloatArray:
    """A copy of an array Pinocchio returns (its bindings are untyped)."""
    out: FloatArray = x.copy()
    return out


def _symmetrized(M: Any) -> FloatArray:
    """The symmetric matrix of which Pinocchio filled the upper triangle."""
    out: FloatArray = np.triu(M) + np.triu(M, 1).T
    return out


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
        return bool(
            self.model.njoints > 1 and self.model.joints[1].shortname() == "JointModelFreeFlyer"
        )

    @property
    def n_joints(self) -> int:
        """Number of joints n, the free-flyer counted once (a continuous joint has 2 position
        coordinates)."""
        return int(self.model.njoints) - 1

    def config(self, q: FloatArray) -> FloatArray:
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
                out[jm.idx_q : jm.idx_q + 7] = q[0:7]
            elif jm.nq == 2:
                k = jm.idx_v + shift
                out[jm.idx_q : jm.idx_q + 2] = np.cos(q[k]), np.sin(q[k])
            else:
                out[jm.idx_q] = q[jm.idx_v + shift]
        return out

    @property
    def joint_names(self) -> list[str]:
        """Joint names in q order (without ``universe``)."""
        return list(self.model.names)[1:]

    @property
    def theta(self) -> FloatArray:
        """(10 n,) standard parameters, from ``Inertia.toDynamicParameters``."""
        return np.concatenate(
            [self.model.inertias[i].toDynamicParameters() for i in range(1, self.model.njoints)]
        )

    def set_theta(self, theta: FloatArray) -> None:
        """Replace the bodies' inertias by (10 n,) standard parameters."""
        for i in range(1, self.model.njoints):
            self.model.inertias[i] = pin.Inertia.FromDynamicParameters(
                np.asarray(theta[10 * (i - 1) : 10 * i], dtype=float)
            )
        self.data = self.model.createData()

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """M(q) (n, n), symmetrized (``crba`` fills the upper triangle)."""
        return _symmetrized(pin.crba(self.model, self.data, self.config(q)))

    def coriolis(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """Christoffel-consistent C(q, q̇) (n, n)."""
        return _copy(pin.computeCoriolisMatrix(self.model, self.data, self.config(q), dq))

    def gravity(self, q: FloatArray) -> FloatArray:
        """G(q) (n,)."""
        return _copy(pin.computeGeneralizedGravity(self.model, self.data, self.config(q)))

    def slotine_li(self, q: FloatArray, dq: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
        """M(q) a + C(q, q̇) v + G(q) (n,)."""
        return self.mass_matrix(q) @ a + self.coriolis(q, dq) @ v + self.gravity(q)

    def rnea(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        """Inverse dynamics τ(q, q̇, q̈) (n,)."""
        return _copy(pin.rnea(self.model, self.data, self.config(q), dq, ddq))

    def aba(self, q: FloatArray, dq: FloatArray, tau: FloatArray) -> FloatArray:
        """Forward dynamics q̈(q, q̇, τ) (n,)."""
        return _copy(pin.aba(self.model, self.data, self.config(q), dq, tau))

    def rnea_derivatives(
        self, q: FloatArray, dq: FloatArray, ddq: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(∂τ/∂q, ∂τ/∂q̇, M) by ``computeRNEADerivatives``, in the tangent space (a
        continuous joint's angle); M symmetrized (Pinocchio fills its upper triangle)."""
        pin.computeRNEADerivatives(self.model, self.data, self.config(q), dq, ddq)
        return (_copy(self.data.dtau_dq), _copy(self.data.dtau_dv), _symmetrized(self.data.M))

    def aba_derivatives(
        self, q: FloatArray, dq: FloatArray, tau: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(∂q̈/∂q, ∂q̈/∂q̇, M⁻¹) by ``computeABADerivatives`` (Minv symmetrized)."""
        pin.computeABADerivatives(self.model, self.data, self.config(q), dq, tau)
        return (_copy(self.data.ddq_dq), _copy(self.data.ddq_dv), _symmetrized(self.data.Minv))

    def set_armature(self, armature: FloatArray) -> None:
        """Pinocchio's ``model.armature`` (reflected rotor inertias, (nv,)): crba, rnea, aba
        and their derivatives include it."""
        self.model.armature = armature
        self.data = self.model.createData()

    def joint_placement(self, i: int) -> FloatArray:
        """(4, 4) placement of joint i (0-based) in its parent joint's frame."""
        return _copy(self.model.jointPlacements[i + 1].homogeneous)

    def joint_parent(self, i: int) -> int:
        """Index (0-based) of joint i's parent, -1 for the base."""
        return int(self.model.parents[i + 1]) - 1


def pinocchio_reference(urdf: str | os.PathLike[str], root: str = "fixed") -> PinocchioReference:
    """Build Pinocchio's model of a URDF.

    Args:
        root: ``fixed``, or ``free-flyer`` for ``buildModelFromUrdf(urdf,
            JointModelFreeFlyer())``.

    Raises:
        URDFStructureError: Pinocchio's parser refuses the file.
    """
    try:
        model = _pinocchio_model(urdf, pin.JointModelFreeFlyer() if root == "free-flyer" else None)
    except (RuntimeError, ValueError) as err:
        raise URDFStructureError(
            urdf,
            "<robot>",
            "Pinocchio's parser refuses it",
            "check the file against the URDF specification",
        ) from err
    return PinocchioReference(model, model.createData())


def _pinocchio_model(
    urdf: str | os.PathLike[str], root_joint: pin.JointModel | None = None, mimic: bool = False
) -> pin.Model:
    """``buildModelFromUrdf``; for a ``<robot>`` without a name (which urdfdom refuses and
    armdyn reads with a warning) the same XML with a name, through ``buildModelFromXML``:
    a name does not change the dynamics."""
    from lxml import etree

    from ._xmlcheck import read_urdf_xml

    args = () if root_joint is None else (root_joint,)
    _, xml = read_urdf_xml(urdf)
    if xml.get("name"):
        return pin.buildModelFromUrdf(str(urdf), *args, mimic=mimic)
    xml.set("name", "robot")
    return pin.buildModelFromXML(etree.tostring(xml, encoding="unicode"), *args, mimic=mimic)


@dataclass
class CoupledReference(PinocchioReference):
    """Pinocchio's reference for coupled mimic joints (``--mimic couple``), two routes.

    ``model``/``data`` are Pinocchio's full model (every joint a coordinate: the parser
    checks compare it with armdyn's full tree), and the dynamics methods take the reduced
    coordinates and apply the chain rule to it: M_r = Gᵀ M(G q + o) G, τ_r = Gᵀ τ, ...
    (:mod:`derive.mimic`). ``mimic_model`` is Pinocchio's own mimic model,
    ``buildModelFromUrdf(path, mimic=True)``, checked by :meth:`mimic_rnea` and
    :meth:`mimic_crba`; None where Pinocchio cannot build it (it refuses a chain of mimics).

    Attributes:
        coupling: the :class:`derive.mimic.Coupling`.
        armature: (n_r,) reflected rotor inertias of the reduced coordinates (kg m²).
        mimic_model: Pinocchio's mimic model, or None.
        mimic_problem: why Pinocchio cannot build it (one phrase), or None.
    """

    coupling: Coupling
    armature: FloatArray | None = None
    mimic_model: pin.Model | None = None
    mimic_problem: str | None = None

    def _full(
        self, q: FloatArray, dq: FloatArray | None = None, ddq: FloatArray | None = None
    ) -> tuple[FloatArray, ...]:
        cp = self.coupling
        return (cp.full(q, position=True), *(cp.full(x) for x in (dq, ddq) if x is not None))

    def _armature(self) -> FloatArray:
        return np.zeros(self.coupling.nv) if self.armature is None else self.armature

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """M_r(q_r) = Gᵀ M G (+ armature) (n_r, n_r)."""
        return self.coupling.congruence(super().mass_matrix(*self._full(q))) + np.diag(
            self._armature()
        )

    def coriolis(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """C_r = Gᵀ C(G q + o, G q̇) G (n_r, n_r)."""
        return self.coupling.congruence(super().coriolis(*self._full(q, dq)))

    def gravity(self, q: FloatArray) -> FloatArray:
        """g_r = Gᵀ g(G q + o) (n_r,)."""
        return self.coupling.project(super().gravity(*self._full(q)))

    def rnea(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        """τ_r = Gᵀ rnea(G q + o, G q̇, G q̈) (+ armature q̈) (n_r,)."""
        return self.coupling.project(
            super().rnea(*self._full(q, dq, ddq))
        ) + self._armature() * np.asarray(ddq)

    def aba(self, q: FloatArray, dq: FloatArray, tau: FloatArray) -> FloatArray:
        """q̈_r = M_r⁻¹ (τ_r − Gᵀ rnea(G q + o, G q̇, 0)) (n_r,); NaN where M_r is singular
        (massless subtrees), as ``pin.aba`` gives."""
        try:  # (numpy's stubs type linalg results of float64 arrays as floating)
            return cast(
                FloatArray,
                np.linalg.solve(self.mass_matrix(q), tau - self.rnea(q, dq, np.zeros_like(dq))),
            )
        except np.linalg.LinAlgError:
            return np.full(len(dq), np.nan)

    def rnea_derivatives(
        self, q: FloatArray, dq: FloatArray, ddq: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(∂τ_r/∂q_r, ∂τ_r/∂q̇_r, M_r) by the chain rule on ``computeRNEADerivatives``."""
        qf, dqf, ddqf = self._full(q, dq, ddq)
        pin.computeRNEADerivatives(self.model, self.data, self.config(qf), dqf, ddqf)
        cp = self.coupling
        return (
            cp.congruence(self.data.dtau_dq),
            cp.congruence(self.data.dtau_dv),
            self.mass_matrix(q),
        )

    def aba_derivatives(
        self, q: FloatArray, dq: FloatArray, tau: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(∂q̈_r/∂q_r, ∂q̈_r/∂q̇_r, M_r⁻¹): −M_r⁻¹ ∂τ_r/∂x at q̈_r (Pinocchio's own route)."""
        ddq = self.aba(q, dq, tau)
        d_q, d_v, M = self.rnea_derivatives(q, dq, ddq)
        try:
            Minv = cast(FloatArray, np.linalg.inv(M))  # float64, as for aba
        except np.linalg.LinAlgError:  # singular M_r: NaN, as computeABADerivatives gives
            Minv = np.full_like(M, np.nan)
        return -Minv @ d_q, -Minv @ d_v, Minv

    def set_armature(self, armature: FloatArray) -> None:
        """Armature on the reduced coordinates, in the chain rule and the mimic model."""
        self.armature = armature
        if self.mimic_model is not None:
            self.mimic_model.armature = armature

    def _mimic(self) -> pin.Model:
        """Pinocchio's mimic model (:meth:`mimic_rnea` and :meth:`mimic_crba` need it)."""
        if self.mimic_model is None:
            raise ValueError(f"Pinocchio has no mimic model here: {self.mimic_problem}")
        return self.mimic_model

    def _mimic_config(self, q: FloatArray) -> FloatArray:
        """The mimic model's configuration of q_r (its mimic joints have no coordinate)."""
        model = self._mimic()
        out = np.zeros(model.nq)
        for i in range(1, model.njoints):
            jm = model.joints[i]
            if jm.nq == 2:
                out[jm.idx_q : jm.idx_q + 2] = np.cos(q[jm.idx_v]), np.sin(q[jm.idx_v])
            elif jm.nq == 1:
                out[jm.idx_q] = q[jm.idx_v]
        return out

    def mimic_rnea(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        """``pin.rnea`` of Pinocchio's mimic model (n_r,): it returns the reduced Gᵀ τ."""
        model = self._mimic()
        return _copy(pin.rnea(model, model.createData(), self._mimic_config(q), dq, ddq))

    def mimic_crba(self, q: FloatArray) -> FloatArray:
        """``pin.crba`` of Pinocchio's mimic model (n_r, n_r), symmetrized. A new Data per
        call: Pinocchio 4.1's crba of a mimic model is wrong on a Data used before."""
        model = self._mimic()
        return _symmetrized(pin.crba(model, model.createData(), self._mimic_config(q)))


def coupled_reference(urdf: str | os.PathLike[str], coupling: Coupling) -> CoupledReference:
    """Pinocchio's full and mimic models of a URDF with coupled mimic joints.

    Raises:
        URDFStructureError: Pinocchio's parser refuses the file (as a full model).
    """
    full = pinocchio_reference(urdf)
    mimic_model: pin.Model | None = None
    problem: str | None = None
    try:
        mimic_model = _pinocchio_model(urdf, mimic=True)
    except (RuntimeError, ValueError) as err:
        chained = [f.joint for f in coupling.followers if f.mimics != f.leader]
        lines = [s.strip() for s in str(err).splitlines() if s.strip()]
        said = f": {lines[-1][:120]}" if lines else ""
        problem = (
            f"buildModelFromUrdf(mimic=True) refuses a joint that mimics a mimic "
            f"joint ({chained[0]!r})"
            if chained
            else f"buildModelFromUrdf(mimic=True) raises {type(err).__name__}{said}"
        )
    if mimic_model is not None and mimic_model.nv != coupling.nv:
        problem = (
            f"its mimic model has {mimic_model.nv} velocity coordinates, armdyn's {coupling.nv}"
        )
        mimic_model = None
    return CoupledReference(
        full.model, full.data, coupling=coupling, mimic_model=mimic_model, mimic_problem=problem
    )
