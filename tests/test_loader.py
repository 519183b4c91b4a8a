"""derive.load: the compiled generated C against Pinocchio, the cache, bad input."""

from __future__ import annotations

import dataclasses
import hashlib
import shutil

import numpy as np
import pytest

from armdyn.derive.errors import CompilerError, GeneratedCodeError, OptionError
from armdyn.derive.library import compile_library
from armdyn.derive.loader import load
from armdyn.derive.manifest import Manifest
from armdyn.derive.reader import load_tree
from armdyn.derive.reference import pinocchio_reference
from armdyn.derive.verify import random_states
from helpers import ARM3_GENERATED


def test_compiled_functions_equal_pinocchio(derived, robot_urdf):
    model = load(derived)
    ref = pinocchio_reference(robot_urdf)
    tree = load_tree(robot_urdf)
    assert model.joint_names == ref.joint_names
    np.testing.assert_allclose(model.theta, ref.theta, rtol=0, atol=1e-12)
    for q, dq, v, a in random_states(tree, 8, seed=11):
        scale = max(1.0, np.abs(ref.slotine_li(q, dq, v, a)).max())
        Y = model.regressor(q, dq, v, a)
        assert Y.shape == (model.nv, model.n_params)
        np.testing.assert_allclose(
            Y @ model.theta, ref.slotine_li(q, dq, v, a), rtol=0, atol=1e-12 * scale
        )
        np.testing.assert_allclose(
            model.mass_matrix(q), ref.mass_matrix(q), rtol=0, atol=1e-12 * scale
        )
        np.testing.assert_allclose(
            model.coriolis(q, dq), ref.coriolis(q, dq), rtol=0, atol=1e-12 * scale
        )
        np.testing.assert_allclose(model.gravity(q), ref.gravity(q), rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(
            model.torque(q, dq, dq, a), ref.rnea(q, dq, a), rtol=0, atol=1e-12 * scale
        )


def test_theta_argument_changes_the_dynamics(derived, robot_urdf, rng):
    model = load(derived)
    ref = pinocchio_reference(robot_urdf)
    theta = model.theta.copy()
    theta[-10:] *= 1.5  # a heavier last body stays physically consistent
    ref.set_theta(theta)
    q = random_states(load_tree(robot_urdf), 1, seed=12)[0][0]
    np.testing.assert_allclose(model.mass_matrix(q, theta), ref.mass_matrix(q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(model.gravity(q, theta), ref.gravity(q), rtol=0, atol=1e-11)


def test_library_is_cached_outside_the_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("ARMDYN_CACHE", str(tmp_path / "cache"))
    folder = tmp_path / "arm3"
    shutil.copytree(ARM3_GENERATED, folder)
    lib = compile_library(folder)
    assert lib.is_relative_to(tmp_path / "cache")
    stamp = lib.stat().st_mtime_ns
    assert compile_library(folder) == lib and lib.stat().st_mtime_ns == stamp
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        p.name for p in ARM3_GENERATED.iterdir()
    )
    (folder / "arm3.c").write_text((folder / "arm3.c").read_text() + "\n/* edited */\n")
    manifest = Manifest.read(folder)  # a folder whose manifest lists its edited C
    files = {
        **manifest.files,
        "arm3.c": hashlib.sha256((folder / "arm3.c").read_bytes()).hexdigest(),
    }
    dataclasses.replace(manifest, files=files).write(folder)
    assert compile_library(folder) != lib  # new sources, new key


def test_bad_arrays_raise_option_errors():
    model = load(ARM3_GENERATED)
    with pytest.raises(OptionError, match="q"):
        model.gravity([0.0, 0.0])
    with pytest.raises(OptionError, match="non-finite"):
        model.regressor([0, np.nan, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0])
    with pytest.raises(OptionError, match="theta"):
        model.mass_matrix([0, 0, 0], theta=np.ones(5))


def test_missing_folder_and_compiler_failure(tmp_path, monkeypatch):
    with pytest.raises(GeneratedCodeError, match="manifest.json"):
        load(tmp_path)
    monkeypatch.setenv("ARMDYN_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "false")
    with pytest.raises(CompilerError, match="failed"):
        load(ARM3_GENERATED)
    monkeypatch.setenv("CC", "/nonexistent/cc")
    with pytest.raises(CompilerError, match="not found"):
        load(ARM3_GENERATED)


def test_the_two_halves_link_to_the_whole(tmp_path, monkeypatch):
    """Compiled in two parts at once (ARMDYN_PART) or whole, the library computes the same."""
    import ctypes

    from armdyn.derive.cache import compile_cached

    monkeypatch.setenv("ARMDYN_CACHE", str(tmp_path / "cache"))
    src, hdr = ARM3_GENERATED / "arm3.c", ARM3_GENERATED / "arm3.h"
    flags = ("-std=c99", "-O2", "-fPIC", "-shared")
    whole = compile_cached([src], [hdr], ARM3_GENERATED, "libw.so", flags, ARM3_GENERATED, "")
    split = compile_cached(
        [src], [hdr], ARM3_GENERATED, "libs.so", flags, ARM3_GENERATED, "", parts=2
    )
    assert whole != split
    q = (ctypes.c_double * 3)(0.1, -0.7, 1.3)
    theta = (ctypes.c_double * 30)(*load(ARM3_GENERATED).theta)
    outs = []
    for lib in (whole, split):
        M = (ctypes.c_double * 9)()
        assert ctypes.CDLL(str(lib)).arm3_mass_matrix(q, theta, M) == 0
        outs.append(list(M))
    assert outs[0] == outs[1]
    assert not list((tmp_path / "cache").rglob("*.o"))  # the objects are removed


def test_a_missing_derivative_entry_point_names_the_flag(arm3):
    """The "not generated" error of a registry row that needs ``--derivatives`` says so;
    a key that is no entry point is an ordinary AttributeError."""
    from armdyn.derive.entry_points import derivative_keys

    for key in derivative_keys():
        with pytest.raises(OptionError, match=f"{key}.*not generated.*--derivatives"):
            getattr(arm3, key)
    with pytest.raises(AttributeError, match="no attribute 'regressr'"):
        arm3.regressr  # noqa: B018
