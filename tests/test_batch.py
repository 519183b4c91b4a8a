"""The generated batch entry point NAME_regressor_batch and model.regressor_batch."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armdyn.derive.errors import OptionError
from armdyn.derive.loader import load


def _states(rng, N: int, n: int) -> list[np.ndarray]:
    return [rng.uniform(-2.0, 2.0, (N, n)) for _ in range(4)]


def test_batch_equals_per_sample_calls(derived, rng):
    model = load(derived)
    n, p = model.nv, model.n_params
    xs = _states(rng, 37, n)
    Y = model.regressor_batch(*xs)
    assert Y.shape == (37, n, p)
    ref = np.stack([model.regressor(*(x[k] for x in xs)) for k in range(37)])
    np.testing.assert_allclose(Y, ref, rtol=0, atol=0)  # the same C, bit for bit


def test_batch_layout_is_recorded_in_the_manifest(derived):
    m = json.loads((derived / "manifest.json").read_text())
    n, p = m["nv"], m["n_params"]
    layout = m["layouts"]["regressor_batch"]
    assert layout["shape"] == ["N", n, p] and layout["input_shape"] == ["N", n]
    assert layout["symbol"] == f"{m['name']}_regressor_batch"
    header = (derived / m["c_files"]["header"]).read_text()
    assert f"int {layout['symbol']}(size_t N," in header


def test_batch_out_stacked_and_empty(arm3, rng):
    xs = _states(rng, 5, 3)
    out = np.full((15, 30), np.nan)
    got = arm3.regressor_batch(*xs, out=out)
    assert got is out
    np.testing.assert_allclose(out[3:6], arm3.regressor(*(x[1] for x in xs)), rtol=0, atol=0)
    assert arm3.regressor_batch(*(x[:0] for x in xs)).shape == (0, 3, 30)


@pytest.mark.parametrize(
    "bad, what",
    [
        (lambda xs: (xs[0][:, :2], *xs[1:]), "q"),
        (lambda xs: (xs[0], xs[1][:4], *xs[2:]), "dq"),
        (lambda xs: (*xs[:3], np.where(xs[3] > 0, np.inf, xs[3])), "a"),
        (lambda xs: (xs[0].ravel(), *xs[1:]), "q"),
    ],
)
def test_batch_refuses_bad_inputs(arm3, rng, bad, what):
    xs = _states(rng, 5, 3)
    with pytest.raises(OptionError, match=f"^{what}"):
        arm3.regressor_batch(*bad(xs))


def test_batch_refuses_a_bad_out(arm3, rng):
    xs = _states(rng, 5, 3)
    with pytest.raises(OptionError, match="^out"):
        arm3.regressor_batch(*xs, out=np.empty((5, 30, 3)))
    with pytest.raises(OptionError, match="^out"):
        arm3.regressor_batch(*xs, out=np.empty((5, 3, 30), dtype=np.float32))


@pytest.mark.parametrize("threads", [1, 2, 3, 7, None], ids=lambda t: f"threads={t}")
def test_threaded_blocks_equal_one_call(arm3, rng, threads):
    """Blocks of uneven size on several threads write the same bytes as one call, into a
    fresh array and into a strided-offset out= alike; each block is the per-sample C."""
    xs = _states(rng, 40_001, 3)
    one = arm3.regressor_batch(*xs, threads=1)
    got = arm3.regressor_batch(*xs, threads=threads)
    np.testing.assert_array_equal(got, one)
    out = np.full((40_001 * 3, 30), np.nan)
    assert arm3.regressor_batch(*xs, out=out, threads=threads) is out
    np.testing.assert_array_equal(out.reshape(one.shape), one)
    for k in (0, 13_333, 13_334, 40_000):  # block edges for 3 threads
        np.testing.assert_array_equal(one[k], arm3.regressor(*(x[k] for x in xs)))


@pytest.mark.parametrize("threads", [0, -1, 1.5, True, "2"])
def test_bad_thread_counts_are_one_line(arm3, rng, threads):
    with pytest.raises(OptionError, match="^threads") as info:
        arm3.regressor_batch(*_states(rng, 5, 3), threads=threads)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("offset", [0, 8], ids=["aligned-16", "aligned-8"])
def test_streamed_batch_equals_per_sample_calls(arm3, rng, offset):
    """Above STREAM_MIN_DOUBLES the C writes W with streaming stores from a stack buffer:
    the same bits as one NAME_regressor call per sample, into a buffer aligned to 16 bytes
    or only to 8 (the copy's first element then goes by a plain store)."""
    from armdyn.derive.batch_c import STREAM_MIN_DOUBLES

    n, p = 3, 30
    N = STREAM_MIN_DOUBLES // (n * p) + 3
    xs = _states(rng, N, n)
    raw = np.full(N * n * p * 8 + 16, 0xFF, dtype=np.uint8)  # NaN bytes where not written
    start = (-raw.ctypes.data) % 16 + offset
    out = raw[start : start + N * n * p * 8].view(np.float64).reshape(N, n, p)
    assert out.ctypes.data % 16 == offset % 16
    arm3.regressor_batch(*xs, out=out, threads=1)
    for k in (0, 1, N // 2, N - 1):
        np.testing.assert_array_equal(out[k], arm3.regressor(*(x[k] for x in xs)))
    below = arm3.regressor_batch(*(x[: N - 3] for x in xs), threads=1)  # not streamed
    np.testing.assert_array_equal(out[: N - 3], below)
