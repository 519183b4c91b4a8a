"""The true arm: M(q; theta) ddq = tau - C(q, dq; theta) dq - G(q; theta), integrated by RK4
(or semi-implicit Euler, ``RunConfig.integrator``).

The dynamics are the generated functions of ``derive`` evaluated with the TRUE parameters
theta, which differ from the controller's nominal theta0 by an unknown payload at the tip.
The bias C dq + G is ``torque(q, dq, dq, 0, theta)`` (one O(n) recursion).

Payload: a point mass m at position p (m) in a body's frame adds
theta_payload = [m, m p, m (|p|^2 1 - p p^T)] (10 standard parameters, inertia about the
body frame's origin) to that body's block of theta; :mod:`sim.payload` places a payload at
any named link (the tool by default), with its own inertia if given.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..derive.inertia import point_mass_theta
from ..derive.loader import CompiledModel
from .payload import add_to_body

TIP = (1.0, 0.0, 0.0)
"""The tip of arm3's link2, in link2's frame (m)."""


def payload_theta(mass: float, point: Sequence[float] = TIP) -> np.ndarray:
    """The (10,) standard parameters of a point mass, about the body frame's origin.

    Args:
        mass: kg (>= 0).
        point: (3,) position of the mass in the body frame, m.

    Returns:
        [m, m px, m py, m pz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] (kg, kg m, kg m^2).
    """
    return point_mass_theta(float(mass), np.asarray(point, dtype=float))


def loaded_theta(
    model: CompiledModel, mass: float, point: Sequence[float] = TIP, body: int = -1
) -> np.ndarray:
    """theta of the model's URDF arm carrying a point mass (the true theta of the study).

    Args:
        model: the generated model; its ``theta`` is the unloaded arm (theta0).
        mass: payload, kg.
        point: (3,) payload position in the body's frame, m.
        body: index of the carrying body (default: the last).

    Returns:
        (p,) theta0 + the payload's parameters in the body's block, in the model's own
        parameterization: for base parameters, K (θ_standard + payload), then any friction
        parameters unchanged.
    """
    return add_to_body(model, body, payload_theta(mass, point))


class Plant:
    """The simulated arm with fixed parameters theta.

    Args:
        model: the generated dynamics.
        theta: (p,) the true parameters.
    """

    def __init__(self, model: CompiledModel, theta: np.ndarray) -> None:
        self.model = model
        self.theta = np.ascontiguousarray(theta, dtype=float)
        self._zero = np.zeros(model.nv)

    def bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """C(q, dq) dq + G(q), (n,) N m."""
        return self.model.torque(q, dq, dq, self._zero, self.theta)

    def accel(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """ddq = M^-1 (tau - C dq - G), (n,) rad/s^2, by numpy's Cholesky of M.

        The C loop takes ddq from the generated ``NAME_forward_dynamics`` (a sparse LᵀDL
        factorization of M) instead, so the two loops check each other through two solvers.

        Raises:
            numpy.linalg.LinAlgError: M is not positive definite (the C loop's status 3).
        """
        M = self.model.mass_matrix(q, self.theta)
        C = np.linalg.cholesky(M)  # LinAlgError unless M is (numerically) positive definite
        if not np.all(np.diag(C) > 0.0):  # NaN in M: NAME_forward_dynamics's pivots too
            raise np.linalg.LinAlgError("mass matrix is not positive definite")
        y = np.linalg.solve(C, tau - self.bias(q, dq))
        return np.linalg.solve(C.T, y)

    def rk4(
        self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, h: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """One classical RK4 step of length h (s) with tau held; returns (q, dq) at t + h."""
        a1 = self.accel(q, dq, tau)
        q2, dq2 = q + 0.5 * h * dq, dq + 0.5 * h * a1
        a2 = self.accel(q2, dq2, tau)
        q3, dq3 = q + 0.5 * h * dq2, dq + 0.5 * h * a2
        a3 = self.accel(q3, dq3, tau)
        q4, dq4 = q + h * dq3, dq + h * a3
        a4 = self.accel(q4, dq4, tau)
        q_new = q + h / 6.0 * (dq + 2.0 * dq2 + 2.0 * dq3 + dq4)
        dq_new = dq + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        return q_new, dq_new

    def semi_implicit_euler(
        self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, h: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """One semi-implicit Euler step of length h (s) with tau held: dq += h ddq(q, dq),
        then q += h dq (the new dq); returns (q, dq) at t + h."""
        dq_new = dq + h * self.accel(q, dq, tau)
        return q + h * dq_new, dq_new

    def kinetic_energy(self, q: np.ndarray, dq: np.ndarray) -> float:
        """T = 1/2 dq^T M(q) dq, J."""
        return 0.5 * float(dq @ self.model.mass_matrix(q, self.theta) @ dq)
