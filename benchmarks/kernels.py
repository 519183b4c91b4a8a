"""What a driver times: kernels, from the entry-point registry and Pinocchio's algorithms.

armdyn's entry points and their Pinocchio peers come from the registry
(:data:`armdyn.derive.entry_points.ENTRY_POINTS`: a row's ``key``, ``inputs``, ``outputs`` and
``pinocchio``); :data:`PINOCCHIO_FUNCTIONS` lists the Pinocchio kernels ``pinocchio_bench.cpp``
implements. :func:`plan_argv` turns a list of kernels into the drivers' options
(``bench_kernels.h``), in the order they alternate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from armdyn.derive import entry_points as registry

from .errors import HarnessError
from .generated import GeneratedCode

PINOCCHIO_FUNCTIONS: dict[str, str] = {
    "pinocchio_regressor": "computeJointTorqueRegressor",
    "pinocchio_rnea": "rnea",
    "pinocchio_crba": "crba",
    "pinocchio_coriolis": "computeCoriolisMatrix",
    "pinocchio_aba": "aba",
    "pinocchio_rnea_derivatives": "computeRNEADerivatives",
    "pinocchio_aba_derivatives": "computeABADerivatives",
}
"""The Pinocchio kernels of ``pinocchio_bench.cpp``: label -> Pinocchio's C++ function."""
_VECTORS = ("pinocchio_rnea", "pinocchio_aba")  # outputs of nv; the regressor nv x 10 bodies


@dataclass(frozen=True)
class Kernel:
    """One function a driver times.

    Attributes:
        label: its key in the driver's output and the results, e.g. ``armdyn_regressor``.
        name: for tables, e.g. ``armdyn ur5_regressor``.
        shape: of its (first) output; None for Pinocchio's until its model is read.
        library: the shared library holding ``symbol``; None: a Pinocchio kernel.
        symbol: ``int symbol(const double *inputs..., double *outputs...)``.
        inputs: the inputs in argument order (``bench_kernels.h``: q, dq, v, a, r, tau, ddq,
            theta).
        outputs: the number of doubles of each output.
    """

    label: str
    name: str
    shape: tuple[int, ...] | None = None
    library: Path | None = None
    symbol: str = ""
    inputs: tuple[str, ...] = ()
    outputs: tuple[int, ...] = ()


def entry_point_kernel(gen: GeneratedCode, key: str, library: Path) -> Kernel:
    """The registry's entry point ``key`` of the library built from ``gen``."""
    row = registry.lookup(key)
    if row is None:
        raise HarnessError(f"{key!r} is not an entry point of the registry")
    shapes = row.output_shapes(gen.nv, gen.n_params, gen.nq)
    return Kernel(
        f"armdyn_{key}",
        f"armdyn {gen.name}_{key}",
        shapes[0],
        library,
        f"{gen.name}_{key}",
        row.inputs,
        tuple(math.prod(s) for s in shapes),
    )


def pinocchio_kernel(label: str) -> Kernel:
    """One of :data:`PINOCCHIO_FUNCTIONS`."""
    if label not in PINOCCHIO_FUNCTIONS:
        raise HarnessError(
            f"pinocchio_bench.cpp has no kernel {label!r}: add it there and to "
            "benchmarks/kernels.py PINOCCHIO_FUNCTIONS"
        )
    return Kernel(label, f"pinocchio {PINOCCHIO_FUNCTIONS[label]}")


def peer(key: str) -> str | None:
    """The Pinocchio kernel the registry compares entry point ``key`` with, or None."""
    row = registry.lookup(key)
    return row.pinocchio if row is not None else None


def pinocchio_shape(label: str, model: dict) -> tuple[int, ...]:
    """The output shape of a Pinocchio kernel, from the driver's ``pinocchio`` record."""
    nv = int(model["nv"])
    if label == "pinocchio_regressor":
        return tuple(int(x) for x in model["regressor_shape"])
    return (nv,) if label in _VECTORS else (nv, nv)


def plan_argv(
    kernels: Sequence[Kernel],
    *,
    nv: int,
    nq: int,
    n_params: int,
    theta: Sequence[float] | None = None,
) -> list[str]:
    """The drivers' options for ``kernels``, which alternate in this order."""
    argv = ["--nv", str(nv), "--nq", str(nq), "--np", str(n_params)]
    if theta is not None:
        argv += ["--theta", ",".join(repr(float(x)) for x in theta)]
    library = None
    for k in kernels:
        if k.library is None:
            argv += ["--pinocchio", k.label]
            continue
        if k.library != library:
            argv += ["--library", str(k.library)]
            library = k.library
        argv += [
            "--kernel",
            k.label,
            k.symbol,
            ",".join(k.inputs),
            ",".join(str(n) for n in k.outputs),
        ]
    return argv
