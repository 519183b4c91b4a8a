"""The model ``armdyn identify`` / ``excite`` work on: a generated folder, a packaged robot
or a URDF.

A URDF is derived with standard parameters and the asked friction columns (default
viscous and Coulomb) into the compile cache (:func:`derive.cached.derive_in_cache`).
A folder is used as derived (its own friction columns; it must have standard parameters).
"""

from __future__ import annotations

from pathlib import Path

from ..derive.cached import derive_in_cache
from ..derive.loader import CompiledModel, load
from ..derive.options import DeriveOptions, check_friction, check_inertia
from .errors import ModelError

DEFAULT_FRICTION = ("viscous", "coulomb")
"""Friction columns a URDF model is derived with."""


def load_model(
    model: str | Path, friction: tuple[str, ...] = DEFAULT_FRICTION, inertia: str = "strict"
) -> CompiledModel:
    """Load ``model``: a URDF (derived into the cache), a generated folder or a packaged robot.

    Args:
        model: the path or packaged name.
        friction: friction kinds for a URDF (a folder records its own).
        inertia: ``strict`` or ``warn`` for a URDF's link inertias.

    Raises:
        GeneratedCodeError: no such file, folder or packaged robot.
        URDFError: the URDF cannot be derived.
    """
    from ..packaged import resolve_target

    path = resolve_target(model)
    if path.is_dir():
        compiled = load(path)
        if compiled.root != "fixed":
            raise ModelError(
                path,
                "has a free-flyer base",
                "identification handles fixed-base arms for now: derive it without --root",
            )
        if compiled.manifest.mimic is not None:
            raise ModelError(
                path,
                "couples mimic joints (--mimic couple)",
                "identification maps one body per joint for now: derive it without --mimic",
            )
        return compiled
    options = DeriveOptions(
        friction=check_friction(friction, "--friction"),
        inertia=check_inertia(inertia, "--inertia-check"),
    )
    return load(derive_in_cache(path, options))
