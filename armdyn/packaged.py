"""The robots and data that ship with armdyn: the paper's 3-axis arm, as URDF and derived.

In a wheel they live in ``armdyn/_data/``; in a checkout (an editable install) they are the
repository's own ``urdf/`` and ``generated/`` folders.
"""

from __future__ import annotations

import os
from pathlib import Path

PAPER_ROBOT = "arm3"
"""Name of the paper's arm (Eq. 11-12, Table 2)."""

_PACKAGE = Path(__file__).resolve().parent


def data_root() -> Path:
    """The folder holding ``urdf/`` and ``generated/`` of the packaged robots."""
    for root in (_PACKAGE / "_data", _PACKAGE.parent):
        if (root / "urdf" / f"{PAPER_ROBOT}.urdf").is_file():
            return root
    from .derive.errors import GeneratedCodeError

    raise GeneratedCodeError(
        _PACKAGE, "is an armdyn installation without its packaged robots; reinstall armdyn"
    )


def is_checkout() -> bool:
    """True when armdyn runs from its repository (the packaged data is the checkout's)."""
    return data_root() == _PACKAGE.parent


def packaged_urdf(name: str = PAPER_ROBOT) -> Path:
    """The packaged URDF of robot ``name``."""
    return data_root() / "urdf" / f"{name}.urdf"


def packaged_generated(name: str = PAPER_ROBOT) -> Path:
    """The packaged generated folder of robot ``name``."""
    return data_root() / "generated" / name


def packaged_robots() -> list[str]:
    """Names of the packaged robots that have a generated folder."""
    gen = data_root() / "generated"
    return sorted(p.name for p in gen.iterdir() if (p / "manifest.json").is_file())


def resolve_target(target: str | os.PathLike[str]) -> Path:
    """A verify target: an existing file or folder, else the packaged robot of that name.

    Raises:
        GeneratedCodeError: ``target`` is neither a file or folder nor a packaged robot.
    """
    path = Path(target)
    if path.exists():
        return path
    names = packaged_robots()
    if str(target) in names:  # a bare name such as ``arm3``, never a path
        return packaged_generated(str(target))
    from .derive.errors import GeneratedCodeError

    raise GeneratedCodeError(
        target,
        f"no such file or folder (looked at {path.absolute()}) "
        "and no packaged robot of that name; give a URDF file, a folder "
        f"DIR/NAME written by `armdyn derive` or a packaged robot "
        f"({', '.join(names)})",
    )
