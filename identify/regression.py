"""The identification regressor: the model's Y (standard parameters, friction) plus an
offset column per joint, stacked over samples, and its base parameters.

θ_full = [10 n standard inertial parameters, friction and armature per joint (the model's
kinds, joint-major), one torque offset per joint (N m or N)]. τ = W_full θ_full. The base
parameters are θ_b = K θ_full with W_b = W_full[:, columns] (:func:`base_map`, from
:func:`armdyn.derive.params.base_parameters` on the model's own compiled regressor).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..derive.arrays import FloatArray
from ..derive.loader import CompiledModel
from ..derive.params import base_parameters
from .errors import ModelError
from .estimate import Estimate

COND_DEFINITION = (
    "cond(W_b) = sigma_max / sigma_min of the base regressor stacked over the "
    "samples: rows unweighted, columns unscaled, friction and offset columns "
    "included"
)
"""The one condition number that ``armdyn excite`` and ``armdyn identify`` report."""


@dataclass(frozen=True)
class IdentModel:
    """A generated model set up for identification.

    Attributes:
        model: the loaded generated folder (standard parameters).
        names: (P,) names of θ_full (standard, friction, ``JOINT.offset``).
        theta_urdf: (P,) θ_full of the URDF (friction from ``<dynamics>``, offsets 0).
        columns: (r,) columns of W_full kept as base columns.
        K: (r, P) with θ_b = K θ_full.
        base_names: (r,) names of the base parameters.
    """

    model: CompiledModel
    names: tuple[str, ...]
    theta_urdf: FloatArray
    columns: tuple[int, ...]
    K: FloatArray
    base_names: tuple[str, ...]

    @property
    def nv(self) -> int:
        """Joints n."""
        return self.model.nv

    @property
    def n_standard(self) -> int:
        """10 n standard inertial parameters (the first entries of θ_full)."""
        return 10 * self.model.nv

    def stack(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        """W_full (N n, P) for (N, n) samples: Y(q, q̇, q̇, q̈) rows, then the offsets."""
        n, N = self.nv, len(q)
        Y = self.model.regressor_batch(q, dq, dq, ddq).reshape(N * n, -1)
        return np.hstack([Y, np.tile(np.eye(n), (N, 1))])

    def stack_base(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        """W_b (N n, r): the base columns of :meth:`stack`."""
        return self.stack(q, dq, ddq)[:, list(self.columns)]


def armature_estimates(
    im: IdentModel, est: Estimate, theta_full: FloatArray
) -> dict[str, dict[str, Any]]:
    """Each joint's armature I_a (kg m² or kg) from a base-parameter estimate, if separable.

    I_a,j is separable when one base parameter is I_a,j alone (a row of K equal to the unit
    vector of ``JOINT.Ia``): its OLS/WLS value and σ are reported. Otherwise its column is
    a combination of inertial ones (the first joint's: its body's inertia about the fixed
    axis; the second's too when its axis is perpendicular to the first and meets it) and
    only the base parameters it enters are named. ``consistent`` is I_a,j of ``theta_full``
    (the physically consistent θ_full, which splits a combination by the URDF prior).

    Returns:
        {joint: {"separable", "base" (names), "value", "std" (None unless separable),
        "consistent"}}; {} without armature columns.
    """
    out: dict[str, dict[str, Any]] = {}
    for joint in im.model.joint_names:
        name = f"{joint}.Ia"
        if name not in im.names:
            continue
        col = im.names.index(name)
        rows = np.flatnonzero(im.K[:, col])
        alone = (
            len(rows) == 1 and np.count_nonzero(im.K[rows[0]]) == 1 and im.K[rows[0], col] == 1.0
        )
        out[joint] = {
            "separable": bool(alone),
            "base": [im.base_names[r] for r in rows],
            "value": float(est.theta[rows[0]]) if alone else None,
            "std": float(est.std[rows[0]]) if alone else None,
            "consistent": float(theta_full[col]),
        }
    return out


def ident_model(model: CompiledModel, seed: int = 0) -> IdentModel:
    """Set up ``model`` (derived with ``--params standard``) for identification.

    Raises:
        ModelError: the model has base parameters (their link to bodies is lost).
    """
    n = model.nv
    if model.manifest.params != "standard":
        raise ModelError(
            model.folder,
            f"has {model.manifest.params} parameters; the "
            "physically consistent estimate needs the standard ones",
            "derive the URDF with --params standard (friction as wanted)",
        )
    names = (*model.param_names, *(f"{j}.offset" for j in model.joint_names))
    theta = np.concatenate([model.theta, np.zeros(n)])
    lo, hi = np.array([lim.range for lim in model.manifest.limits]).T
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)  # one turn suffices to sample
    base = base_parameters(_FullRegressor(model), n, list(names), (lo, hi), seed=seed)
    return IdentModel(
        model=model,
        names=names,
        theta_urdf=theta,
        columns=base.columns,
        K=base.K,
        base_names=base.names,
    )


class _FullRegressor:
    """The ``regressor.map(N)(q, dq, v, a)`` interface of base_parameters, on W_full."""

    def __init__(self, model: CompiledModel) -> None:
        self.model = model

    def map(self, N: int) -> Callable[..., FloatArray]:
        n = self.model.nv

        def call(
            q: FloatArray, dq: FloatArray, v: FloatArray, a: FloatArray
        ) -> FloatArray:  # (n, N) inputs; (n, P N) blocks side by side
            Y = self.model.regressor_batch(q.T, dq.T, v.T, a.T)
            full = np.concatenate([Y, np.broadcast_to(np.eye(n), (N, n, n))], axis=2)
            return np.hstack(list(full))

        return call
