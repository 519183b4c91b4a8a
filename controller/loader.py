"""A generated controller from Python: compile its C (cached), set its parameters, step it.

``load(DIR)`` reads ``controller.json``, checks the files against it, compiles
``NAME_LAW.c`` and ``NAME_LAW_defaults.c`` with the compile cache and returns a
:class:`Controller`: the exact C step, so a Python rig, a MuJoCo loop or the simulator runs
the code that runs on the robot. :func:`compiled` does the same for C text that is not in a
folder (the simulator's controllers, generated into the cache)."""

from __future__ import annotations

import ctypes
import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..derive.cache import cache_dir, compile_cached
from ..derive.errors import GeneratedCodeError, OptionError
from ..derive.fastcall import Signature, bind
from .generate import MANIFEST
from .law_spec import CHECKS, Check, LawSpec, Structure, law_spec

FLAGS = ("-std=c99", "-O1", "-fPIC", "-shared")
"""The loader's flags (the generated models' level: -O2 gains nothing measurable)."""

_DP = ctypes.POINTER(ctypes.c_double)


class StepError(GeneratedCodeError):
    """A step returned an error status (NULL, non-finite input or output, not initialized)."""


def compiled(folder: Path, prefix: str, sources: list[str], where: Path) -> ctypes.CDLL:
    """The shared library of a controller's C files in ``folder``, compiled if not cached."""
    lib = compile_cached(
        [folder / s for s in sources],
        [folder / f"{prefix}.h"],
        folder,
        f"lib{prefix}.so",
        FLAGS,
        where,
        "the generated controller does not compile; regenerate it with armdyn controller",
    )
    return ctypes.CDLL(str(lib))


class Controller:
    """One generated controller, loaded.

    Attributes:
        folder: where it was loaded from.
        manifest: ``controller.json``, parsed.
        prefix: ``NAME_LAW``.
        n, p, n_state: joints, parameters, state entries.
        ctx: the context, ``NAME_LAW_ctx_size()`` bytes held as a float64 array (the step
            runs through armdyn's fast call path, :mod:`derive.fastcall`).
    """

    def __init__(self, lib: ctypes.CDLL, manifest: dict[str, Any], folder: Path) -> None:
        self.folder = folder
        self.manifest = manifest
        self.prefix: str = manifest["prefix"]
        self.n = int(manifest["model"]["n"])
        self.p = int(manifest["model"]["p"])
        self.fields: list[dict[str, Any]] = manifest["params"]
        self.n_state = sum(int(s["size"]) for s in manifest["state"])
        self.statuses: dict[str, int] = manifest["status"]
        self._lib = lib
        pre = self.prefix
        fields: list[tuple[str, Any]] = [
            (f["name"], ctypes.c_double * int(f["size"])) for f in self.fields
        ]
        if manifest.get("fuzzy_rules") is not None:
            fields.append(("fuzzy", (ctypes.c_int * 7) * 7))
        self._Params = type("Params", (ctypes.Structure,), {"_fields_": fields})
        for name in ("ctx_size", "params_size"):
            getattr(lib, f"{pre}_{name}").restype = ctypes.c_size_t
        if lib[f"{pre}_params_size"]() != ctypes.sizeof(self._Params):
            raise GeneratedCodeError(folder, "its params struct differs from controller.json")
        size = int(lib[f"{pre}_ctx_size"]())
        # doubles (every field of the context is 8-byte aligned and, after init, finite as
        # a double): the fast call path's input check takes it as it is
        self.ctx = np.zeros(size // 8)
        if size % 8:
            raise GeneratedCodeError(folder, f"its context is {size} bytes, not 8-byte words")
        self._init = lib[f"{pre}_init_v"]
        self._init.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.POINTER(ctypes.c_long)]
        sig = Signature(
            "step",
            ("ctx", "q", "dq", "q_d", "dq_d", "ddq_d"),
            (self.ctx.size, *([self.n] * 5)),
            ((self.n + 1,),),
        )
        self._step = bind(lib[f"{pre}_step_fast"], sig, folder)
        self._monitor = lib[f"{pre}_monitor_v"]
        self._state = lib[f"{pre}_state_v"]
        for fn in (self._monitor, self._state):
            fn.argtypes = [ctypes.c_void_p, _DP]
            fn.restype = None
        self._tau = np.zeros(self.n)
        self.values: dict[str, np.ndarray] = {}

    @property
    def spec(self) -> LawSpec:
        """The law's registry entry (:func:`controller.law_spec.law_spec`)."""
        return law_spec(
            self.manifest["law"], Structure(**self.manifest["structure"]), self.n, self.p
        )

    def symbol(self, key: str) -> int:
        """The address of ``NAME_LAW_<key>`` (e.g. ``step_v``), for a C caller."""
        address = ctypes.cast(self._lib[f"{self.prefix}_{key}"], ctypes.c_void_p).value
        assert address is not None
        return address

    def defaults(self) -> dict[str, np.ndarray]:
        """The parameters armdyn derived for this robot (the manifest's ``defaults``; none
        for the simulator's controllers, which it initializes with every value)."""
        out: dict[str, np.ndarray] = {}
        defaults = self.manifest.get("defaults") or {}
        for f in self.fields:
            if f["name"] not in defaults:
                continue
            raw = defaults[f["name"]]
            out[f["name"]] = np.array([_number(x) for x in np.ravel(raw)], float)
        return out

    def init(
        self, values: Mapping[str, object] | None = None, rules: list[list[int]] | None = None
    ) -> None:
        """Set every parameter (default: :meth:`defaults`, overridden by ``values``) and
        start the state.

        Raises:
            OptionError: an unknown field, a wrong size, or a value init refuses (the field,
                the entry and what it must be are named).
        """
        merged = self.defaults()
        sizes = {f["name"]: int(f["size"]) for f in self.fields}
        for key, value in (values or {}).items():
            if key not in sizes:
                raise OptionError(key, value, f"is not a parameter; use {sorted(sizes)}")
            arr = np.ascontiguousarray(np.asarray(value, float).ravel())
            if arr.size != sizes[key]:
                raise OptionError(key, arr.size, f"must have {sizes[key]} entries")
            merged[key] = arr
        missing = sorted(set(sizes) - set(merged))
        if missing:
            raise OptionError("parameters", missing, "have no value; give every field")
        params = self._Params()
        for f in self.fields:
            getattr(params, f["name"])[:] = merged[f["name"]].tolist()
        if self.manifest.get("fuzzy_rules") is not None:
            table = rules if rules is not None else self.manifest["fuzzy_rules"]
            for i, row in enumerate(table):
                for j, m in enumerate(row):
                    params.fuzzy[i][j] = int(m)
        bad = ctypes.c_long(-1)
        status = self._init(self.ctx.ctypes.data, ctypes.byref(params), ctypes.byref(bad))
        if status != 0:
            raise self._bad_param(int(bad.value), merged)
        self.values = merged

    def _bad_param(self, index: int, merged: Mapping[str, np.ndarray]) -> OptionError:
        for f in self.fields:
            off, size = int(f["offset"]), int(f["size"])
            if off <= index < off + size:
                check: Check = f["check"]
                entry = f"{f['name']}[{index - off}]" if size > 1 else f["name"]
                return OptionError(
                    entry, merged[f["name"]][index - off], f"must be {CHECKS[check][1]}"
                )
        return OptionError("fuzzy", "rule table", "every entry must be a set index 0..6")

    def step(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        q_d: np.ndarray,
        dq_d: np.ndarray,
        ddq_d: np.ndarray,
    ) -> tuple[np.ndarray, int]:
        """One control period: (τ (n,) N m, status: 0 ok, 1 a torque was clamped).

        Raises:
            OptionError: an input of the wrong size or not finite (named).
            StepError: a negative status (a non-finite output, not initialized).
        """
        out = self._step(self.ctx, q, dq, q_d, dq_d, ddq_d)
        tau, status = out[: self.n], int(out[self.n])
        if status < 0:
            name = next((k for k, v in self.statuses.items() if v == status), str(status))
            raise StepError(self.folder, f"step returned {name} ({status}); tau is 0")
        return tau, status

    def monitor(self) -> dict[str, float]:
        """The last step's monitor record (L, rho_hat, eps_used, w_norm)."""
        out = np.zeros(len(self.manifest["monitor"]))
        self._monitor(self.ctx.ctypes.data, out.ctypes.data_as(_DP))
        return dict(zip(self.manifest["monitor"], map(float, out), strict=True))

    def state(self) -> np.ndarray:
        """The law's state (n_state,): Spong's (rho_hat, eps), Slotine–Li's theta_hat."""
        out = np.zeros(max(self.n_state, 1))
        self._state(self.ctx.ctypes.data, out.ctypes.data_as(_DP))
        return out[: self.n_state]


def _number(x: object) -> float:
    if x == "inf":
        return float("inf")
    if x == "-inf":
        return float("-inf")
    return float(x)  # type: ignore[arg-type]


def load(folder: str | Path) -> Controller:
    """The controller generated into ``folder`` by ``armdyn controller``, compiled and
    initialized with its default parameters.

    Raises:
        GeneratedCodeError: the folder has no controller.json, or a file differs from it.
    """
    folder = Path(folder)
    try:
        manifest = json.loads((folder / MANIFEST).read_text())
    except (OSError, ValueError) as err:
        raise GeneratedCodeError(
            folder, f"has no readable {MANIFEST}; generate one with armdyn controller"
        ) from err
    listed = manifest.get("armdyn_output", {}).get("files", {})
    for name, sha in listed.items():
        try:
            got = hashlib.sha256((folder / name).read_bytes()).hexdigest()
        except OSError as err:
            raise GeneratedCodeError(folder / name, "is missing; regenerate the folder") from err
        if got != sha:
            raise GeneratedCodeError(
                folder / name, "differs from controller.json; regenerate the folder"
            )
    lib = compiled(folder, manifest["prefix"], manifest["c_files"], folder)
    ctrl = Controller(lib, manifest, folder)
    ctrl.init()
    return ctrl


def cache_root() -> Path:
    """Where the simulator's controllers are generated: ``cache_dir()/controllers``."""
    return cache_dir() / "controllers"
