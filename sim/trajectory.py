"""Desired joint trajectories: one sinusoid per joint, q_d,i(t) = c_i + A_i sin(w_i t + phi_i).

The paper's trajectories are ``0.1 cos t`` (A = 0.1, w = 1, phi = pi/2) and ``0.5 sin t``
(A = 0.5, w = 1, phi = 0) on every joint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Sinusoids:
    """Per-joint sinusoids; each field has shape (n,).

    Attributes:
        c: offsets, rad.
        A: amplitudes, rad.
        w: angular frequencies, rad/s.
        phi: phases, rad.
    """

    c: np.ndarray
    A: np.ndarray
    w: np.ndarray
    phi: np.ndarray

    @classmethod
    def paper(cls, kind: str, amplitude: float, n: int, omega: float = 1.0) -> Sinusoids:
        """``amplitude * cos(omega t)`` (kind "cos") or ``* sin(omega t)`` ("sin") on n joints."""
        phase = math.pi / 2 if kind == "cos" else 0.0
        return cls(
            np.zeros(n), np.full(n, float(amplitude)), np.full(n, float(omega)), np.full(n, phase)
        )

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, dq_d, ddq_d) at time t (s), each (n,), as sim/csrc/simloop.c computes them."""
        ph = self.w * t + self.phi
        s, co = np.sin(ph), np.cos(ph)
        return self.c + self.A * s, self.A * self.w * co, -self.A * self.w * self.w * s

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, dq_d, ddq_d) at times t (m,), each (m, n)."""
        ph = np.outer(t, self.w) + self.phi
        s, co = np.sin(ph), np.cos(ph)
        return self.c + self.A * s, self.A * self.w * co, -self.A * self.w * self.w * s
