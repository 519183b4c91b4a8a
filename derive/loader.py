"""A generated folder, compiled once (:mod:`derive.library`) and callable from Python
(:mod:`derive.fastcall`).

The shared library lives in a cache outside the generated folder (:mod:`derive.cache`),
keyed by the hash of the sources and the compile command: ``$ARMDYN_CACHE``, else
``$XDG_CACHE_HOME/armdyn``, else ``~/.cache/armdyn``. Nothing is opened unverified
(:func:`derive.library.edited_files`).
"""

from __future__ import annotations

import ctypes
import os
from _ctypes import CFuncPtr
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .arrays import FloatArray
from .batch_c import BATCH_KEY
from .entry_points import lookup
from .errors import GeneratedCodeError, OptionError
from .fastcall import Signature, bind
from .floating import QUAT_STATUS, quaternion_problem
from .library import CFLAGS, compile_flags, compile_folder, compile_library, edited_files
from .manifest import SOURCE_URDF, Manifest

if TYPE_CHECKING:  # CasADi is imported only by CompiledModel.casadi: loading stays quick
    import casadi as ca


class CompiledModel:
    """Generated dynamics of one robot, callable from Python.

    Attributes:
        folder: the generated folder.
        manifest: its :class:`derive.manifest.Manifest`.
        theta: (p,) parameters of the URDF.
        param_names: names of θ's entries.
        joint_names: joint names in q order.
        base_map: (r, 10 n) K with θ_base = K θ_standard, or None for standard parameters
            (friction parameters, if any, follow the r base ones in θ).
        standard_theta: (10 n,) standard parameters of the URDF.
        nv, n_params: velocity coordinates (degrees of freedom), p parameters.
        nq: configuration coordinates (size of q): nv, or nv + 1 with a free-flyer base
            (q = [x, y, z, qx, qy, qz, qw, joints]; the quaternion of unit norm).
        root: ``fixed`` or ``free-flyer``.
        library: the loaded ctypes library (its C functions are ``library.NAME_*``).
        <key>: each entry point of :data:`derive.entry_points.ENTRY_POINTS` the folder has
            (``model.regressor(q, dq, v, a)``, ``model.mass_matrix(q, theta=None)``, ...):
            its inputs in order (see ``ENTRY_POINTS[k].summary`` for what it returns; a
            trailing ``theta`` defaults to the URDF's), ``out=`` an array (a tuple of them
            for several outputs) written in place. :meth:`regressor_batch` and
            :meth:`casadi` are methods of their own.

    Args:
        folder: the generated folder.
        allow_edited: compile files that differ from the manifest anyway, with a warning
            line on stderr each time (for diagnosis, e.g. ``armdyn verify``); by default
            such a folder is refused.

    Raises:
        GeneratedCodeError: the manifest is unreadable or a file differs from it
            (:func:`edited_files`); the message names the file.
    """

    def __init__(
        self, folder: str | os.PathLike[str] | Manifest, allow_edited: bool = False
    ) -> None:
        if isinstance(folder, Manifest):  # e.g. load(derive(urdf))
            folder = folder.folder_path
        self.folder = Path(folder)
        self.manifest = Manifest.read(self.folder)
        self.nv = self.manifest.nv
        self.nq = self.manifest.nq
        self.root = self.manifest.root
        self.n_params = self.manifest.n_params
        self.theta = np.array(self.manifest.theta, dtype=float)
        self.param_names = list(self.manifest.param_names)
        self.joint_names = self.manifest.joint_names
        base = self.manifest.base
        self.base_map = None if base is None else np.array(base.K, dtype=float)
        self.standard_theta = np.array(self.manifest.standard_theta, dtype=float)
        self.library_path = compile_folder(self.manifest, allow_edited=allow_edited)
        try:
            self.library = ctypes.CDLL(str(self.library_path))
            functions = {
                key: getattr(self.library, symbol) for key, symbol in self.manifest.c_api.items()
            }
        except (OSError, AttributeError) as err:
            raise GeneratedCodeError(
                self.folder,
                "its library lacks the functions the "
                "manifest names; regenerate it with `armdyn derive`",
            ) from err
        self._calls = {
            key: bind(fn, self._signature(key), self.folder) for key, fn in functions.items()
        }
        # model.<key> is the binding itself, found in the instance's dict (no method call)
        self.__dict__.update(self._calls)

    @property
    def source_urdf(self) -> Path:
        """The folder's copy of the URDF it was derived from."""
        return self.folder / SOURCE_URDF

    def _signature(self, key: str) -> Signature:
        """Inputs and output shapes of entry point ``key``, from the manifest's layouts."""
        layout = self.manifest.layouts.entries[key]
        inputs = list(layout.inputs)
        sizes = [self.manifest.layouts.inputs[arg] for arg in inputs]
        defaults = [self.theta] if inputs[-1] == "theta" else []
        return Signature(key, inputs, sizes, self.manifest.output_shapes(key), defaults)

    def _call(self, key: str) -> Callable[..., Any]:
        """The binding of entry point ``key``; a clear error if the folder lacks it."""
        try:
            return self._calls[key]
        except KeyError:
            ep = lookup(key)
            flag = " --derivatives" if ep is not None and ep.derivatives else ""
            raise OptionError(
                key,
                f"not generated in {self.folder}",
                f"re-derive with `{self.manifest.command}{flag}`",
            ) from None

    def __getattr__(self, key: str) -> Callable[..., Any]:
        """``model.<key>(...)``: the entry point ``key`` of :mod:`derive.entry_points`
        (an attribute of the instance; this runs only for one the folder lacks).

        Each is one call into the binding of :mod:`derive.fastcall`: inputs are checked
        there (sizes, finite values) with the same one-line OptionError whatever the
        binding; a trailing ``theta`` defaults to the URDF's; ``out=`` takes a preallocated
        float64 array of the output's shape (a tuple of them for several outputs), so a
        loop allocates nothing.

        Raises:
            OptionError: ``key`` is an entry point this folder was derived without.
            AttributeError: ``key`` is no entry point.
        """
        if key.startswith("_") or lookup(key) is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {key!r}")
        return self._call(key)

    def __dir__(self) -> list[str]:
        return sorted({*super().__dir__(), *self._calls})

    def __repr__(self) -> str:
        return f"CompiledModel({str(self.folder)!r}, nv={self.nv}, n_params={self.n_params})"

    def regressor_batch(
        self,
        q: ArrayLike,
        dq: ArrayLike,
        v: ArrayLike,
        a: ArrayLike,
        *,
        out: FloatArray | None = None,
        threads: int | None = None,
    ) -> FloatArray:
        """Y for N samples in C (``NAME_regressor_batch``): an (N, n, p) array.

        Args:
            q, dq, v, a: (N, n) arrays, row k one sample.
            out: a writeable C-contiguous float64 array of shape (N, n, p) or (N n, p).
            threads: the samples are split in this many contiguous blocks, one C call each,
                run at once (the calls release the GIL). None: one per available core, at
                most one per :data:`BATCH_BLOCK` samples. The result does not depend on it.

        Returns:
            ``out`` or a new (N, n, p) array; ``.reshape(-1, p)`` is the stacked (N n, p)
            W of identification, without a copy. After an error its content is undefined.
        """
        call = self.__dict__.get("_batch_call") or self._bind_batch()
        n, p = self.nv, self.n_params
        xs: list[FloatArray] = []
        for what, x in zip(("q", "dq", "v", "a"), (q, dq, v, a), strict=True):
            try:
                arr = np.ascontiguousarray(x, dtype=float)
            except (TypeError, ValueError) as err:
                raise OptionError(what, type(x).__name__, "pass an (N, n) array") from err
            width = self.nq if what == "q" else n
            if arr.ndim != 2 or arr.shape[1] != width or (xs and arr.shape[0] != xs[0].shape[0]):
                want = f"q (N, {self.nq}), dq, v, a (N, {n})" if self.nq != n else f"(N, {n})"
                raise OptionError(
                    what,
                    f"array of shape {arr.shape}",
                    f"pass {want} arrays, the same N for q, dq, v and a",
                )
            if not np.all(np.isfinite(arr)):
                raise OptionError(what, "non-finite values", "pass finite numbers")
            xs.append(arr)
        N = xs[0].shape[0]
        if out is None:
            out = np.empty((N, n, p))
        elif not (
            isinstance(out, np.ndarray)
            and out.dtype == np.float64
            and out.shape in ((N, n, p), (N * n, p))
            and out.flags.c_contiguous
            and out.flags.writeable
            and out.flags.aligned
        ):
            raise OptionError(
                "out",
                f"{getattr(out, 'dtype', type(out).__name__)} {getattr(out, 'shape', '')}",
                f"pass a writeable C-contiguous float64 array of shape {(N, n, p)} or {(N * n, p)}",
            )
        status = _run_blocks(call, N, xs, out, _batch_threads(threads, N), n * p)
        if status == QUAT_STATUS:
            bad = next((k for k in range(N) if quaternion_problem(xs[0][k])), 0)
            problem = quaternion_problem(xs[0][bad]) or "the base quaternion is not of unit norm"
            raise OptionError(
                "q",
                f"regressor_batch sample {bad}: {problem}",
                "pass unit quaternions (x, y, z, w): divide each by its norm",
            )
        if status != 0:
            raise GeneratedCodeError(
                self.folder,
                f"regressor_batch returned {status}; regenerate the folder with `armdyn derive`",
            )
        return out

    def _bind_batch(self) -> Callable[..., int]:
        """The ctypes function of ``NAME_regressor_batch`` (one call per batch: its overhead
        of a few µs is nothing next to N samples, so no extension type is needed)."""
        layout = self.manifest.layouts.batch.get(BATCH_KEY)
        fn: CFuncPtr | None = (
            getattr(self.library, str(layout.get("symbol", "")), None) if layout else None
        )
        if fn is None:
            raise GeneratedCodeError(
                self.folder,
                "has no regressor_batch entry point (derived "
                "by an older armdyn); regenerate it with `armdyn derive`",
            )
        fn.argtypes = [ctypes.c_size_t] + [ctypes.c_void_p] * 5
        fn.restype = ctypes.c_int
        self._batch_call = fn
        return fn

    def casadi(self, key: str, *, derivatives: bool = True) -> ca.Function:
        """The compiled ``key`` as a ``casadi.Function`` with exact Jacobians.

        ``casadi.external`` on the same library: ``regressor``, ``mass_matrix``,
        ``coriolis``, ``gravity``, ``torque`` or ``forward_dynamics``, with the inputs and
        output of the plain entry point (names as in the manifest's layouts; matrices
        column-major as CasADi stores them). In a folder derived with ``--derivatives`` its
        Jacobian is the generated ``jac_`` entry point (exact, from the derivative C; see
        :mod:`derive.casadi_api`), so ``ca.jacobian``, ``Function.jacobian()`` and
        ``casadi.Opti`` work through it; there are no second derivatives (ipopt:
        ``hessian_approximation="limited-memory"``).

        Args:
            key: the entry point.
            derivatives: require the Jacobians; False returns the function of any folder
                for numerical evaluation only.

        Raises:
            OptionError: ``key`` is not a CasADi entry point of the folder, or the folder
                was derived without ``--derivatives`` and ``derivatives`` is True.
        """
        import casadi as ca

        symbols = self.manifest.casadi_external
        if key not in symbols:
            raise OptionError("key", key, f"choose one of {', '.join(sorted(symbols))}")
        if derivatives and not hasattr(self.library, "jac_" + symbols[key]):
            raise OptionError(
                "casadi",
                key,
                f"{self.folder} has no CasADi Jacobians: "
                f"re-derive with `{self.manifest.command} --derivatives`, or "
                "pass derivatives=False for numerical evaluation only",
            )
        return ca.external(symbols[key], str(self.library_path))


def load(folder: str | os.PathLike[str] | Manifest, allow_edited: bool = False) -> CompiledModel:
    """Check, compile (once, cached) and load a folder written by ``armdyn derive``.

    Every file must match the sha256 in the manifest and the cached library its build
    record; checked once per call, before anything is compiled or opened.

    Args:
        folder: ``DIR/NAME`` holding ``NAME.c``, ``NAME.h`` and ``manifest.json``, or the
            :class:`derive.manifest.Manifest` that :func:`derive.pipeline.derive` returns.
        allow_edited: see :class:`CompiledModel` (warns each time it is used).
    """
    return CompiledModel(folder, allow_edited=allow_edited)


BATCH_BLOCK = 16384
"""Samples per thread below which :meth:`CompiledModel.regressor_batch` uses fewer threads
(a thread costs ~0.1 ms to start; a block of this size takes a few ms)."""


def _batch_threads(threads: int | None, N: int) -> int:
    if threads is None:
        cores = (
            len(os.sched_getaffinity(0))
            if hasattr(os, "sched_getaffinity")
            else (os.cpu_count() or 1)
        )
        return max(1, min(cores, N // BATCH_BLOCK))
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise OptionError(
            "threads", repr(threads), "pass an integer >= 1, or None for the available cores"
        )
    return max(1, min(threads, N))


def _run_blocks(
    call: Callable[..., int], N: int, xs: list[FloatArray], out: FloatArray, threads: int, row: int
) -> int:
    """``call`` on ``threads`` contiguous blocks of the N samples; the first non-zero status
    (0 if none). ``row``: outputs per sample."""
    if threads == 1:
        return call(N, *(x.ctypes.data for x in xs), out.ctypes.data)
    from concurrent.futures import ThreadPoolExecutor

    bounds = np.linspace(0, N, threads + 1).astype(int)

    def block(k: int) -> int:
        lo, hi = int(bounds[k]), int(bounds[k + 1])
        return call(
            hi - lo,
            *(x.ctypes.data + lo * x.strides[0] for x in xs),
            out.ctypes.data + lo * row * out.itemsize,
        )

    with ThreadPoolExecutor(threads) as pool:
        statuses = list(pool.map(block, range(threads)))
    return next((s for s in statuses if s != 0), 0)


__all__ = ["CFLAGS", "CompiledModel", "compile_flags", "compile_library", "edited_files", "load"]
