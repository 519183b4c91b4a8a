"""The call path from Python into the generated C entry points.

Each entry point (``NAME_regressor``, ``NAME_torque``, ...) becomes a callable that takes
numpy arrays and returns numpy arrays. Two bindings give the same results and errors:

- ``extension`` (the default): a small CPython extension, ``_fastcall.c``, compiled once per
  Python and numpy version into the compile cache. Its ``Entry`` objects check each input in
  C (float64, C-contiguous, the right size, finite), call the function through its exact
  prototype and return the output; anything unusual goes to the Python fallback, which
  converts or raises the one-line error.
- ``ctypes``: prototypes with ``argtypes`` and the same checks in numpy; used when the
  extension cannot be built (no ``Python.h``, no numpy headers), or when asked for with
  ``ARMDYN_BINDING=ctypes``.

Why an extension: measured on UR5 (docs/performance.md), the per-call overhead of ctypes
with numpy arrays is 5-6 µs (one ``arr.ctypes`` per argument), several times the work of
the C function and of Pinocchio's whole ``rnea``; the extension's is a fraction of a µs.
"""

from __future__ import annotations

import ctypes
import importlib.machinery
import importlib.util
import os
import sys
import sysconfig
from _ctypes import CFuncPtr
from collections.abc import Callable, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from .arrays import FloatArray
from .cache import Build, compile_cached
from .errors import ArmdynError, CompilerError, OptionError

BINDINGS = ("extension", "ctypes")
_SOURCE = Path(__file__).resolve().parent / "_fastcall.c"
_MODULE = "armdyn_fastcall"
_extension_module: ModuleType | None = None
_extension_error: str | None = None


def binding() -> str:
    """The binding in use: ``extension`` unless ``ARMDYN_BINDING=ctypes`` or it cannot be built."""
    wanted = os.environ.get("ARMDYN_BINDING", "extension")
    if wanted not in BINDINGS:
        raise OptionError("ARMDYN_BINDING", wanted, f"choose one of {', '.join(BINDINGS)}")
    if wanted == "ctypes" or _extension() is None:
        return "ctypes"
    return "extension"


def extension_build() -> Build:
    """The cache build of the extension for this Python and numpy (optional: a failure
    leaves the ctypes binding).

    Raises:
        CompilerError: no ``Python.h`` here.
    """
    py_include = sysconfig.get_paths()["include"]
    if not (Path(py_include) / "Python.h").is_file():
        raise CompilerError(
            py_include,
            "has no Python.h (install the Python development "
            "headers, e.g. python3-dev, for the fast call path)",
        )
    tag = f"{sys.implementation.cache_tag}-numpy{np.__version__}"
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    flags = (
        "-std=c99",
        "-O2",
        "-fPIC",
        "-shared",
        f"-I{py_include}",
        f"-I{np.get_include()}",
        f"-DARMDYN_ABI_TAG={tag}",
    )
    return Build(
        [_SOURCE],
        [],
        _SOURCE.parent,
        f"{_MODULE}{suffix}",
        flags,
        _SOURCE,
        "armdyn falls back to ctypes",
        optional=True,
    )


def extension_path() -> Path:
    """Build (once, in the compile cache) the extension for this Python and numpy.

    Raises:
        ArmdynError: no ``Python.h`` here, or the compiler failed.
    """
    b = extension_build()
    path = compile_cached(b.sources, b.headers, b.include, b.lib_name, b.flags, b.where, b.hint)
    if path is None:  # pragma: no cover - compile_cached raises instead
        raise CompilerError(b.where, b.hint)
    return path


def companion_builds() -> list[Build]:
    """What a model's compile builds beside it: the extension, when this session would use
    it and it is not built yet (its compile then shares the cores with the model's, instead
    of delaying the first call)."""
    if os.environ.get("ARMDYN_BINDING", "extension") != "extension":
        return []
    try:
        return [extension_build()]
    except ArmdynError:
        return []


def fallback_reason() -> str | None:
    """Why the ctypes binding is used instead of the extension (None if it is not)."""
    _extension()
    return _extension_error


def _extension() -> ModuleType | None:
    """The compiled extension module, or None when it cannot be built here."""
    global _extension_module, _extension_error
    if _extension_module is not None or _extension_error is not None:
        return _extension_module
    try:
        path = extension_path()
        spec = importlib.util.spec_from_file_location(_MODULE, path)
        if spec is None or spec.loader is None:
            raise ImportError(f"{path} cannot be imported as an extension module")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except (ArmdynError, ImportError, OSError) as err:
        _extension_error = str(err)
        return None
    _extension_module = module
    return module


class Signature:
    """What one entry point takes and returns.

    Attributes:
        name: the entry point's key, e.g. ``torque``.
        inputs: input names in C order, e.g. ``("q", "dq", "v", "a", "theta")``.
        in_sizes: number of doubles of each input.
        out_shapes: shape of each output, e.g. ``((6, 60),)``.
        defaults: values of the trailing optional inputs (e.g. the URDF's θ).
    """

    def __init__(
        self,
        name: str,
        inputs: Sequence[str],
        in_sizes: Sequence[int],
        out_shapes: Sequence[tuple[int, ...]],
        defaults: Sequence[FloatArray] = (),
    ) -> None:
        self.name = name
        self.inputs = tuple(inputs)
        self.in_sizes = tuple(int(s) for s in in_sizes)
        self.out_shapes = tuple(tuple(int(d) for d in s) for s in out_shapes)
        self.defaults = tuple(np.ascontiguousarray(d, dtype=float) for d in defaults)

    @property
    def n_required(self) -> int:
        """Inputs without a default."""
        return len(self.inputs) - len(self.defaults)


Out = FloatArray | Sequence[FloatArray] | None
"""An entry point's ``out=``: its output array, or one per output."""


def _checked(
    sig: Signature, args: tuple[object, ...], out: Out
) -> tuple[list[FloatArray], list[FloatArray]]:
    """Inputs as contiguous float64 arrays and the outputs, or the one-line error."""
    if not sig.n_required <= len(args) <= len(sig.inputs):
        want = f"{sig.n_required} to {len(sig.inputs)}" if sig.defaults else f"{len(sig.inputs)}"
        raise OptionError(
            sig.name, f"{len(args)} arguments", f"pass {want}: {', '.join(sig.inputs)}"
        )
    xs: list[FloatArray] = []
    for i, (what, size) in enumerate(zip(sig.inputs, sig.in_sizes, strict=True)):
        x = args[i] if i < len(args) else None
        if x is None and i >= sig.n_required:
            x = sig.defaults[i - sig.n_required]
        try:
            arr = np.ascontiguousarray(x, dtype=float).reshape(-1)
        except (TypeError, ValueError) as err:
            raise OptionError(what, type(x).__name__, "pass an array of numbers") from err
        if arr.size != size:
            raise OptionError(what, f"array of {arr.size}", f"expected {size} values")
        if not np.all(np.isfinite(arr)):
            raise OptionError(what, "non-finite values", "pass finite numbers")
        xs.append(arr)
    if out is None:
        return xs, [np.empty(s) for s in sig.out_shapes]
    outs = [out] if len(sig.out_shapes) == 1 else list(out)
    if len(outs) != len(sig.out_shapes):
        raise OptionError("out", f"{len(outs)} arrays", f"pass {len(sig.out_shapes)}")
    checked: list[FloatArray] = []
    for o, shape in zip(outs, sig.out_shapes, strict=True):
        if not (
            isinstance(o, np.ndarray)
            and o.dtype == np.float64
            and o.shape == shape
            and o.flags.c_contiguous
            and o.flags.writeable
            and o.flags.aligned
        ):
            raise OptionError(
                "out",
                f"{getattr(o, 'dtype', type(o).__name__)} {getattr(o, 'shape', '')}",
                f"pass a writeable C-contiguous float64 array of shape {shape}",
            )
        checked.append(o)
    return xs, checked


def _status_error(
    sig: Signature, status: int, where: object, q: FloatArray | None = None
) -> ArmdynError:
    from .errors import GeneratedCodeError, NotPositiveDefiniteError
    from .floating import QUAT_STATUS, quaternion_problem
    from .forward import NOT_PD_STATUS

    if status == QUAT_STATUS and q is not None:
        problem = quaternion_problem(q) or "the base quaternion q[3:7] is not of unit norm"
        return OptionError(
            "q",
            f"{sig.name}: {problem}",
            "pass a unit quaternion (x, y, z, w): divide it by its norm",
        )
    if status == NOT_PD_STATUS and "theta" in sig.inputs:
        return NotPositiveDefiniteError(sig.name)
    return GeneratedCodeError(
        where, f"{sig.name} returned {status}; regenerate the folder with `armdyn derive`"
    )


def _positional(
    sig: Signature, args: tuple[object, ...], named: dict[str, object]
) -> tuple[object, ...]:
    """``args`` with the inputs given by name put in their places, as Python would (None
    for a defaulted input, e.g. ``theta=None``, takes its default)."""
    missing = object()
    given: list[object] = [*args, *([missing] * (len(sig.inputs) - len(args)))]
    for key, value in named.items():
        if key not in sig.inputs:
            raise TypeError(f"{sig.name}() got an unexpected keyword argument {key!r}")
        k = sig.inputs.index(key)
        if k < len(args):
            raise TypeError(f"{sig.name}() got multiple values for argument {key!r}")
        given[k] = value
    while given and given[-1] is missing:
        given.pop()
    for k, x in enumerate(given):
        if x is missing:
            if k < sig.n_required:
                raise TypeError(f"{sig.name}() missing argument {sig.inputs[k]!r}")
            given[k] = None
    return tuple(given)


def bind(fn: CFuncPtr, sig: Signature, where: object) -> Callable[..., Any]:
    """A callable ``f(*inputs, out=None)`` for the C function ``fn`` of signature ``sig``.

    Args:
        fn: the function in a loaded ``ctypes.CDLL``.
        sig: its inputs and outputs.
        where: the generated folder, named in errors.

    Returns:
        The output array (a tuple for several outputs); inputs are array-likes of the
        sizes in ``sig`` (any shape), outputs have the shapes in ``sig``.
    """
    n_args = len(sig.inputs) + len(sig.out_shapes)
    fn.argtypes = [ctypes.c_void_p] * n_args
    fn.restype = ctypes.c_int

    def call_ctypes(
        *args: object, out: Out = None, **named: object
    ) -> FloatArray | tuple[FloatArray, ...]:
        if named:  # inputs by name (model.mass_matrix(q, theta=...)): the C path is positional
            args = _positional(sig, args, named)
        xs, outs = _checked(sig, args, out)
        status = fn(*(a.ctypes.data for a in (*xs, *outs)))
        if status != 0:
            raise _status_error(sig, status, where, xs[0] if sig.inputs[0] == "q" else None)
        return outs[0] if len(outs) == 1 else tuple(outs)

    call_ctypes.__name__ = sig.name
    extension = None if binding() == "ctypes" else _extension()
    if extension is None:
        return call_ctypes
    address = ctypes.cast(fn, ctypes.c_void_p).value
    # Inputs the C checks do not take (lists, other dtypes, bad sizes, non-finite values, a
    # bad out=) go to call_ctypes: it converts, or raises the one-line error.
    entry: Callable[..., Any] = extension.Entry(
        address,
        sig.in_sizes,
        sig.out_shapes,
        sig.defaults,
        call_ctypes,
        f"{sig.name}({', '.join(sig.inputs)}, out=None)",
    )
    return entry
