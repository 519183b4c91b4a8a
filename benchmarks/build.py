"""Building the benchmark drivers and libraries, all through armdyn's compile cache.

Every binary is an entry of :func:`armdyn.derive.cache.compile_cached` in
:func:`~armdyn.derive.cache.cache_dir` (``$ARMDYN_CACHE``): keyed on the compiler, the flags and
every source and header, checked against its build record (size, sha256) before each use,
rebuilt when damaged. C is compiled by the library's compiler (``$CC``, else ``cc``), C++ by
``$CXX``, else ``c++``.

* :func:`library_driver` -- ``library_bench.c``, kernels of shared libraries only;
* :func:`pinocchio_driver` -- ``pinocchio_bench.cpp``, Pinocchio's algorithms and kernels of
  shared libraries in one process, with the flags of the pin wheel's CMake package;
* :func:`shared_library` -- a benchmark's own C functions as a shared library (e.g.
  ``bench_dynamics.py``'s candidate forms), for either driver's ``--library``.
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path

from armdyn.derive import cache
from armdyn.derive.errors import ArmdynError

from .cxx_config import APT_HINT, CxxConfig, pinocchio_cxx_config, version_header
from .errors import HarnessError

BENCH_DIR = Path(__file__).resolve().parent
#: The headers every driver includes (part of each driver's cache key).
DRIVER_HEADERS = (BENCH_DIR / "bench_timing.h", BENCH_DIR / "bench_kernels.h")
LIBRARY_DRIVER = BENCH_DIR / "library_bench.c"
PINOCCHIO_DRIVER = BENCH_DIR / "pinocchio_bench.cpp"
#: Optimisation flags of the drivers (the armdyn library is built by the loader's flags).
DEFAULT_OPT = ("-O3", "-DNDEBUG")

_COMPILER_LOCK = threading.Lock()


def c_compiler() -> str:
    """The C compiler, the library's own: ``$CC``, else ``cc``."""
    return cache.compiler()


def cxx_compiler() -> str:
    """The C++ compiler: ``$CXX``, else ``c++``."""
    return os.environ.get("CXX", "c++")


def library_driver(opt: Sequence[str] = DEFAULT_OPT) -> Path:
    """``library_bench.c`` compiled (cached); the path of the executable."""
    return _build(
        [LIBRARY_DRIVER], "library_bench", (*opt, "-ldl"), c_compiler(), "install gcc or set $CC"
    )


def pinocchio_driver(opt: Sequence[str] = DEFAULT_OPT, cfg: CxxConfig | None = None) -> Path:
    """``pinocchio_bench.cpp`` compiled against the pin wheel (cached; the first build takes
    about a minute); the path of the executable."""
    cfg = cfg or pinocchio_cxx_config()
    # compile_cached puts the flags before the source: keep the libraries even if the
    # linker drops unreferenced ones by default (--as-needed)
    flags = (*opt, *cfg.flags(), "-Wl,--no-as-needed", *cfg.link_flags(), "-ldl")
    return _build(
        [PINOCCHIO_DRIVER],
        "pinocchio_bench",
        flags,
        cxx_compiler(),
        f"install g++ or set $CXX; for Eigen and urdfdom: `{APT_HINT}`",
        extra_headers=[version_header(cfg)],
    )


def shared_library(source: Path, lib_name: str, flags: Sequence[str] = DEFAULT_OPT) -> Path:
    """A C file compiled into a shared library (cached, ``-fPIC -shared`` added); its path."""
    return _build(
        [source],
        lib_name,
        ("-std=c99", *flags, "-fPIC", "-shared"),
        c_compiler(),
        "install gcc or set $CC",
        include=source.parent,
        headers=[],
    )


def _build(
    sources: list[Path],
    name: str,
    flags: Sequence[str],
    compiler: str,
    hint: str,
    include: Path = BENCH_DIR,
    headers: Sequence[Path] = DRIVER_HEADERS,
    extra_headers: Sequence[Path] = (),
) -> Path:
    """One compile_cached entry built by ``compiler``; armdyn's errors as HarnessError."""
    try:
        with _compiler(compiler):
            return cache.compile_cached(
                sources,
                [*headers, *extra_headers],
                include,
                name,
                tuple(flags),
                sources[0].parent,
                hint,
            )
    except ArmdynError as exc:
        output = getattr(exc, "output", "")
        first = next((ln.strip() for ln in output.splitlines() if "error" in ln.lower()), "")
        raise HarnessError(
            f"building {name} failed: {exc}" + (f" ({first})" if first else "")
        ) from exc


@contextlib.contextmanager
def scratch_cache(folder: Path) -> Iterator[Path]:
    """``$ARMDYN_CACHE`` set to ``folder`` inside the block (to time a compile into an empty
    cache), restored after it: the drivers stay in the user's cache, built once."""
    old = os.environ.get("ARMDYN_CACHE")
    os.environ["ARMDYN_CACHE"] = str(folder)
    try:
        yield folder
    finally:
        if old is None:
            del os.environ["ARMDYN_CACHE"]
        else:
            os.environ["ARMDYN_CACHE"] = old


@contextlib.contextmanager
def _compiler(name: str) -> Iterator[None]:
    """``$CC`` set to ``name`` while compile_cached runs (it reads the compiler from there)."""
    with _COMPILER_LOCK:
        old = os.environ.get("CC")
        os.environ["CC"] = name
        try:
            yield
        finally:
            if old is None:
                del os.environ["CC"]
            else:
                os.environ["CC"] = old
