"""Which generated folder a simulation uses: a folder, a packaged robot or a URDF.

A URDF (a ``.urdf`` path, or ``example-robot-data:FILE`` for a robot of the
example-robot-data package armdyn depends on) is derived with the default options into the
compile cache, never into the user's tree (:func:`derive.cached.derive_in_cache`).
A scenario's ``lock`` makes joints fixed (:func:`locked_folder`): a gripper's fingers
leave the model instead of being held by the controller.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
from collections.abc import Sequence
from pathlib import Path

from ..derive.cache import cache_dir
from ..derive.cached import derive_in_cache, source_digest

EXAMPLE_ROBOT_DATA = "example-robot-data:"
"""Prefix of a URDF of the example-robot-data package: ``example-robot-data:panda.urdf``."""


def example_robot_urdf(file_name: str) -> Path | None:
    """The installed example-robot-data URDF called ``file_name``, or None."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    for f in dist.files or []:
        if f.name == file_name and "robots" in f.parts:
            return Path(str(dist.locate_file(f)))
    return None


def derived_folder(urdf: Path) -> Path:
    """The generated folder of ``urdf`` (default options) in the cache, derived if missing.

    Raises:
        URDFError: the URDF cannot be derived (one line naming the file and the element).
    """
    return derive_in_cache(urdf)


def urdf_path(model: str, base: Path) -> Path | None:
    """The URDF ``model`` names (relative to ``base``), or None if it names no URDF."""
    if model.startswith(EXAMPLE_ROBOT_DATA):
        return example_robot_urdf(model[len(EXAMPLE_ROBOT_DATA) :])
    if model.endswith(".urdf"):
        path = Path(model)
        return path if path.is_absolute() else base / path
    return None


def model_folder(where: object, model: object, base: Path | None = None) -> Path:
    """A scenario's ``model`` as a generated folder.

    Args:
        where: the scenario file, or ``--model`` (named in errors).
        model: a generated folder or a ``.urdf`` file relative to ``base`` (default: the
            scenario file's folder), ``example-robot-data:FILE.urdf``, or a name without a
            ``/`` that is no folder there (``arm3``): a robot shipped with armdyn
            (:func:`armdyn.packaged.packaged_robots`). A URDF is derived into the cache
            (:func:`derived_folder`).

    Raises:
        ScenarioError: ``model`` names no URDF, generated folder or packaged robot.
        URDFError: the URDF cannot be derived.
    """
    from ..packaged import packaged_generated, packaged_robots
    from .errors import ScenarioError
    from .parse_settings import MODEL_HINT

    if not isinstance(model, str) or not model:
        raise ScenarioError(where, "model", MODEL_HINT)
    key = "model" if where != "--model" else "value"
    base = Path(str(where)).resolve().parent if base is None else base
    urdf = urdf_path(model, base)
    if model.startswith(EXAMPLE_ROBOT_DATA) and urdf is None:
        raise ScenarioError(
            where,
            key,
            f"{model!r}: the installed example-robot-data has no "
            "such URDF; give the file name of one of its robots, e.g. "
            "example-robot-data:ur5_robot.urdf",
        )
    if urdf is not None:
        if not urdf.is_file():
            raise ScenarioError(where, key, f"{model!r}: no URDF file at {urdf}")
        return derived_folder(urdf)
    candidate = Path(model)
    if not candidate.is_absolute():
        candidate = base / model
    if "/" not in model and not candidate.exists() and model in packaged_robots():
        return packaged_generated(model)
    if not (candidate / "manifest.json").is_file():
        raise ScenarioError(
            where,
            key,
            f"{model!r}: no generated folder at {candidate}; give "
            "a URDF, derive one with `armdyn derive URDF --out DIR` and give "
            "its DIR/NAME, or name a packaged robot "
            f"({', '.join(packaged_robots())})",
        )
    return candidate


def locked_folder(folder: Path, joints: Sequence[str], where: object) -> Path:
    """The model of ``folder``'s URDF with ``joints`` made fixed at q = 0, in the cache.

    The generated folder's ``source.urdf`` is edited (each named joint's type set to
    ``fixed``, its ``<mimic>`` and any ``<mimic>`` naming it removed) and derived like any
    URDF: the locked bodies merge into their parents, and the model has fewer joints.

    Raises:
        ScenarioError: a name is no movable joint of the URDF (``where``: the scenario).
    """
    from lxml import etree

    from ..derive._xmlcheck import read_urdf_xml
    from ..derive.manifest import SOURCE_URDF
    from .errors import ScenarioError

    _, root = read_urdf_xml(folder / SOURCE_URDF)
    movable = {
        joint: j
        for j in root.findall("joint")
        if j.get("type") != "fixed" and (joint := j.get("name")) is not None
    }
    for i, name in enumerate(joints):
        if name not in movable:
            raise ScenarioError(
                where,
                f"lock[{i}]",
                f"{name!r} is no movable joint of the model; its joints are {', '.join(movable)}",
            )
        movable[name].set("type", "fixed")
    for j in root.findall("joint"):
        mimic = j.find("mimic")
        if mimic is not None and (j.get("name") in joints or mimic.get("joint") in joints):
            j.remove(mimic)
    data = etree.tostring(root, xml_declaration=True, encoding="utf-8")
    key = hashlib.sha256(data + source_digest().encode()).hexdigest()[:24]
    edited = cache_dir() / "derived" / f"{key}.urdf"
    edited.parent.mkdir(parents=True, exist_ok=True)
    tmp = edited.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_bytes(data)
    tmp.replace(edited)
    return derived_folder(edited)
