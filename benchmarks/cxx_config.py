"""Compiler and linker settings for C++ that uses Pinocchio, read from the ``pin`` wheel.

The wheel ships CMake package files (``cmeel.prefix/lib/cmake/*``); :func:`pinocchio_cxx_config`
collects the compile definitions, include directories, options, libraries and C++ standard of
:data:`PINOCCHIO_TARGETS` from them, transitively, as CMake would, without running CMake.
"""

from __future__ import annotations

import importlib.util
import os
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import HarnessError

#: CMake targets whose usage requirements the Pinocchio driver is compiled with.
PINOCCHIO_TARGETS = ("pinocchio::pinocchio_default", "pinocchio::pinocchio_parsers")
APT_HINT = "apt-get install libeigen3-dev liburdfdom-headers-dev"

# Headers that Pinocchio's CMake package gets from packages the wheel does not ship.
_EXTERNAL_HEADERS = {"Eigen3::Eigen": "Eigen/Core", "urdfdom": "urdf_model/model.h"}
_SYSTEM_INCLUDE_DIRS = (Path("/usr/include"), Path("/usr/local/include"))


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
                "Pinocchio is not importable: run with the venv's python (.venv/bin/python)"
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
        {
            f.parent
            for pattern in ("lib*/cmake/*/*Targets*.cmake", "share/*/cmake/*Targets*.cmake")
            for f in prefix.glob(pattern)
        }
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
    found = [int(f[len("cxx_std_") :]) for f in features if re.fullmatch(r"cxx_std_\d+", f)]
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
    search = [
        *cfg.include_dirs,
        prefix / "include" / "eigen3",
        Path("/usr/include/eigen3"),
        Path("/usr/local/include/eigen3"),
        *_SYSTEM_INCLUDE_DIRS,
    ]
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


def version_header(cfg: CxxConfig) -> Path:
    """Pinocchio's ``config.hpp`` (it holds the version): hashed into the driver's cache key."""
    return cfg.prefix / "include" / "pinocchio" / "config.hpp"
