"""Exact derivatives for the excitation optimizer, by CasADi's AD on the symbolic regressor.

For samples (q_k, q̇_k, q̈_k) (N, n) and weights u (N, n), w (P,):

- :meth:`Sensitivity.bilinear`: ∂/∂(q_k, q̇_k, q̈_k) of Σ_k u_kᵀ Y(q_k, q̇_k, q̇_k, q̈_k) w,
  which with u, w a singular pair of W gives ∂σ/∂(samples) (σ = uᵀ W w for a simple σ);
- :meth:`Sensitivity.torque_jacobian`: ∂τ_k/∂(q_k, q̇_k, q̈_k) of τ = Y θ at the model's θ
  (the nominal torques whose effort limits the excitation respects).

The symbolic model is rebuilt from the generated folder's ``source.urdf`` with the folder's
own options (the same Y as the compiled library, which verify checks).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..derive.arrays import FloatArray
from ..derive.loader import CompiledModel


class Sensitivity:
    """AD of the regressor of one generated model (built once, evaluated per batch)."""

    def __init__(self, model: CompiledModel) -> None:
        from ..derive.pipeline import folder_model

        sym = folder_model(model.manifest)
        n, P = sym.nv, sym.n_params
        q, dq, a = (ca.SX.sym(s, n) for s in ("q", "dq", "a"))
        u, w = ca.SX.sym("u", n), ca.SX.sym("w", P)
        x = ca.vertcat(q, dq, a)
        Y = sym.regressor(q, dq, dq, a)
        grad = ca.gradient(ca.dot(u, Y @ w), x)
        self._bilinear = ca.Function("bilinear", [q, dq, a, u, w], [grad])
        tau = Y @ ca.DM(np.asarray(model.theta, dtype=float))
        self._torque = ca.Function("torque_jac", [q, dq, a], [ca.jacobian(tau, x)])
        self.nv, self.n_params = n, P
        self._maps: dict[tuple[str, int], ca.Function] = {}

    def _mapped(self, which: str, N: int) -> ca.Function:
        key = (which, N)
        if key not in self._maps:
            f = self._bilinear if which == "bilinear" else self._torque
            self._maps[key] = f.map(N)
        return self._maps[key]

    def bilinear(
        self, q: FloatArray, dq: FloatArray, ddq: FloatArray, u: FloatArray, w: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(∂/∂q, ∂/∂q̇, ∂/∂q̈), each (N, n), of Σ_k u_kᵀ Y_k w; u (N, n), w (P,)."""
        N, n = q.shape
        g = np.asarray(
            self._mapped("bilinear", N)(q.T, dq.T, ddq.T, u.T, np.repeat(w[:, None], N, axis=1))
        )
        return g[:n].T, g[n : 2 * n].T, g[2 * n :].T

    def torque_jacobian(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        """(N, n, 3 n) ∂τ_k/∂(q_k, q̇_k, q̈_k) at the model's θ."""
        N, n = q.shape
        J = np.asarray(self._mapped("torque", N)(q.T, dq.T, ddq.T))  # (n, 3 n N)
        out: FloatArray = J.reshape(n, N, 3 * n).transpose(1, 0, 2)
        return out
