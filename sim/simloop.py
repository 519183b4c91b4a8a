"""The closed loop in C (sim/csrc/simloop.c), called once per run through ctypes.

The loop takes the plant from the model's loaded library (``NAME_forward_dynamics``, as
listed in the manifest's ``c_api``) and the law from a generated controller
(:func:`controller.cached.law_controller`: the run's law on the run's model, generated and
compiled once into the cache, initialized here with the run's parameters), both through
function pointers: one compiled loop serves every model, and the step it simulates is the
step ``armdyn controller`` ships. The loop library is compiled with gcc -O3 once and cached
under ``derive.cache.cache_dir()``, keyed by the hash of its sources and flags.
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import numpy as np

from ..controller.cached import law_controller
from ..controller.loader import Controller
from ..controller.params import run_law, run_params
from ..derive.cache import compile_cached
from ..derive.errors import CompilerError, GeneratedCodeError, OptionError
from .config import INTEGRATORS, Result, RunConfig, finalize
from .law_names import CONTROLLERS, GAINS

CSRC = Path(__file__).resolve().parent / "csrc"
SOURCES = ("simloop.c",)
HEADERS = ("simloop.h",)
FLAGS = ("-std=c99", "-O3", "-fPIC", "-shared")

_D = ctypes.c_double
_DP = ctypes.POINTER(ctypes.c_double)


class CSim(ctypes.Structure):
    """ctypes mirror of ``armdyn_sim`` (sim/csrc/simloop.h)."""

    _fields_ = [
        ("n", ctypes.c_int),
        ("p", ctypes.c_int),
        ("forward_dynamics", ctypes.c_void_p),
        ("theta_true", _DP),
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
        ("law_step", ctypes.c_void_p),
        ("law_monitor", ctypes.c_void_p),
        ("law_state", ctypes.c_void_p),
        ("law_ctx", ctypes.c_void_p),
        ("law_nstate", ctypes.c_int),
        ("noise", _DP),
        ("q_limit", _D),
        ("dq_limit", _D),
        ("integrator", ctypes.c_int),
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


def _fn_pointer(cfg: RunConfig, key: str) -> int:
    """Address of entry point ``key`` in the model's library.

    Raises:
        GeneratedCodeError: the folder lacks it (derived by an older armdyn).
    """
    manifest = cfg.model.manifest
    symbol = manifest.c_api.get(key)
    if symbol is None:
        raise GeneratedCodeError(
            cfg.model.folder,
            f"has no NAME_{key}, which the simulator needs; re-derive with `{manifest.command}`",
        )
    address = ctypes.cast(getattr(cfg.model.library, symbol), ctypes.c_void_p).value
    assert address is not None
    return address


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


def _law(cfg: RunConfig) -> Controller | None:
    """The run's generated controller, initialized with the run's parameters (None for
    free motion).

    Raises:
        OptionError: a parameter the controller's init refuses (named, with the range).
    """
    if cfg.controller == "none":
        return None
    law, structure = run_law(cfg)
    ctrl = law_controller(cfg.model, law, structure)
    spec_values = run_params(ctrl.spec, cfg)
    try:
        ctrl.init(spec_values)
    except OptionError as err:
        raise OptionError(f"{cfg.label}: {err.option}", err.value, err.hint) from err
    return ctrl


def run_c(cfg: RunConfig) -> Result:
    """Simulates one run in C.

    Args:
        cfg: the run.

    Returns:
        The logs (same fields and meaning as the numpy loop of tests/reference_loop.py).

    Raises:
        OptionError: the controller, gain or integrator is unknown, an array has the wrong
            size (theta_true, theta0 and gamma: model.n_params; q0, dq0, Lam, tau_max
            and the trajectory's: model.nv; Kd: nv or nv²), a parameter is out of the
            law's range (a negative or non-finite gamma, say), or C rejected the arguments.
        GeneratedCodeError: the folder lacks NAME_forward_dynamics (re-derive it).
    """
    if cfg.controller not in CONTROLLERS:
        raise OptionError("controller", cfg.controller, f"use one of {CONTROLLERS}")
    if cfg.gain not in GAINS:
        raise OptionError("gain", cfg.gain, f"use one of {GAINS}")
    if cfg.integrator not in INTEGRATORS:
        raise OptionError("integrator", cfg.integrator, f"use one of {INTEGRATORS}")
    n, p, N = cfg.n, cfg.model.n_params, cfg.n_steps
    _check_sizes(cfg, n, p)
    ctrl = _law(cfg)
    keep = {  # numpy arrays that must outlive the call
        "theta_true": _arr(cfg.theta_true),
        "traj_c": _arr(cfg.traj.c),
        "traj_A": _arr(cfg.traj.A),
        "traj_w": _arr(cfg.traj.w),
        "traj_phi": _arr(cfg.traj.phi),
        "q0": cfg.vec("q0"),
        "dq0": cfg.vec("dq0"),
        "noise": _arr(cfg.noise()),
    }
    s = CSim()
    s.n, s.p = n, p
    s.forward_dynamics = _fn_pointer(cfg, "forward_dynamics")
    for name, arr in keep.items():
        setattr(s, name, None if arr is None else arr.ctypes.data_as(_DP))
    s.dt, s.substeps, s.n_steps = cfg.dt, cfg.substeps, N
    s.integrator = INTEGRATORS.index(cfg.integrator)  # the order of ARMDYN_INT_*
    s.controller = 0 if ctrl is None else 1  # ARMDYN_CTRL_NONE, ARMDYN_CTRL_LAW
    n_state = 0
    if ctrl is not None:
        s.law_step = ctrl.symbol("step_v")
        s.law_monitor = ctrl.symbol("monitor_v")
        s.law_state = ctrl.symbol("state_v")
        s.law_ctx = ctrl.ctx.ctypes.data
        n_state = ctrl.n_state
    s.law_nstate = n_state
    s.q_limit, s.dq_limit = cfg.q_limit, cfg.dq_limit
    out: dict[str, np.ndarray] = {k: np.zeros((N + 1, n)) for k in ("q", "dq", "tau", "qd", "dqd")}
    out.update({k: np.zeros(N + 1) for k in ("L", "rho_hat", "eps")})
    slotine = cfg.controller == "slotine-li"
    theta_hat = np.zeros((N + 1, n_state)) if slotine else None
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
            "the C loop rejected its arguments (n > 64, substeps < 1 or dt <= 0)",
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
