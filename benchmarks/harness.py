"""Benchmark Pinocchio's C++ algorithms against the library that ``armdyn.derive.load`` opens.

Builds small driver binaries (cached under a build directory) and runs them in the same
process tree:

* ``pinocchio_regressor.cpp`` -- ``pinocchio::computeJointTorqueRegressor`` and
  ``pinocchio::rnea`` on a URDF (and ``pinocchio_coriolis.cpp``: ``crba`` and
  ``computeCoriolisMatrix``, when M or C is timed), linked to the ``pin`` wheel's
  ``libpinocchio_*.so``; the compile definitions, include directories, libraries and C++
  standard are read from the CMake package files the wheel ships (``cmeel.prefix/lib/cmake/*``);
* ``library_bench.c`` -- the entry points (``NAME_regressor``, ``NAME_torque``, ...) of the
  shared library that ``armdyn.derive.loader.compile_library`` returns for a generated folder
  ``DIR/NAME``: the very file ``load()`` opens, built with the loader's ``CFLAGS`` (two halves,
  linked) and cached in ``$ARMDYN_CACHE``. The driver opens it with ``dlopen``.
  ``library_flags`` (``--library-flags -O3``) appends flags to the loader's for a study; the
  library is then built by the same loader code, with a different cache key.

Each binary reports the median (and min, max) ns per call over blocks of about 20 ms. With
callgrind, each function is also run for two fixed call counts N1 < N2 and the instructions per
call are ``(count(N2) - count(N1)) / (N2 - N1)``, which cancels the start-up cost.

CLI::

    python benchmarks/harness.py --urdf PATH [--generated DIR/NAME] [--callgrind] [--opt -O3]
        [--functions regressor,torque] [--library-flags -O3]

Library::

    from benchmarks.harness import run
    result = run("urdf/arm3.urdf", "generated/arm3", callgrind=True)
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

BENCH_DIR = Path(__file__).resolve().parent
PINOCCHIO_SOURCE = BENCH_DIR / "pinocchio_regressor.cpp"
PINOCCHIO_MC_SOURCE = BENCH_DIR / "pinocchio_coriolis.cpp"
LIBRARY_DRIVER = BENCH_DIR / "library_bench.c"
#: Entry points the library driver can time, in its order.
ENTRY_POINTS = ("regressor", "mass_matrix", "coriolis", "gravity", "torque")
#: The Pinocchio function each armdyn entry point is compared with (label in the result).
PINOCCHIO_PEERS = {"regressor": "pinocchio_regressor", "torque": "pinocchio_rnea",
                   "mass_matrix": "pinocchio_crba", "coriolis": "pinocchio_coriolis"}

#: CMake targets whose usage requirements the Pinocchio benchmark is compiled with.
PINOCCHIO_TARGETS = ("pinocchio::pinocchio_default", "pinocchio::pinocchio_parsers")
#: Call counts of the two fixed-count callgrind runs (multiples of the drivers' 16 input sets).
CALLGRIND_CALLS = (160, 1760)
DEFAULT_OPT = "-O3"
APT_HINT = "apt-get install libeigen3-dev liburdfdom-headers-dev"

# Headers that Pinocchio's CMake package gets from packages the wheel does not ship.
_EXTERNAL_HEADERS = {"Eigen3::Eigen": "Eigen/Core", "urdfdom": "urdf_model/model.h"}
_SYSTEM_INCLUDE_DIRS = (Path("/usr/include"), Path("/usr/local/include"))


class HarnessError(RuntimeError):
    """A one-line, user-facing error (missing tool, header, file, or a failed build or run)."""


@dataclass
class CxxConfig:
    """Compiler and linker settings for code using Pinocchio, read from its CMake package."""

    prefix: Path
    cxx_standard: int | None
    definitions: list[str] = field(default_factory=list)
    include_dirs: list[Path] = field(default_factory=list)
    compile_options: list[str] = field(default_factory=list)
    libraries: list[Path] = field(default_factory=list)

    def flags(self) -> list[str]:
        """Return the compile and link flags (everything but optimisation, sources, output)."""
        out = [f"-std=gnu++{self.cxx_standard}"] if self.cxx_standard else []
        out += [f"-D{d}" for d in self.definitions]
        out += [f"-I{d}" for d in self.include_dirs]
        out += self.compile_options
        return out

    def link_flags(self) -> list[str]:
        """Return the libraries to link, each with an rpath to its directory."""
        rpaths = dict.fromkeys(str(lib.parent) for lib in self.libraries)
        return [str(lib) for lib in self.libraries] + [f"-Wl,-rpath,{d}" for d in rpaths]


@dataclass
class GeneratedCode:
    """An armdyn-generated folder ``DIR/NAME`` and the entries of its ``manifest.json``."""

    folder: Path
    name: str
    nv: int
    n_params: int
    function: str
    source: Path
    header: Path
    entry_points: tuple[str, ...] = ()


# --------------------------------------------------------------------------------------------
# Pinocchio's CMake package
# --------------------------------------------------------------------------------------------


def find_cmeel_prefix() -> Path:
    """Locate the ``cmeel.prefix`` directory of the installed ``pin`` wheel.

    ``ARMDYN_CMEEL_PREFIX`` overrides the search.
    """
    env = os.environ.get("ARMDYN_CMEEL_PREFIX")
    if env:
        prefix = Path(env)
    else:
        spec = importlib.util.find_spec("pinocchio")
        if spec is None or spec.origin is None:
            raise HarnessError(
                "Pinocchio is not importable: run with the venv's python (/work/venv/bin/python)"
                " or `pip install pin`"
            )
        found = [p for p in Path(spec.origin).resolve().parents if p.name == "cmeel.prefix"]
        if not found:
            raise HarnessError(f"no cmeel.prefix above {spec.origin}; set ARMDYN_CMEEL_PREFIX")
        prefix = found[0]
    if not (prefix / "include" / "pinocchio").is_dir():
        raise HarnessError(f"no Pinocchio headers under {prefix / 'include'}")
    return prefix


def _split_cmake_list(value: str) -> list[str]:
    """Split a CMake list on ``;`` outside generator expressions ``$<...>``."""
    items, depth, start, i = [], 0, 0, 0
    while i < len(value):
        if value.startswith("$<", i):
            depth += 1
            i += 2
            continue
        if value[i] == ">" and depth:
            depth -= 1
        elif value[i] == ";" and not depth:
            items.append(value[start:i])
            start = i + 1
        i += 1
    items.append(value[start:])
    return [item for item in items if item]


def _unescape_cmake(value: str) -> str:
    """Undo CMake's backslash escapes in a quoted argument."""
    return re.sub(r"\\(.)", r"\1", value)


def _import_prefix(targets_file: Path, text: str) -> Path:
    """Return the ``_IMPORT_PREFIX`` a ``*Targets.cmake`` file computes from its own location.

    The file applies ``get_filename_component(... PATH)`` once per directory level.
    """
    levels = len(re.findall(r"get_filename_component\(\s*_IMPORT_PREFIX\b", text))
    return targets_file.parents[max(levels, 1) - 1]


def _read_cmake_targets(prefix: Path) -> dict[str, dict[str, Any]]:
    """Parse every exported-targets file under the prefix.

    Returns ``{target: {property: raw value, "_dir": package directory}}`` with
    ``${_IMPORT_PREFIX}`` already substituted.
    """
    package_dirs = sorted(
        {f.parent for pattern in ("lib*/cmake/*/*Targets*.cmake", "share/*/cmake/*Targets*.cmake")
         for f in prefix.glob(pattern)}
    )
    targets: dict[str, dict[str, Any]] = {}
    for package_dir in package_dirs:
        files = sorted(package_dir.glob("*Targets*.cmake"))
        texts = {f: f.read_text(errors="replace") for f in files}
        main = [f for f, t in texts.items() if "get_filename_component(_IMPORT_PREFIX" in t]
        import_prefix = _import_prefix(main[0], texts[main[0]]) if main else prefix
        for text in texts.values():
            for match in re.finditer(
                r"set_target_properties\(\s*(\S+)\s+PROPERTIES\s+(.*?)\n\s*\)", text, re.S
            ):
                props = targets.setdefault(match.group(1), {"_dir": package_dir})
                for key, raw in re.findall(r'(\w+)\s+"((?:[^"\\]|\\.)*)"', match.group(2)):
                    value = _unescape_cmake(raw)
                    props[key] = value.replace("${_IMPORT_PREFIX}", str(import_prefix))
    return targets


def _expand(items: list[str], targets: dict[str, dict[str, Any]]) -> list[str]:
    """Expand the generator expressions an installed package uses; drop the others."""
    out: list[str] = []
    for item in items:
        m = re.fullmatch(r"\$<([A-Z_]+):(.*)>", item, re.S)
        if not m:
            out.append(item)
        elif m.group(1) == "TARGET_PROPERTY" and "," in m.group(2):
            name, prop = m.group(2).split(",", 1)
            out += _expand(_split_cmake_list(targets.get(name, {}).get(prop, "")), targets)
        elif m.group(1) in ("INSTALL_INTERFACE", "LINK_ONLY"):
            out += _expand(_split_cmake_list(m.group(2)), targets)
    return out


def _imported_location(props: dict[str, Any]) -> Path | None:
    """Return the library file of an imported target (Release configuration preferred)."""
    for key in ("IMPORTED_LOCATION_RELEASE", "IMPORTED_LOCATION"):
        if props.get(key):
            return Path(props[key])
    others = sorted(k for k in props if k.startswith("IMPORTED_LOCATION_"))
    return Path(props[others[0]]) if others else None


def _cxx_standard(package_dirs: list[Path], features: list[str]) -> int | None:
    """Highest C++ standard required by ``CHECK_MINIMAL_CXX_STANDARD`` or ``cxx_std_NN``."""
    found = [int(f[len("cxx_std_"):]) for f in features if re.fullmatch(r"cxx_std_\d+", f)]
    for package_dir in package_dirs:
        for config in package_dir.glob("*Config.cmake"):
            text = config.read_text(errors="replace")
            found += [int(s) for s in re.findall(r"CHECK_MINIMAL_CXX_STANDARD\(\s*(\d+)", text)]
    return max(found, default=None)


def _find_header(header: str, dirs: Sequence[Path]) -> Path | None:
    """Return the first directory of ``dirs`` containing ``header``."""
    return next((d for d in dirs if (d / header).is_file()), None)


def _extend_unique(items: list[Any], new: Iterable[Any]) -> None:
    """Append the elements of ``new`` not yet in ``items``, keeping the order."""
    for item in new:
        if item not in items:
            items.append(item)


def pinocchio_cxx_config(prefix: Path | None = None) -> CxxConfig:
    """Collect the usage requirements of :data:`PINOCCHIO_TARGETS`, transitively, as CMake would.

    Dependencies outside the wheel (Eigen, urdfdom headers) are looked up in the usual places;
    a missing one raises :class:`HarnessError` with the ``apt-get`` line that installs it.
    """
    prefix = prefix or find_cmeel_prefix()
    targets = _read_cmake_targets(prefix)
    missing_targets = [t for t in PINOCCHIO_TARGETS if t not in targets]
    if missing_targets:
        raise HarnessError(
            f"CMake targets {', '.join(missing_targets)} not found under {prefix}/lib/cmake"
        )

    cfg = CxxConfig(prefix=prefix, cxx_standard=None)
    features: list[str] = []
    package_dirs: list[Path] = []
    external: list[str] = []
    seen: set[str] = set()

    def visit(name: str) -> None:
        if name in seen:
            return
        seen.add(name)
        props = targets.get(name)
        if props is None:
            external.append(name)
            return
        if props["_dir"] not in package_dirs:
            package_dirs.append(props["_dir"])

        def prop(key: str) -> list[str]:
            return _expand(_split_cmake_list(props.get(key, "")), targets)

        _extend_unique(cfg.definitions, prop("INTERFACE_COMPILE_DEFINITIONS"))
        _extend_unique(cfg.include_dirs, map(Path, prop("INTERFACE_INCLUDE_DIRECTORIES")))
        _extend_unique(cfg.compile_options, prop("INTERFACE_COMPILE_OPTIONS"))
        features.extend(prop("INTERFACE_COMPILE_FEATURES"))
        location = _imported_location(props)
        if location is not None and location not in cfg.libraries:
            if not location.is_file():
                raise HarnessError(f"{name}: library {location} does not exist")
            cfg.libraries.append(location)
        for dep in prop("INTERFACE_LINK_LIBRARIES"):
            visit(dep)

    for target in PINOCCHIO_TARGETS:
        visit(target)
    cfg.cxx_standard = _cxx_standard(package_dirs, features)

    # Header-only dependencies the wheel does not ship.
    search = [*cfg.include_dirs, prefix / "include" / "eigen3", Path("/usr/include/eigen3"),
              Path("/usr/local/include/eigen3"), *_SYSTEM_INCLUDE_DIRS]
    missing = []
    for dep, header in _EXTERNAL_HEADERS.items():
        if not any(e == dep or e.startswith(dep + "::") for e in external):
            continue
        where = _find_header(header, search)
        if where is None:
            missing.append(header)
        elif where not in cfg.include_dirs and where not in _SYSTEM_INCLUDE_DIRS:
            cfg.include_dirs.append(where)
    if missing:
        raise HarnessError(f"headers not found: {', '.join(missing)}; run `{APT_HINT}`")
    if _find_header("boost/version.hpp", [*cfg.include_dirs, *_SYSTEM_INCLUDE_DIRS]) is None:
        raise HarnessError("Boost headers not found: `pip install cmeel-boost` in the venv")
    return cfg


# --------------------------------------------------------------------------------------------
# Generated code
# --------------------------------------------------------------------------------------------


def load_generated(folder: str | os.PathLike[str]) -> GeneratedCode:
    """Read ``DIR/NAME/manifest.json`` (``derive.manifest.Manifest``) and check the C files."""
    from armdyn.derive.errors import GeneratedCodeError
    from armdyn.derive.manifest import Manifest

    folder = Path(folder).resolve()
    try:
        manifest = Manifest.read(folder)
    except GeneratedCodeError as exc:
        raise HarnessError(f"{exc} (expected a generated folder DIR/NAME)") from exc
    function = str(manifest.c_api.get("regressor", ""))
    nv, n_params = manifest.nv, manifest.n_params
    if function != f"{manifest.name}_regressor" or nv < 1 or n_params < 1:
        raise HarnessError(f"{folder / 'manifest.json'}: bad c_api.regressor={function!r} "
                           f"nv={nv} n_params={n_params}")
    source, header = folder / manifest.c_files["source"], folder / manifest.c_files["header"]
    for path in (source, header):
        if not path.is_file():
            raise HarnessError(f"{path} not found (manifest name is {manifest.name!r})")
    entry_points = tuple(k for k in ENTRY_POINTS
                         if manifest.c_api.get(k) == f"{manifest.name}_{k}")
    return GeneratedCode(folder, manifest.name, nv, n_params, function, source, header,
                         entry_points)


def shipped_library(gen: GeneratedCode, library_flags: Sequence[str] = ()) -> Path:
    """The shared library ``load()`` opens for ``gen`` (compiled into the cache if needed).

    ``library_flags`` are appended to the loader's ``CFLAGS`` (the last ``-O`` wins), through
    the same ``compile_library`` code path.
    """
    from armdyn.derive.errors import ArmdynError
    from armdyn.derive.loader import compile_library

    try:
        return compile_library(gen.folder, tuple(library_flags))
    except ArmdynError as exc:
        raise HarnessError(f"compiling the library of {gen.folder}: {exc}") from exc


def library_cflags(library_flags: Sequence[str] = (),
                   folder: str | os.PathLike[str] | None = None) -> list[str]:
    """The compiler flags of the library: the loader's ``CFLAGS``, the optimization level
    the folder's manifest records (very large files: ``-O1``) and ``library_flags``."""
    from armdyn.derive.loader import CFLAGS, compile_flags
    from armdyn.derive.manifest import Manifest

    if folder is None:
        return [*CFLAGS, *library_flags]
    flags, part_flags = compile_flags(Manifest.read(folder), tuple(library_flags))
    parts = sorted(part_flags)
    return [*flags, *([f"(parts {parts[0]}-{parts[-1]}: {' '.join(part_flags[parts[0]])})"]
                      if parts else [])]


# --------------------------------------------------------------------------------------------
# Building
# --------------------------------------------------------------------------------------------


def default_build_dir() -> Path:
    """Binary cache: ``$ARMDYN_BENCH_DIR`` or ``<tmp>/armdyn-bench``."""
    return Path(os.environ.get("ARMDYN_BENCH_DIR") or Path(tempfile.gettempdir()) / "armdyn-bench")


def _require_tool(name: str, hint: str) -> str:
    """Return the path of an executable or raise a one-line error with an install hint."""
    path = shutil.which(name)
    if path is None:
        raise HarnessError(f"{name} not found: {hint}")
    return path


def _compiler_id(compiler: str) -> str:
    """First line of ``compiler --version`` (part of the cache key)."""
    proc = subprocess.run([compiler, "--version"], capture_output=True, text=True, check=False)
    return proc.stdout.splitlines()[0] if proc.stdout else compiler


def _compile(cmd: list[str], output: Path, what: str) -> None:
    """Run one compiler command writing ``output`` atomically; log and summarise any failure."""
    tmp = output.with_name(f"{output.name}.tmp{os.getpid()}")
    full = [tmp if part == str(output) else part for part in cmd]
    proc = subprocess.run([str(p) for p in full], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        log = output.with_suffix(".log")
        log.write_text(shlex.join(str(p) for p in full) + "\n\n" + proc.stdout + proc.stderr)
        errors = [ln for ln in proc.stderr.splitlines()
                  if ("error" in ln.lower() or "undefined reference" in ln)
                  and not ln.startswith("collect2")]
        first = errors[0].strip() if errors else (proc.stderr.strip().splitlines() or ["?"])[-1]
        raise HarnessError(f"building {what} failed: {first} (full log: {log})")
    os.replace(tmp, output)


def _cached_build(
    build_dir: Path, stem: str, key_parts: Sequence[object], build: Any, rebuild: bool
) -> Path:
    """Return ``build_dir/stem-<hash>``, calling ``build(path)`` if it is not cached yet."""
    digest = hashlib.sha256(json.dumps([str(p) for p in key_parts]).encode()).hexdigest()[:16]
    output = build_dir / f"{stem}-{digest}"
    if rebuild or not output.is_file():
        build_dir.mkdir(parents=True, exist_ok=True)
        build(output)
    return output


def build_pinocchio_bench(
    opt_flags: Sequence[str], build_dir: Path, cfg: CxxConfig | None = None, rebuild: bool = False,
    source: Path = PINOCCHIO_SOURCE,
) -> Path:
    """Compile a Pinocchio driver (``pinocchio_regressor.cpp``; cached); return the binary."""
    cxx = _require_tool(os.environ.get("CXX", "g++"), "apt-get install g++")
    cfg = cfg or pinocchio_cxx_config()
    flags = [*opt_flags, *cfg.flags()]
    link = cfg.link_flags()

    def build(output: Path) -> None:
        _compile([cxx, *flags, str(source), "-o", str(output), *link], output, source.name)

    key = [_compiler_id(cxx), *flags, *link, source.read_text()]
    return _cached_build(build_dir, source.stem, key, build, rebuild)


def build_library_bench(opt_flags: Sequence[str], build_dir: Path, rebuild: bool = False) -> Path:
    """Compile ``library_bench.c``, the driver of any armdyn library (cached); return it."""
    cc = _require_tool(os.environ.get("CC", "gcc"), "apt-get install gcc")

    def build(output: Path) -> None:
        _compile([cc, *opt_flags, str(LIBRARY_DRIVER), "-ldl", "-o", str(output)], output,
                 LIBRARY_DRIVER.name)

    key = [_compiler_id(cc), *opt_flags, LIBRARY_DRIVER.read_text(),
           (BENCH_DIR / "bench_blocks.h").read_text()]  # the driver's shared header too
    return _cached_build(build_dir, "library_bench", key, build, rebuild)


# --------------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------------


def _run_json(cmd: Sequence[str | os.PathLike[str]], what: str) -> dict[str, Any]:
    """Run a benchmark binary and parse the JSON object on the last line of its stdout."""
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
        raise HarnessError(f"{what} failed: {last}")
    lines = proc.stdout.strip().splitlines()
    try:
        return json.loads(lines[-1])
    except (IndexError, ValueError) as exc:
        raise HarnessError(f"{what} printed no JSON line: {proc.stdout[-200:]!r}") from exc


def parse_callgrind_total(path: str | os.PathLike[str]) -> int:
    """Return the total of the first event (Ir, instructions) from a callgrind output file."""
    summary = totals = None
    for line in Path(path).read_text(errors="replace").splitlines():
        if line.startswith("summary:"):
            summary = int(line.split()[1])
        elif line.startswith("totals:"):
            totals = int(line.split()[1])
    if summary is None and totals is None:
        raise HarnessError(f"no summary:/totals: line in callgrind output {path}")
    return summary if summary is not None else totals  # type: ignore[return-value]


def _callgrind_count(cmd: Sequence[str | os.PathLike[str]], out_file: Path) -> int:
    """Run ``cmd`` under callgrind and return its total instruction count."""
    valgrind = _require_tool("valgrind", "apt-get install valgrind")
    full = [valgrind, "--tool=callgrind", f"--callgrind-out-file={out_file}", *map(str, cmd)]
    proc = subprocess.run(full, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
        raise HarnessError(f"callgrind run {shlex.join(full[3:])} failed: {last}")
    return parse_callgrind_total(out_file)


def instructions_per_call(
    commands: dict[str, list[str]], calls: tuple[int, int] = CALLGRIND_CALLS,
    workdir: Path | None = None,
) -> dict[str, dict[str, Any]]:
    """Instructions per call of each fixed-mode command, from two callgrind runs each.

    ``commands`` maps a label to an argv whose last element is the placeholder ``"{N}"``. The
    runs are independent of timing and of each other, so they run in parallel.
    """
    n1, n2 = calls
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        jobs = {(label, n): [str(n) if a == "{N}" else a for a in argv]
                for label, argv in commands.items() for n in (n1, n2)}
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            futures = {
                job: pool.submit(_callgrind_count, argv, Path(tmp) / f"cg.{i}.out")
                for i, (job, argv) in enumerate(jobs.items())
            }
            counts = {job: f.result() for job, f in futures.items()}
    return {
        label: {
            "instructions_per_call": (counts[label, n2] - counts[label, n1]) / (n2 - n1),
            "total_instructions": {str(n1): counts[label, n1], str(n2): counts[label, n2]},
        }
        for label in commands
    }


def _best_run(runs: list[dict[str, Any]], key: str) -> dict[str, Any]:
    """The timing statistics of ``key`` from the run with the lowest median."""
    best = min((r[key] for r in runs), key=lambda stats: stats["ns_per_call"])
    return {**best, "run_medians": [r[key]["ns_per_call"] for r in runs]}


def _split(flags: str | Sequence[str]) -> list[str]:
    return shlex.split(flags) if isinstance(flags, str) else list(flags)


def run(
    urdf: str | os.PathLike[str],
    generated_dir: str | os.PathLike[str] | None = None,
    callgrind: bool = True,
    *,
    opt: str | Sequence[str] = DEFAULT_OPT,
    functions: Sequence[str] = ("regressor",),
    library_flags: str | Sequence[str] = (),
    pinocchio: bool = True,
    blocks: int = 21,
    block_ms: float = 20.0,
    repeat: int = 1,
    seed: int = 42,
    build_dir: str | os.PathLike[str] | None = None,
    rebuild: bool = False,
) -> dict[str, Any]:
    """Build and run the benchmarks; return per-function results and ratios.

    Args:
        urdf: robot description, loaded by ``pinocchio::urdf::buildModel``.
        generated_dir: an armdyn-generated folder ``DIR/NAME``; ``None`` benchmarks Pinocchio only.
        callgrind: also count instructions per call with callgrind.
        opt: optimisation flags of the drivers and of the Pinocchio benchmark (``-DNDEBUG`` is
            always added); the armdyn library is built by the loader, see ``library_flags``.
        functions: armdyn entry points to time (of :data:`ENTRY_POINTS`; those the folder
            lacks are skipped), in alternating blocks of one run.
        library_flags: flags appended to the loader's ``CFLAGS`` (e.g. ``-O3``); empty: the
            library exactly as ``load()`` builds it.
        pinocchio: also time Pinocchio (``computeJointTorqueRegressor`` and ``rnea``; ``crba``
            and ``computeCoriolisMatrix`` too when ``mass_matrix`` or ``coriolis`` is timed).
        blocks, block_ms: timing blocks per function and the target duration of one block.
        repeat: run each timing binary this many times, alternating Pinocchio and armdyn, and
            keep for each function the run with the lowest median (machine noise only slows).
        seed: seed of the random inputs.
        build_dir: driver binary cache (default :func:`default_build_dir`).
        rebuild: rebuild the drivers even if cached.

    Returns:
        ``{"functions": {label: {...}}, "ratios": {entry point: {...}}, "flags": the drivers'
        flags, "library": path, "library_flags": the library's compiler flags, "warnings":
        [...], "timing_runs": all raw JSON, ...}``. Labels: ``pinocchio_regressor``,
        ``pinocchio_rnea`` (``pinocchio_crba``, ``pinocchio_coriolis``) and ``armdyn_KEY`` for
        each timed entry point KEY; each entry has ``name``, ``shape``, ``ns_per_call``
        (median), ``ns_per_call_min``, ``ns_per_call_max``, ``calls_per_block``,
        ``run_medians`` (one per repeat) and, with callgrind, ``instructions_per_call``.
        ``ratios[KEY]`` holds armdyn / Pinocchio (:data:`PINOCCHIO_PEERS`) for ``ns_per_call``
        and ``instructions_per_call``.
    """
    if repeat < 1 or blocks < 1 or block_ms <= 0:
        raise HarnessError("repeat and blocks must be >= 1 and block_ms > 0")
    unknown = [f for f in functions if f not in ENTRY_POINTS]
    if unknown:
        raise HarnessError(f"unknown entry point {unknown[0]!r}: choose from "
                           f"{', '.join(ENTRY_POINTS)}")
    if not pinocchio and generated_dir is None:
        raise HarnessError("nothing to time: pass a generated folder or keep Pinocchio")
    urdf_path = Path(urdf).resolve()
    if not urdf_path.is_file():
        raise HarnessError(f"URDF not found: {urdf}")
    flags = [*_split(opt), "-DNDEBUG"]
    lib_extra = _split(library_flags)
    bdir = Path(build_dir) if build_dir is not None else default_build_dir()
    if callgrind:
        _require_tool("valgrind", "apt-get install valgrind")

    gen = load_generated(generated_dir) if generated_dir is not None else None
    timed = [f for f in ENTRY_POINTS if f in functions and gen and f in gen.entry_points]
    pin_bins: dict[str, Path] = {}
    if pinocchio:
        cfg = pinocchio_cxx_config()
        pin_bins["rnea"] = build_pinocchio_bench(flags, bdir, cfg, rebuild=rebuild)
        if {"mass_matrix", "coriolis"} & set(functions):
            pin_bins["mc"] = build_pinocchio_bench(flags, bdir, cfg, rebuild=rebuild,
                                                   source=PINOCCHIO_MC_SOURCE)
    library = shipped_library(gen, lib_extra) if gen is not None else None
    arm_cmd: list[str] = []
    if gen is not None and library is not None:
        arm_cmd = [str(build_library_bench(flags, bdir, rebuild=rebuild)), str(library),
                   gen.name, str(gen.nv), str(gen.n_params), ",".join(timed)]

    timing = ["--blocks", str(blocks), "--block-ms", str(block_ms), "--seed", str(seed)]
    runs: dict[str, list[dict[str, Any]]] = {"pinocchio": [], "pinocchio_mc": [], "armdyn": []}
    for _ in range(repeat):
        if "rnea" in pin_bins:
            runs["pinocchio"].append(_run_json([pin_bins["rnea"], urdf_path, *timing],
                                               "Pinocchio benchmark"))
        if "mc" in pin_bins:
            runs["pinocchio_mc"].append(_run_json([pin_bins["mc"], urdf_path, *timing],
                                                  "Pinocchio crba/Coriolis benchmark"))
        if arm_cmd and gen is not None:
            runs["armdyn"].append(_run_json([*arm_cmd, *timing], f"{gen.name} library"))
    pin = runs["pinocchio"][0] if runs["pinocchio"] else None

    functions_out: dict[str, dict[str, Any]] = {}
    fixed: dict[str, list[str]] = {}
    seed_arg = ["--seed", str(seed)]
    if pin is not None:
        nv = pin["nv"]
        functions_out["pinocchio_regressor"] = {
            "name": "pinocchio computeJointTorqueRegressor", "shape": pin["regressor_shape"],
            **_best_run(runs["pinocchio"], "regressor")}
        functions_out["pinocchio_rnea"] = {"name": "pinocchio rnea", "shape": [nv],
                                           **_best_run(runs["pinocchio"], "rnea")}
        for fn in ("regressor", "rnea"):
            fixed[f"pinocchio_{fn}"] = [str(pin_bins["rnea"]), str(urdf_path), *seed_arg,
                                        "--fixed", fn, "{N}"]
        if runs["pinocchio_mc"]:
            for label, key, name in (("pinocchio_crba", "mass_matrix", "pinocchio crba"),
                                     ("pinocchio_coriolis", "coriolis",
                                      "pinocchio computeCoriolisMatrix")):
                functions_out[label] = {"name": name, "shape": [nv, nv],
                                        **_best_run(runs["pinocchio_mc"], key)}
                fixed[label] = [str(pin_bins["mc"]), str(urdf_path), *seed_arg, "--fixed", key,
                                "{N}"]
    if gen is not None and runs["armdyn"]:
        shapes = {"regressor": [gen.nv, gen.n_params], "mass_matrix": [gen.nv, gen.nv],
                  "coriolis": [gen.nv, gen.nv], "gravity": [gen.nv], "torque": [gen.nv]}
        for fn in timed:
            functions_out[f"armdyn_{fn}"] = {"name": f"armdyn {gen.name}_{fn}",
                                             "shape": shapes[fn],
                                             **_best_run(runs["armdyn"], fn)}
            fixed[f"armdyn_{fn}"] = [*arm_cmd, *seed_arg, "--fixed", fn, "{N}"]

    callgrind_raw = None
    if callgrind:
        callgrind_raw = instructions_per_call(fixed)
        for label, counts in callgrind_raw.items():
            functions_out[label]["instructions_per_call"] = counts["instructions_per_call"]

    warnings = []
    if pin is not None and gen is not None and gen.nv != pin["nv"]:
        warnings.append(f"armdyn nv={gen.nv} but Pinocchio's model has nv={pin['nv']}: "
                        "the two are not for the same set of joints")

    ratios: dict[str, dict[str, float]] = {}
    for fn, peer in PINOCCHIO_PEERS.items():
        a, p = functions_out.get(f"armdyn_{fn}"), functions_out.get(peer)
        if a is None or p is None:
            continue
        ratios[fn] = {key: a[key] / p[key] for key in ("ns_per_call", "instructions_per_call")
                      if key in a and key in p}

    return {
        "urdf": str(urdf_path),
        "generated": str(gen.folder) if gen else None,
        "flags": flags,
        "library": str(library) if library else None,
        "library_flags": library_cflags(lib_extra, gen.folder if gen else None),
        "blocks": blocks,
        "block_ms": block_ms,
        "repeat": repeat,
        "callgrind_calls": list(CALLGRIND_CALLS) if callgrind else None,
        "functions": functions_out,
        "ratios": ratios,
        "warnings": warnings,
        "pinocchio": pin,
        "timing_runs": runs,
        "callgrind": callgrind_raw,
    }


# --------------------------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------------------------


def format_table(result: dict[str, Any]) -> str:
    """Render a :func:`run` result as a plain-text table."""
    pin = result["pinocchio"]
    lines = [f"URDF    {result['urdf']}"
             + (f"  (Pinocchio {pin['pinocchio_version']}, model {pin['model']!r}, "
                f"nq={pin['nq']}, nv={pin['nv']})" if pin else "")]
    if result["library"]:
        lines.append(f"library {result['library']}  ({' '.join(result['library_flags'])})")
    lines.append(f"drivers {' '.join(result['flags'])};  time: median of {result['blocks']} "
                 f"blocks of ~{result['block_ms']:g} ms"
                 + (f", best of {result['repeat']} runs" if result["repeat"] > 1 else ""))
    if result["callgrind_calls"]:
        n1, n2 = result["callgrind_calls"]
        lines.append(f"instr   callgrind Ir, (count({n2}) - count({n1})) / {n2 - n1}")
    lines.append("")
    header = f"{'function':<44}{'shape':>8}{'ns/call':>11}  {'[min .. max]':<20}{'instr/call':>12}"
    lines += [header, "-" * len(header)]
    for entry in result["functions"].values():
        shape = "x".join(str(s) for s in entry["shape"])
        span = f"[{entry['ns_per_call_min']:.1f} .. {entry['ns_per_call_max']:.1f}]"
        instr = entry.get("instructions_per_call")
        instr_s = f"{instr:12.1f}" if instr is not None else f"{'-':>12}"
        lines.append(f"{entry['name']:<44}{shape:>8}{entry['ns_per_call']:11.1f}  {span:<20}"
                     f"{instr_s}")
    for fn, ratio in result["ratios"].items():
        instr_r = ratio.get("instructions_per_call")
        instr_s = f"{instr_r:11.3f}x" if instr_r is not None else f"{'-':>12}"
        label = f"ratio armdyn {fn} / {PINOCCHIO_PEERS[fn]}"
        lines.append(f"{label:<52}{ratio['ns_per_call']:10.3f}x  {'':<20}{instr_s}")
    lines += [f"warning: {w}" for w in result["warnings"]]
    return "\n".join(lines)


def _join_opt_values(argv: list[str]) -> list[str]:
    """Turn ``--opt -O3`` into ``--opt=-O3`` (argparse would read ``-O3`` as an option)."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] in ("--opt", "--library-flags") and i + 1 < len(argv):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; returns the process exit status."""
    parser = argparse.ArgumentParser(
        description="Time Pinocchio's computeJointTorqueRegressor and rnea (crba, "
        "computeCoriolisMatrix) against the library armdyn's load() opens (optionally "
        "counting instructions with callgrind)."
    )
    parser.add_argument("--urdf", required=True, help="robot URDF")
    parser.add_argument("--generated", metavar="DIR/NAME",
                        help="generated folder with NAME.c, NAME.h, manifest.json")
    parser.add_argument("--callgrind", action="store_true",
                        help="also count instructions per call with valgrind --tool=callgrind")
    parser.add_argument("--opt", default=DEFAULT_OPT,
                        help="optimisation flags of the drivers and the Pinocchio benchmark "
                        f"(default {DEFAULT_OPT})")
    parser.add_argument("--functions", default="regressor",
                        help=f"armdyn entry points to time, comma-separated: "
                        f"{','.join(ENTRY_POINTS)} (default regressor)")
    parser.add_argument("--library-flags", default="",
                        help="flags appended to the loader's CFLAGS, e.g. -O3 (default: none, "
                        "the library as load() builds it)")
    parser.add_argument("--blocks", type=int, default=21, help="timing blocks (default 21)")
    parser.add_argument("--block-ms", type=float, default=20.0,
                        help="target duration of one block in ms (default 20)")
    parser.add_argument("--repeat", type=int, default=1,
                        help="timing runs per binary, alternating; keeps the best median")
    parser.add_argument("--seed", type=int, default=42, help="seed of the random inputs")
    parser.add_argument("--build-dir", help=f"binary cache (default {default_build_dir()})")
    parser.add_argument("--rebuild", action="store_true", help="ignore cached binaries")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args(_join_opt_values(list(sys.argv[1:] if argv is None else argv)))
    try:
        result = run(args.urdf, args.generated, args.callgrind, opt=args.opt,
                     functions=args.functions.split(","), library_flags=args.library_flags,
                     blocks=args.blocks, block_ms=args.block_ms, repeat=args.repeat,
                     seed=args.seed,
                     build_dir=args.build_dir, rebuild=args.rebuild)
    except HarnessError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(result, indent=2) if args.json else format_table(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
