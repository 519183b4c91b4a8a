"""derive/urdf_model.py reads the elements the tree needs as yourdfpy reads them: yourdfpy
stays the reference, on every URDF of example-robot-data and of the test corpus."""

from __future__ import annotations

import importlib.metadata
import io
from pathlib import Path

import numpy as np
import pytest
import yourdfpy
from lxml import etree

from armdyn.derive._xmlcheck import read_urdf_xml
from armdyn.derive.errors import URDFError
from armdyn.derive.tree_checks import check_structure
from armdyn.derive.urdf_model import origin_matrix, parse_robot
from helpers import ARM3_URDF, ROOT


def _corpus() -> list[Path]:
    dist = importlib.metadata.distribution("example-robot-data")
    zoo = sorted(
        {
            Path(dist.locate_file(f))
            for f in dist.files or []
            if f.name.endswith(".urdf") and "robots" in f.parts
        }
    )
    return [ARM3_URDF, *sorted((ROOT / "tests" / "data").rglob("*.urdf")), *zoo]


def _readable(path: Path):
    """The checked XML with visuals and collisions removed, as the reader prepares it; None
    where armdyn's checks refuse the file first."""
    try:
        _, root = read_urdf_xml(path)
        check_structure(path, root)
    except URDFError:
        return None
    for xpath in ("link/visual", "link/collision", "material"):
        for el in root.findall(xpath):
            el.getparent().remove(el)
    if not root.get("name"):
        root.set("name", "robot")
    return root


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return np.allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float), rtol=0, atol=1e-14)


def _opt(x):
    return None if x is None else float(x)


@pytest.mark.parametrize("path", _corpus(), ids=lambda p: p.name)
def test_elements_equal_yourdfpys(path):
    root = _readable(path)
    if root is None:
        pytest.skip("refused by armdyn's XML checks before any element is read")
    try:
        ref = yourdfpy.URDF.load(
            io.BytesIO(etree.tostring(root)),
            build_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
        ).robot
    except Exception:  # noqa: BLE001 - yourdfpy raises bare errors on odd files
        pytest.skip("yourdfpy cannot read it (armdyn's structure checks refuse such files)")
    got = parse_robot(root)
    assert got.name == ref.name
    assert [link.name for link in got.links] == [link.name for link in ref.links]
    for a, b in zip(got.links, ref.links, strict=True):
        assert (a.inertial is None) == (b.inertial is None), a.name
        if a.inertial is not None:
            assert _same(a.inertial.origin, b.inertial.origin), a.name
            assert _opt(a.inertial.mass) == _opt(b.inertial.mass), a.name
            assert _same(a.inertial.inertia, b.inertial.inertia), a.name
    assert [j.name for j in got.joints] == [j.name for j in ref.joints]
    for a, b in zip(got.joints, ref.joints, strict=True):
        assert (a.type, a.parent, a.child) == (b.type, b.parent, b.child), a.name
        assert _same(a.origin, b.origin) and _same(a.axis, b.axis), a.name
        for attr in ("limit", "dynamics", "mimic"):
            x, y = getattr(a, attr), getattr(b, attr)
            assert (x is None) == (y is None), (a.name, attr)
        if a.limit is not None:
            assert [
                _opt(getattr(a.limit, k)) for k in ("effort", "velocity", "lower", "upper")
            ] == [_opt(getattr(b.limit, k)) for k in ("effort", "velocity", "lower", "upper")]
        if a.dynamics is not None:
            assert (_opt(a.dynamics.damping), _opt(a.dynamics.friction)) == (
                _opt(b.dynamics.damping),
                _opt(b.dynamics.friction),
            ), a.name
        if a.mimic is not None:
            assert (a.mimic.joint, a.mimic.multiplier, a.mimic.offset) == (
                b.mimic.joint,
                float(b.mimic.multiplier),
                float(b.mimic.offset),
            ), a.name


def test_the_corpus_is_read_widely():
    """Most files are compared, not skipped (the zoo alone has 69)."""
    compared = sum(_readable(p) is not None for p in _corpus())
    assert compared >= 70


def test_origin_matrix_is_fixed_axis_roll_pitch_yaw():
    def rx(a):
        return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])

    def ry(a):
        return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])

    def rz(a):
        return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])

    rng = np.random.default_rng(3)
    for _ in range(20):
        xyz, (r, p, y) = rng.uniform(-1, 1, 3), rng.uniform(-np.pi, np.pi, 3)
        T = origin_matrix(tuple(xyz), (r, p, y))
        np.testing.assert_allclose(T[:3, :3], rz(y) @ ry(p) @ rx(r), rtol=0, atol=1e-15)
        np.testing.assert_allclose(T[:3, 3], xyz, rtol=0, atol=0)
