"""A URDF derived into the compile cache, for commands that take a URDF as their model.

``armdyn simulate --model URDF`` and ``armdyn identify --model URDF`` must not write into
the user's tree, so the URDF is derived into ``cache_dir()/derived/KEY/NAME``, KEY the
sha256 of the URDF's bytes, the derive options, armdyn's version and the sources of
``armdyn.derive`` (a new armdyn derives anew). Later calls reuse the folder (``load``
checks its files against its manifest as for any folder); concurrent first calls derive
once, under a ``flock``.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
import json
from pathlib import Path

from .cache import cache_dir
from .errors import GeneratedCodeError
from .manifest import MANIFEST_FILE
from .options import DeriveOptions


@functools.lru_cache(maxsize=1)
def source_digest() -> str:
    """sha256 over armdyn's version and the sources of ``armdyn.derive``."""
    from .. import __version__

    h = hashlib.sha256(__version__.encode())
    for path in sorted(Path(__file__).resolve().parent.iterdir()):
        if path.suffix in (".py", ".c"):
            h.update(path.name.encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


def derive_in_cache(urdf: str | Path, options: DeriveOptions | None = None) -> Path:
    """The generated folder of ``urdf`` with ``options`` in the cache, derived if missing.

    Args:
        urdf: the URDF file.
        options: a :class:`derive.options.DeriveOptions` (default: standard parameters).

    Raises:
        GeneratedCodeError: the URDF cannot be read, or the cache cannot be written.
        URDFError: the URDF cannot be derived (one line naming the file and the element).
    """
    from .pipeline import derive  # imports CasADi: only when deriving

    urdf = Path(urdf)
    options = options or DeriveOptions()
    try:
        data = urdf.read_bytes()
    except OSError as err:
        raise GeneratedCodeError(
            urdf, f"cannot be read ({err.strerror}); give a URDF file"
        ) from err
    key = hashlib.sha256(
        data + json.dumps(options.as_dict(), sort_keys=True).encode() + source_digest().encode()
    ).hexdigest()[:24]
    parent = cache_dir() / "derived" / key
    try:
        parent.mkdir(parents=True, exist_ok=True)
        lock = (parent / ".lock").open("a")
    except OSError as err:
        raise GeneratedCodeError(
            parent, f"cannot be created ({err.strerror}); set ARMDYN_CACHE to a writable folder"
        ) from err
    with contextlib.closing(lock):
        fcntl.flock(lock.fileno(), fcntl.LOCK_EX)
        done = [p for p in parent.iterdir() if (p / MANIFEST_FILE).is_file()]
        if len(done) == 1:
            return done[0]
        return derive(urdf, out=parent, options=options).folder_path
