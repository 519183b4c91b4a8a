"""The packaged robots: where they are found and how a bare name such as ``arm3`` resolves.

From a checkout (the editable install) the packaged data is the repository's own; the same
code from a wheel is tested in test_wheel.py.
"""

from __future__ import annotations

import pytest

from armdyn.cli import main
from armdyn.derive.errors import GeneratedCodeError
from armdyn.packaged import (
    data_root,
    is_checkout,
    packaged_generated,
    packaged_robots,
    packaged_urdf,
    resolve_target,
)
from helpers import ARM3_GENERATED, ARM3_URDF, ROOT


def test_checkout_data_is_the_repository():
    assert data_root() == ROOT and is_checkout()
    assert packaged_robots() == ["arm3"]
    assert packaged_urdf() == ARM3_URDF and packaged_generated() == ARM3_GENERATED


def test_a_bare_name_resolves_to_the_packaged_robot(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert resolve_target("arm3") == ARM3_GENERATED


def test_an_existing_path_wins_over_a_packaged_name(tmp_path, monkeypatch):
    (tmp_path / "arm3").mkdir()
    monkeypatch.chdir(tmp_path)
    assert resolve_target("arm3") == tmp_path.joinpath("arm3").relative_to(tmp_path)
    assert resolve_target(ARM3_URDF) == ARM3_URDF


@pytest.mark.parametrize("target", ["arm9", "sub/arm3", "missing.urdf"])
def test_neither_path_nor_packaged_robot(tmp_path, monkeypatch, target):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(GeneratedCodeError) as info:
        resolve_target(target)
    assert info.value.path == target
    assert f"looked at {tmp_path / target}" in str(info.value)
    assert str(info.value).endswith("or a packaged robot (arm3)")


def test_verify_of_an_unknown_name_is_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["verify", "arm9"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.startswith("armdyn verify: error: arm9: no such file or folder")
    assert err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []
