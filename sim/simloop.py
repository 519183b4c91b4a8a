"""The closed loop in C (sim/csrc/simloop.c), called once per run through ctypes.

The loop calls the generated dynamics through function pointers taken from the model's
loaded library (``NAME_regressor``, ``NAME_regressor_transpose``, ``NAME_mass_matrix``,
``NAME_torque``, ``NAME_forward_dynamics`` as listed in the manifest's ``c_api``), so one
compiled loop serves every generated model. The loop library
(simloop.c + fuzzy.c) is compiled with gcc -O2 once and cached under
``derive.cache.cache_dir()``, keyed by the hash of its sources and flags.
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import numpy as np

from ..derive.cache import compile_cached
from ..derive.errors import CompilerError, GeneratedCodeError, OptionError
from .config import INTEGRATORS, Result, RunConfig, finalize
from .fuzzy import AXES_MODES, CFuzzy, c_struct
from .law_names import CONTROLLERS, GAINS

CSRC = Path(__file__).resolve().parent / "csrc"
SOURCES = ("simloop.c", "fuzzy.c")
HEADERS = ("simloop.h", "fuzzy.h")
FLAGS = ("-std=c99", "-O3", "-fPIC", "-shared")

_D = ctypes.c_double
_DP = ctypes.POINTER(ctypes.c_double)


class CSim(ctypes.Structure):
    """ctypes mirror of ``armdyn_sim`` (sim/csrc/simloop.h)."""

    _fields_ = [
        ("n", ctypes.c_int),
        ("p", ctypes.c_int),
        ("regressor", ctypes.c_void_p),
        ("mass_matrix", ctypes.c_void_p),
        ("torque", ctypes.c_void_p),
        ("forward_dynamics", ctypes.c_void_p),
        ("regressor_transpose", ctypes.c_void_p),
        ("theta_true", _DP),
        ("theta0", _DP),
        ("dt", _D),
        ("substeps", ctypes.c_int),
        ("n_steps", ctypes.c_long),
        ("traj_c", _DP),
        ("traj_A", _DP),
        ("traj_w", _DP),
        ("traj_phi", _DP),
        ("q0", _DP),
        ("dq0", _DP),
        ("controller", ctypes.c_int),
        ("Kd", _DP),
        ("Lam", _DP),
        ("rho0", _D),
        ("eps0", _D),
        ("eps_k", _D),
        ("eps_min", _D),
        ("gain", ctypes.c_int),
        ("L", _D),
        ("fuzzy", CFuzzy),
        ("axes", ctypes.c_int),
        ("e_max", _D),
        ("de_max", _D),
        ("f_lam", _D),
        ("L_min", _D),
        ("L_max", _D),
        ("tau_max", _DP),
        ("noise", _DP),
        ("q_limit", _D),
        ("dq_limit", _D),
        ("gamma", _DP),
        ("integrator", ctypes.c_int),
        ("layer_room", _D),
        ("kd_mass", _D),
    ]


class CLog(ctypes.Structure):
    """ctypes mirror of ``armdyn_sim_log``."""

    _fields_ = [
        ("q", _DP),
        ("dq", _DP),
        ("tau", _DP),
        ("L", _DP),
        ("rho_hat", _DP),
        ("eps", _DP),
        ("theta_hat", _DP),
        ("qd", _DP),
        ("dqd", _DP),
    ]


def library_path() -> Path:
    """Compiles the loop library if not cached; returns the path of the .so."""
    return compile_cached(
        [CSRC / s for s in SOURCES],
        [CSRC / h for h in HEADERS],
        CSRC,
        "libarmdyn_simloop.so",
        FLAGS,
        CSRC,
        "the simulation loop does not compile",
    )


@functools.lru_cache(maxsize=1)
def library() -> ctypes.CDLL:
    """The loaded loop library, with argtypes set and struct layouts checked."""
    lib = ctypes.CDLL(str(library_path()))
    lib.armdyn_sim_sizeof.restype = ctypes.c_size_t
    lib.armdyn_sim_log_sizeof.restype = ctypes.c_size_t
    lib.armdyn_sim_run.restype = ctypes.c_int
    lib.armdyn_sim_run.argtypes = [
        ctypes.POINTER(CSim),
        ctypes.POINTER(CLog),
        ctypes.POINTER(ctypes.c_long),
    ]
    if lib.armdyn_sim_sizeof() != ctypes.sizeof(
        CSim
    ) or lib.armdyn_sim_log_sizeof() != ctypes.sizeof(CLog):
        raise CompilerError(CSRC, "struct layout of armdyn_sim differs from sim.simloop.CSim")
    return lib


OPTIONAL_ENTRY_POINTS = ("regressor_transpose",)
"""Entry points the loop works without (a folder derived before they existed): without
``NAME_regressor_transpose`` the adaptive laws form Y and multiply."""


def _fn_pointer(cfg: RunConfig, key: str) -> int | None:
    """Address of entry point ``key`` in the model's library; None for an optional one the
    folder lacks.

    Raises:
        GeneratedCodeError: the folder lacks a required one (derived by an older armdyn).
    """
    manifest = cfg.model.manifest
    symbol = manifest.c_api.get(key)
    if symbol is None:
        if key not in OPTIONAL_ENTRY_POINTS:
            raise GeneratedCodeError(
                cfg.model.folder,
                f"has no NAME_{key}, which the "
                f"simulator needs; re-derive with `{manifest.command}`",
            )
        return None
    return ctypes.cast(getattr(cfg.model.library, symbol), ctypes.c_void_p).value


def _arr(x: np.ndarray | None) -> np.ndarray | None:
    return None if x is None else np.ascontiguousarray(x, dtype=np.float64)


def _check_sizes(cfg: RunConfig, n: int, p: int) -> None:
    """Raises OptionError unless every array handed to C has the size C reads from it."""
    sizes: dict[str, tuple[object, int]] = {
        "theta_true": (cfg.theta_true, p),
        "theta0": (cfg.theta0, p),
        "traj.c": (cfg.traj.c, n),
        "traj.A": (cfg.traj.A, n),
        "traj.w": (cfg.traj.w, n),
        "traj.phi": (cfg.traj.phi, n),
    }
    sizes.update(
        {
            k: (getattr(cfg, k), n)
            for k in ("q0", "dq0", "Lam", "tau_max")
            if getattr(cfg, k) is not None and np.ndim(getattr(cfg, k)) != 0
        }
    )
    if cfg.Kd is not None and np.ndim(cfg.Kd) != 0:
        sizes["Kd"] = (cfg.Kd, n * n if np.ndim(cfg.Kd) == 2 else n)
    if cfg.controller == "slotine-li" and np.ndim(cfg.gamma) != 0:
        sizes["gamma"] = (cfg.gamma, p)
    for name, (value, want) in sizes.items():
        size = np.asarray(value).size
        if size != want:
            raise OptionError(
                f"{cfg.label}: size of {name}",
                size,
                f"must be {want} (the model has n = {n} joints and p = {p} parameters)",
            )


def run_c(cfg: RunConfig, without: tuple[str, ...] = ()) -> Result:
    """Simulates one run in C.

    Args:
        cfg: the run.
        without: entry points of :data:`OPTIONAL_ENTRY_POINTS` not to use (the loop's path
            for older folders, to compare against: tests and benchmarks/bench_sim.py).

    Returns:
        The logs (same fields and meaning as :func:`sim.reference.run_reference`).

    Raises:
        OptionError: the controller, gain or axes mode is unknown, an array has the wrong
            size (theta_true, theta0 and gamma: model.n_params; q0, dq0, Lam, tau_max
            and the trajectory's: model.nv; Kd: nv or nv²), a gamma is negative or not
            finite, or C rejected the arguments.
        GeneratedCodeError: the folder lacks an entry point the loop needs (re-derive it).
    """
    if cfg.controller not in CONTROLLERS:
        raise OptionError("controller", cfg.controller, f"use one of {CONTROLLERS}")
    if not set(without) <= set(OPTIONAL_ENTRY_POINTS):
        raise OptionError("without", without, f"use entry points of {OPTIONAL_ENTRY_POINTS}")
    if cfg.gain not in GAINS:
        raise OptionError("gain", cfg.gain, f"use one of {GAINS}")
    if cfg.integrator not in INTEGRATORS:
        raise OptionError("integrator", cfg.integrator, f"use one of {INTEGRATORS}")
    n, p, N = cfg.n, cfg.model.n_params, cfg.n_steps
    _check_sizes(cfg, n, p)
    slotine = cfg.controller == "slotine-li"
    gamma = None
    if slotine:
        gamma = np.ascontiguousarray(np.broadcast_to(np.asarray(cfg.gamma, float), (p,)))
        if not np.all(np.isfinite(gamma) & (gamma >= 0.0)):
            raise OptionError(f"{cfg.label}: gamma", cfg.gamma, "must be finite and >= 0")
    keep = {  # numpy arrays that must outlive the call
        "theta_true": _arr(cfg.theta_true),
        "theta0": _arr(cfg.theta0),
        "traj_c": _arr(cfg.traj.c),
        "traj_A": _arr(cfg.traj.A),
        "traj_w": _arr(cfg.traj.w),
        "traj_phi": _arr(cfg.traj.phi),
        "q0": cfg.vec("q0"),
        "dq0": cfg.vec("dq0"),
        "Kd": cfg.kd_matrix(),
        "Lam": cfg.vec("Lam"),
        "tau_max": None if cfg.tau_max is None else cfg.vec("tau_max"),
        "noise": _arr(cfg.noise()),
        "gamma": gamma,
    }
    s = CSim()
    s.n, s.p = n, p
    s.regressor = _fn_pointer(cfg, "regressor")
    s.mass_matrix = _fn_pointer(cfg, "mass_matrix")
    s.torque = _fn_pointer(cfg, "torque")
    s.forward_dynamics = _fn_pointer(cfg, "forward_dynamics")
    s.regressor_transpose = (
        None if "regressor_transpose" in without else _fn_pointer(cfg, "regressor_transpose")
    )  # None: Y path
    for name, arr in keep.items():
        setattr(s, name, None if arr is None else arr.ctypes.data_as(_DP))
    s.dt, s.substeps, s.n_steps = cfg.dt, cfg.substeps, N
    s.integrator = INTEGRATORS.index(cfg.integrator)  # the order of ARMDYN_INT_*
    s.controller = CONTROLLERS.index(cfg.controller)  # the order of ARMDYN_CTRL_*
    s.rho0, s.eps0, s.eps_k, s.eps_min = cfg.rho0, cfg.eps0, cfg.eps_k, cfg.eps_min
    s.layer_room = cfg.layer_room
    s.kd_mass = cfg.kd_mass
    s.gain, s.L = GAINS.index(cfg.gain), cfg.L
    f = cfg.fuzzy
    s.fuzzy = c_struct()
    s.axes = AXES_MODES.index(f.axes)
    s.e_max, s.de_max, s.f_lam, s.L_min, s.L_max = f.e_max, f.de_max, f.lam, f.L_min, f.L_max
    s.q_limit, s.dq_limit = cfg.q_limit, cfg.dq_limit
    out: dict[str, np.ndarray] = {k: np.zeros((N + 1, n)) for k in ("q", "dq", "tau", "qd", "dqd")}
    out.update({k: np.zeros(N + 1) for k in ("L", "rho_hat", "eps")})
    theta_hat = np.zeros((N + 1, p)) if slotine else None
    ptr = {k: v.ctypes.data_as(_DP) for k, v in out.items()}
    log = CLog(
        *(ptr[k] for k in ("q", "dq", "tau", "L", "rho_hat", "eps")),
        None if theta_hat is None else theta_hat.ctypes.data_as(_DP),
        ptr["qd"],
        ptr["dqd"],
    )
    done = ctypes.c_long(0)
    status = library().armdyn_sim_run(ctypes.byref(s), ctypes.byref(log), ctypes.byref(done))
    if status == 4:
        raise OptionError(
            cfg.label,
            "run configuration",
            "the C loop rejected its arguments (n > 64, substeps < 1, dt <= 0 or a bad rule table)",
        )
    m = done.value
    return finalize(
        cfg,
        out["q"][:m],
        out["dq"][:m],
        out["tau"][:m],
        out["L"][:m],
        out["rho_hat"][:m],
        out["eps"][:m],
        status,
        None if theta_hat is None else theta_hat[:m],
        out["qd"][:m],
        out["dqd"][:m],
    )
