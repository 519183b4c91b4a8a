"""Typed derive options: a wrong value from Python is the same clear OptionError as from the CLI."""

from __future__ import annotations

import typing

import pytest

from armdyn.cli import build_parser
from armdyn.derive import options
from armdyn.derive.errors import OptionError
from armdyn.derive.pipeline import DeriveOptions
from armdyn.derive.reader import load_tree
from armdyn.derive.regressor import build_model
from helpers import ARM3_URDF


@pytest.fixture(scope="module")
def tree():
    return load_tree(ARM3_URDF)


def _raises(call, option: str, value: str, *choices: str) -> OptionError:
    with pytest.raises(OptionError) as info:
        call()
    err = info.value
    msg = str(err)
    assert err.option == option and "\n" not in msg, msg
    assert repr(value) in msg or value in msg, msg
    for choice in choices:
        assert choice in msg, msg
    return err


def test_build_model_refuses_a_misspelt_params(tree):
    err = _raises(lambda: build_model(tree, params="bsae"), "params", "bsae", "standard", "base")
    assert err.value == "bsae"


@pytest.mark.parametrize("friction", [("stiction",), ("viscous", "viscous"), "viscous", 3])
def test_build_model_refuses_bad_friction(tree, friction):
    with pytest.raises(OptionError) as info:
        build_model(tree, friction=friction)
    assert info.value.option == "friction"


@pytest.mark.parametrize("width", [-1.0, float("nan"), float("inf"), "wide", True])
def test_build_model_refuses_bad_coulomb_width(tree, width):
    with pytest.raises(OptionError) as info:
        build_model(tree, friction=("coulomb",), coulomb_width=width)
    assert info.value.option == "coulomb_width"


def test_build_model_names_the_bad_friction_kind(tree):
    _raises(
        lambda: build_model(tree, friction=("viscous", "stiction")),
        "friction",
        "stiction",
        "viscous",
        "coulomb",
    )


def test_load_tree_refuses_a_misspelt_inertia_check():
    _raises(
        lambda: load_tree(ARM3_URDF, inertia="wran"), "--inertia-check", "wran", "strict", "warn"
    )


@pytest.mark.parametrize(
    ("kwargs", "option", "value"),
    [
        ({"params": "bsae"}, "--params", "bsae"),
        ({"inertia": "lenient"}, "--inertia-check", "lenient"),
        ({"friction": ("stiction",)}, "--friction", "stiction"),
        ({"coulomb_width": -0.5}, "--coulomb-width", "-0.5"),
    ],
)
def test_derive_options_name_the_flag_and_the_value(kwargs, option, value):
    _raises(lambda: DeriveOptions(**kwargs), option, value)


def test_derive_options_normalize_friction_and_width():
    opts = DeriveOptions(friction=["viscous", "coulomb"], coulomb_width=1)
    assert opts.friction == ("viscous", "coulomb") and isinstance(opts.friction, tuple)
    assert opts.coulomb_width == 1.0 and isinstance(opts.coulomb_width, float)
    assert DeriveOptions.from_dict(opts.as_dict()) == opts
    hash(opts)  # frozen and hashable with a list given


def test_the_literal_types_and_their_values_are_one_list():
    hints = typing.get_type_hints(DeriveOptions)
    assert typing.get_args(hints["params"]) == options.PARAMS_KINDS == ("standard", "base")
    assert typing.get_args(hints["inertia"]) == options.INERTIA_CHECKS == ("strict", "warn")
    assert typing.get_args(hints["mimic"]) == options.MIMIC_KINDS == ("independent", "couple")
    assert typing.get_args(typing.get_args(hints["friction"])[0]) == options.FRICTION_KINDS
    sub = build_parser()._subparsers._group_actions[0].choices  # the CLI offers the same
    for cmd in ("derive", "verify"):
        acts = {a.dest: a for a in sub[cmd]._actions}
        assert tuple(acts["params"].choices) == options.PARAMS_KINDS
        assert tuple(acts["inertia_check"].choices) == options.INERTIA_CHECKS
        assert tuple(acts["mimic"].choices) == options.MIMIC_KINDS
