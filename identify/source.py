"""The model ``armdyn identify`` / ``excite`` work on: a generated folder, a packaged robot
or a URDF.

A URDF is derived with standard parameters and the asked friction columns (default
viscous and Coulomb) into the compile cache, ``cache_dir()/identify/KEY/NAME``, KEY the
sha256 of the URDF's bytes, the options, armdyn's version and the sources of
``armdyn.derive``; later runs reuse it, concurrent first runs derive once (``flock``).
A folder is used as derived (its own friction columns; it must have standard parameters).
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
from pathlib import Path

from ..derive.cache import cache_dir
from ..derive.errors import GeneratedCodeError
from ..derive.loader import CompiledModel, load
from ..derive.manifest import MANIFEST_FILE
from ..derive.pipeline import DeriveOptions

DEFAULT_FRICTION = ("viscous", "coulomb")
"""Friction columns a URDF model is derived with."""


def load_model(model: str | Path, friction: tuple[str, ...] = DEFAULT_FRICTION,
               inertia: str = "strict") -> CompiledModel:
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
        return load(path)
    options = DeriveOptions(friction=tuple(friction), inertia=inertia)
    return load(_derived(path, options))


def _derive_digest() -> str:
    from .. import __version__
    from .. import derive as derive_package

    h = hashlib.sha256(__version__.encode())
    root = Path(derive_package.__file__).resolve().parent
    for p in sorted(root.iterdir()):
        if p.suffix in (".py", ".c"):
            h.update(p.name.encode() + b"\0" + p.read_bytes())
    return h.hexdigest()


def _derived(urdf: Path, options: DeriveOptions) -> Path:
    """The generated folder of ``urdf`` with ``options`` in the cache, derived if missing."""
    try:
        data = urdf.read_bytes()
    except OSError as err:
        raise GeneratedCodeError(urdf, f"cannot be read ({err.strerror}); give a URDF "
                                 "file") from err
    key = hashlib.sha256(data + json.dumps(options.as_dict(), sort_keys=True).encode()
                         + _derive_digest().encode()).hexdigest()[:24]
    parent = cache_dir() / "identify" / key
    try:
        parent.mkdir(parents=True, exist_ok=True)
        lock = (parent / ".lock").open("a")
    except OSError as err:
        raise GeneratedCodeError(parent, f"cannot be created ({err.strerror}); set "
                                 "ARMDYN_CACHE to a writable folder") from err
    with contextlib.closing(lock):
        fcntl.flock(lock.fileno(), fcntl.LOCK_EX)
        done = [p for p in parent.iterdir() if (p / MANIFEST_FILE).is_file()]
        if len(done) == 1:
            return done[0]
        from ..derive.pipeline import derive

        return derive(urdf, out=parent, options=options).folder
