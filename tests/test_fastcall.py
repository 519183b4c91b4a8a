"""The Python call path (derive.fastcall): both bindings give the same values and errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from armdyn.derive import fastcall
from armdyn.derive.errors import OptionError
from armdyn.derive.loader import load
from helpers import ARM3_GENERATED

CALLS = {  # entry point -> (inputs without θ, has θ)
    "regressor": (("q", "dq", "v", "a"), False),
    "mass_matrix": (("q",), True),
    "coriolis": (("q", "dq"), True),
    "gravity": (("q",), True),
    "torque": (("q", "dq", "v", "a"), True),
}


@pytest.fixture(scope="module")
def model():
    return load(ARM3_GENERATED)


@pytest.fixture(scope="module")
def ctypes_model():
    with pytest.MonkeyPatch.context() as mp:  # the binding is chosen when the model loads
        mp.setenv("ARMDYN_BINDING", "ctypes")
        return load(ARM3_GENERATED)


def _inputs(rng, n):
    return {k: rng.uniform(-1.5, 1.5, n) for k in ("q", "dq", "v", "a")}


def test_extension_is_the_default_binding(model):
    assert fastcall.binding() == "extension"
    assert type(model._calls["torque"]).__name__ == "Entry"


@pytest.mark.parametrize("key", sorted(CALLS))
def test_bindings_agree_with_each_other_and_theta(model, ctypes_model, rng, key):
    assert type(ctypes_model._calls[key]).__name__ == "function"
    names, has_theta = CALLS[key]
    theta = model.theta * rng.uniform(0.5, 1.5, model.n_params)
    for _ in range(5):
        x = _inputs(rng, model.nv)
        args = [x[k] for k in names]
        fast, slow = getattr(model, key)(*args), getattr(ctypes_model, key)(*args)
        assert fast.shape == slow.shape
        np.testing.assert_array_equal(fast, slow)  # the same C function, bit for bit
        if has_theta:
            t_fast = getattr(model, key)(*args, theta)
            np.testing.assert_array_equal(t_fast, getattr(ctypes_model, key)(*args, theta))
            assert np.max(np.abs(t_fast - fast)) > 1e-6  # θ is really used


def test_torque_equals_regressor_times_theta(model, rng):
    for _ in range(5):
        x = _inputs(rng, model.nv)
        Y = model.regressor(x["q"], x["dq"], x["v"], x["a"])
        tau = model.torque(x["q"], x["dq"], x["v"], x["a"])
        np.testing.assert_allclose(tau, Y @ model.theta, rtol=0, atol=1e-10)


def test_out_arrays_are_filled_and_returned(model, rng):
    x = _inputs(rng, model.nv)
    Y = np.full((model.nv, model.n_params), np.nan)
    got = model.regressor(x["q"], x["dq"], x["v"], x["a"], out=Y)
    assert got is Y
    np.testing.assert_array_equal(Y, model.regressor(x["q"], x["dq"], x["v"], x["a"]))
    tau = np.empty(model.nv)
    assert model.torque(x["q"], x["dq"], x["v"], x["a"], out=tau) is tau


@pytest.mark.parametrize("binding", ["extension", "ctypes"])
def test_unusual_inputs_are_converted(model, ctypes_model, rng, binding):
    m = model if binding == "extension" else ctypes_model
    x = _inputs(rng, m.nv)
    ref = m.torque(x["q"], x["dq"], x["v"], x["a"])
    q_list = list(x["q"])
    q_col = x["q"].reshape(-1, 1)
    q_strided = np.repeat(x["q"], 2)[::2]
    q_f32 = x["q"].astype(np.float32)
    for q in (q_list, q_col, q_strided):
        np.testing.assert_array_equal(m.torque(q, x["dq"], x["v"], x["a"]), ref)
    np.testing.assert_allclose(
        m.torque(q_f32, x["dq"], x["v"], x["a"]), ref, rtol=0, atol=1e-4 * np.max(np.abs(ref))
    )


BAD = [
    ("q", lambda x: x[:2], "q='array of 2': expected 3 values"),
    ("dq", lambda x: np.r_[x, 0.0], "dq='array of 4': expected 3 values"),
    ("v", lambda x: np.where(np.arange(3) == 1, np.nan, x), "v='non-finite values'"),
    ("a", lambda x: np.where(np.arange(3) == 0, np.inf, x), "a='non-finite values'"),
    ("q", lambda x: "abc", "q="),
]


@pytest.mark.parametrize("binding", ["extension", "ctypes"])
@pytest.mark.parametrize("what,bad,message", BAD, ids=[f"{b[0]}-{i}" for i, b in enumerate(BAD)])
def test_bad_input_is_one_clear_error(model, ctypes_model, rng, binding, what, bad, message):
    m = model if binding == "extension" else ctypes_model
    x = _inputs(rng, m.nv)
    x[what] = bad(x[what])
    with pytest.raises(OptionError) as info:
        m.torque(x["q"], x["dq"], x["v"], x["a"])
    assert str(info.value).startswith(message), str(info.value)


@pytest.mark.parametrize("binding", ["extension", "ctypes"])
def test_bad_theta_and_out_are_refused(model, ctypes_model, rng, binding):
    m = model if binding == "extension" else ctypes_model
    x = _inputs(rng, m.nv)
    with pytest.raises(OptionError, match="theta='array of 29': expected 30"):
        m.gravity(x["q"], m.theta[:-1])
    bad_theta = m.theta.copy()
    bad_theta[4] = np.nan
    with pytest.raises(OptionError, match="theta='non-finite values'"):
        m.gravity(x["q"], bad_theta)
    for out in (
        np.empty(4),
        np.empty(3, dtype=np.float32),
        np.empty((3, 1)),
        np.empty(6)[::2],
        [0.0, 0.0, 0.0],
    ):
        with pytest.raises(OptionError, match="out="):
            m.gravity(x["q"], out=out)
    readonly = np.empty(3)
    readonly.setflags(write=False)
    with pytest.raises(OptionError, match="out="):
        m.gravity(x["q"], out=readonly)


def test_wrong_argument_count_is_one_clear_error(model):
    with pytest.raises(OptionError, match="pass 4: q, dq, v, a"):
        model._calls["regressor"](np.zeros(3))
    with pytest.raises(OptionError, match="pass 4: q, dq, v, a"):
        model.regressor(np.zeros(3))  # model.<key> is the binding itself
    with pytest.raises(TypeError, match="unexpected keyword argument 'thetaa'"):
        model.mass_matrix(np.zeros(3), thetaa=np.ones(30))
    with pytest.raises(TypeError, match="multiple values for argument 'q'"):
        model.mass_matrix(np.zeros(3), q=np.zeros(3))
    np.testing.assert_array_equal(
        model.mass_matrix(np.zeros(3), theta=model.theta), model.mass_matrix(np.zeros(3))
    )
    np.testing.assert_array_equal(
        model.mass_matrix(np.zeros(3), theta=None), model.mass_matrix(np.zeros(3), model.theta)
    )


def test_a_missing_python_header_falls_back_to_ctypes(tmp_path):
    # A Python without its headers (no python3-dev): the same values through ctypes.
    code = (
        "import json, sysconfig, numpy as np\n"
        "paths = sysconfig.get_paths()\n"
        f"sysconfig.get_paths = lambda: {{**paths, 'include': {str(tmp_path)!r}}}\n"
        "from armdyn.derive import fastcall\n"
        "from armdyn.derive.loader import load\n"
        f"m = load({str(ARM3_GENERATED)!r})\n"
        "assert fastcall.binding() == 'ctypes', fastcall.binding()\n"
        "print(json.dumps(m.gravity(np.array([0.1, 0.2, 0.3])).tolist()))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    ref = load(ARM3_GENERATED).gravity(np.array([0.1, 0.2, 0.3]))
    np.testing.assert_array_equal(np.array(json.loads(proc.stdout)), ref)


def test_bad_binding_setting_is_one_clear_error(monkeypatch):
    monkeypatch.setenv("ARMDYN_BINDING", "cffi")
    with pytest.raises(OptionError, match="ARMDYN_BINDING='cffi'"):
        fastcall.binding()
