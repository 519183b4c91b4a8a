"""Compile generated C once, cache it, and call it from Python through ctypes.

The shared library lives in a cache outside the generated folder, keyed by the hash of the
sources and the compile command: ``$ARMDYN_CACHE``, else ``$XDG_CACHE_HOME/armdyn``, else
``~/.cache/armdyn``.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from .errors import CompilerError, GeneratedCodeError, OptionError
from .manifest import Manifest

CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared")
_DOUBLE_P = ctypes.POINTER(ctypes.c_double)


def cache_dir() -> Path:
    """The folder holding compiled libraries."""
    if os.environ.get("ARMDYN_CACHE"):
        return Path(os.environ["ARMDYN_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "armdyn"


def compiler() -> str:
    """The C compiler: ``$CC``, else ``cc``."""
    return os.environ.get("CC", "cc")


def compile_cached(sources: list[Path], headers: list[Path], include: Path, lib_name: str,
                   flags: tuple[str, ...], where: Path, hint: str, parts: int = 1) -> Path:
    """Compile C sources into a shared library in the cache, keyed by their hash.

    Args:
        sources, headers: the files; all of them (and the command) make the cache key.
        include: folder passed with ``-I``.
        lib_name: file name of the library, e.g. ``libarm3.so``.
        flags: compiler flags.
        where: the folder named in errors.
        hint: what the user should do when the compiler fails.
        parts: with more than 1, each source is compiled that many times at once, with
            ``-DARMDYN_PART=1..parts`` (generated files split their functions that way),
            and the objects are linked: the cores share a large file's compile time.

    Returns:
        The library's path; compiled only when not already cached.
    """
    digest = hashlib.sha256(" ".join((compiler(), *flags, f"parts={parts}")).encode())
    for f in (*sources, *headers):
        try:
            digest.update(f.name.encode() + b"\0" + f.read_bytes())
        except OSError as err:
            raise GeneratedCodeError(f, "is missing; regenerate with `armdyn derive`") from err
    lib = cache_dir() / digest.hexdigest()[:32] / lib_name
    if lib.exists():
        return lib
    try:
        lib.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=".so", dir=lib.parent)
    except OSError as err:
        raise GeneratedCodeError(cache_dir(), f"the compile cache cannot be written "
                                 f"({err.strerror}); set ARMDYN_CACHE to a writable "
                                 "folder") from err
    os.close(fd)
    objects = [f"{tmp}.{k}.o" for k in range(len(sources) * parts)] if parts > 1 else []
    if parts > 1:
        steps = [[[compiler(), *flags, "-c", f"-DARMDYN_PART={part}", f"-I{include}",
                   str(src), "-o", objects[i * parts + part - 1]]
                  for i, src in enumerate(sources) for part in range(1, parts + 1)],
                 [[compiler(), *flags, *objects, "-o", tmp, "-lm"]]]
    else:
        steps = [[[compiler(), *flags, f"-I{include}", *map(str, sources), "-o", tmp, "-lm"]]]
    try:
        for commands in steps:
            _run_all(commands, where, hint)
        os.replace(tmp, lib)  # atomic: a concurrent reader sees no half-written library
    finally:  # also on KeyboardInterrupt or SIGTERM (SystemExit): no stray temp file
        for path in (tmp, *objects):
            if os.path.exists(path):
                os.unlink(path)
    return lib


def _run_all(commands: list[list[str]], where: Path, hint: str) -> None:
    """Run compiler commands at the same time; raise CompilerError for the first failure."""
    procs = []
    try:
        for cmd in commands:
            try:
                procs.append(subprocess.Popen(cmd, stdout=subprocess.DEVNULL,
                                              stderr=subprocess.PIPE, text=True))
            except FileNotFoundError as err:
                raise CompilerError(where, f"C compiler {compiler()!r} not found; install "
                                    "gcc or set $CC") from err
        results = [(p.communicate()[1], p.returncode) for p in procs]
    finally:
        for p in procs:  # an interrupt must not leave compilers running
            if p.poll() is None:
                p.kill()
                p.wait()
    for stderr, code in results:
        if code != 0:
            tail = "\n".join(stderr.strip().splitlines()[-5:])
            raise CompilerError(where, f"{compiler()} failed (exit {code}); {hint}", tail)


def compile_library(folder: str | os.PathLike, extra_flags: tuple[str, ...] = ()) -> Path:
    """Compile a generated folder into a cached shared library.

    Returns:
        The path of the shared library; compiled only when not already cached.
    """
    folder = Path(folder)
    manifest = Manifest.read(folder)
    return compile_cached([folder / manifest.c_files["source"]],
                          [folder / manifest.c_files["header"]], folder,
                          f"lib{manifest.name}.so", (*CFLAGS, *extra_flags), folder,
                          "regenerate the folder or check the compiler",
                          parts=int(manifest.c_files.get("parts", 1)))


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
        nv, n_params: n joints (degrees of freedom), p parameters.
        library: the loaded ctypes library (its C functions are ``library.NAME_*``).
    """

    def __init__(self, folder: str | os.PathLike) -> None:
        self.folder = Path(folder)
        self.manifest = Manifest.read(self.folder)
        self.nv = self.manifest.nv
        self.n_params = self.manifest.n_params
        self.theta = np.array(self.manifest.theta, dtype=float)
        self.param_names = list(self.manifest.param_names)
        self.joint_names = self.manifest.joint_names
        base = self.manifest.base
        self.base_map = None if base is None else np.array(base["K"], dtype=float)
        self.standard_theta = np.array(self.manifest.standard_theta, dtype=float)
        self.library_path = compile_library(self.folder)
        try:
            self.library = ctypes.CDLL(str(self.library_path))
            self._fn = {key: getattr(self.library, symbol)
                        for key, symbol in self.manifest.c_api.items()}
        except (OSError, AttributeError) as err:
            raise GeneratedCodeError(self.folder, "its library lacks the functions the "
                                     "manifest names; regenerate it with `armdyn derive`") from err
        for fn in self._fn.values():
            fn.restype = ctypes.c_int

    def __repr__(self) -> str:
        return f"CompiledModel({str(self.folder)!r}, nv={self.nv}, n_params={self.n_params})"

    def _vec(self, x, size: int, what: str) -> np.ndarray:
        arr = np.ascontiguousarray(x, dtype=float).reshape(-1)
        if arr.size != size:
            raise OptionError(what, f"array of {arr.size}", f"expected {size} values")
        if not np.all(np.isfinite(arr)):
            raise OptionError(what, "non-finite values", "pass finite numbers")
        return arr

    def _call(self, key: str, shape: tuple[int, ...], *args: np.ndarray) -> np.ndarray:
        out = np.empty(shape)
        ptrs = [a.ctypes.data_as(_DOUBLE_P) for a in args]
        status = self._fn[key](*ptrs, out.ctypes.data_as(_DOUBLE_P))
        if status != 0:
            raise GeneratedCodeError(self.folder, f"{key} returned {status}")
        return out

    def regressor(self, q, dq, v, a) -> np.ndarray:
        """Y(q, q̇, v, a) as an (n, p) array; Y θ = M a + C v + G."""
        n = self.nv
        return self._call("regressor", (n, self.n_params), self._vec(q, n, "q"),
                          self._vec(dq, n, "dq"), self._vec(v, n, "v"), self._vec(a, n, "a"))

    def _theta(self, theta) -> np.ndarray:
        return self.theta if theta is None else self._vec(theta, self.n_params, "theta")

    def mass_matrix(self, q, theta=None) -> np.ndarray:
        """M(q) as an (n, n) array; θ defaults to the URDF's."""
        n = self.nv
        return self._call("mass_matrix", (n, n), self._vec(q, n, "q"), self._theta(theta))

    def coriolis(self, q, dq, theta=None) -> np.ndarray:
        """Christoffel-consistent C(q, q̇) as an (n, n) array."""
        n = self.nv
        return self._call("coriolis", (n, n), self._vec(q, n, "q"), self._vec(dq, n, "dq"),
                          self._theta(theta))

    def casadi(self, key: str):
        """The compiled ``key`` (``regressor``, ``mass_matrix``, ...) as a ``casadi.Function``.

        Through ``casadi.external`` on the same library: it can be called inside CasADi
        expressions (numerically; it provides no derivatives).
        """
        import casadi as ca

        symbols = self.manifest.casadi_external
        if key not in symbols:
            raise OptionError("key", key, f"choose one of {', '.join(sorted(symbols))}")
        return ca.external(symbols[key], str(self.library_path))

    def torque(self, q, dq, v, a, theta=None) -> np.ndarray:
        """τ = M a + C v + G = Y θ as an (n,) array, by the O(n) recursion."""
        n = self.nv
        return self._call("torque", (n,), self._vec(q, n, "q"), self._vec(dq, n, "dq"),
                          self._vec(v, n, "v"), self._vec(a, n, "a"), self._theta(theta))

    def gravity(self, q, theta=None) -> np.ndarray:
        """G(q) as an (n,) array (N m or N)."""
        n = self.nv
        return self._call("gravity", (n,), self._vec(q, n, "q"), self._theta(theta))


def load(folder: str | os.PathLike) -> CompiledModel:
    """Compile (once, cached) and load a folder written by ``armdyn derive``.

    Args:
        folder: ``DIR/NAME`` holding ``NAME.c``, ``NAME.h`` and ``manifest.json``.
    """
    return CompiledModel(folder)


def clear_cache() -> None:
    """Remove every cached library."""
    shutil.rmtree(cache_dir(), ignore_errors=True)
