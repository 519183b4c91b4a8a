"""Python-level call cost: armdyn's loaded model against Pinocchio's Python bindings.

What a user prototyping in Python feels: ``model.regressor``, ``model.torque`` and
``model.mass_matrix`` (with their input checks) against ``pin.computeJointTorqueRegressor``,
``pin.rnea`` and ``pin.crba`` (and ``model.coriolis`` against ``pin.computeCoriolisMatrix``),
timed in the same process, on the same inputs, with the library exactly as
``armdyn.derive.load`` builds it. Prints µs per call and the ratios. ``compare`` is what
``bench_regressor.py`` uses for the README's Python columns.

    python benchmarks/bench_python.py [--robots ur5,panda] [--binding extension|ctypes]
        [--ctypes-floor]
"""

from __future__ import annotations

import argparse
import ctypes
import os
import sys
import tempfile
import timeit
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from armdyn.derive import derive, load  # noqa: E402
from armdyn.derive.loader import CFLAGS  # noqa: E402
from benchmarks.machine import machine_line  # noqa: E402
from helpers import example_robot_urdf  # noqa: E402

ROBOTS = {
    "arm3": lambda: ROOT / "urdf" / "arm3.urdf",
    "ur5": lambda: example_robot_urdf("ur5_robot.urdf"),
    "panda": lambda: example_robot_urdf("panda.urdf"),
}


#: Timed calls: label -> the Pinocchio function it is compared with.
CALLS = {
    "regressor": "computeJointTorqueRegressor",
    "regressor(out=)": "computeJointTorqueRegressor",
    "torque": "rnea",
    "torque(out=)": "rnea",
    "mass_matrix": "crba",
    "mass_matrix(out=)": "crba",
    "coriolis": "computeCoriolisMatrix",
}
NUMBER, REPEAT = 20000, 7


def _best_us(fn, number: int = NUMBER, repeat: int = REPEAT) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def _best_pair_us(ours, theirs, number: int = NUMBER, repeat: int = REPEAT) -> tuple[float, float]:
    """Best µs per call of two callables timed in alternating repeats (the same noise)."""
    timers = (timeit.Timer(ours), timeit.Timer(theirs))
    for timer in timers:  # warm-up
        timer.timeit(number)
    best = [float("inf")] * 2
    for _ in range(repeat):
        for k, timer in enumerate(timers):
            best[k] = min(best[k], timer.timeit(number))
    return best[0] / number * 1e6, best[1] / number * 1e6


def compare(
    model, urdf: Path, calls: Sequence[str] = tuple(CALLS)
) -> dict[str, tuple[float, float]]:
    """Label -> (armdyn µs, Pinocchio µs) per call, best of 7 × 20,000, same inputs.

    The two sides alternate repeat by repeat, after one warm-up repeat each.

    Args:
        model: a loaded ``armdyn.derive.CompiledModel`` of ``urdf``.
        urdf: the robot's URDF, built by ``pin.buildModelFromUrdf`` (a fixed base).
        calls: labels of :data:`CALLS` to time.
    """
    pm = pin.buildModelFromUrdf(str(urdf))
    pd = pm.createData()
    if pm.nq != model.nv or pm.nv != model.nv:
        raise ValueError(
            f"{urdf}: Pinocchio nq={pm.nq}, nv={pm.nv}, armdyn nv={model.nv}: "
            "compare arms without continuous joints"
        )
    rng = np.random.default_rng(0)
    q, dq, v, a = rng.uniform(-1.0, 1.0, (4, model.nv))
    Y, tau, M = (
        np.empty((model.nv, model.n_params)),
        np.empty(model.nv),
        np.empty((model.nv, model.nv)),
    )
    ours = {
        "regressor": lambda: model.regressor(q, dq, v, a),
        "regressor(out=)": lambda: model.regressor(q, dq, v, a, out=Y),
        "torque": lambda: model.torque(q, dq, v, a),
        "torque(out=)": lambda: model.torque(q, dq, v, a, out=tau),
        "mass_matrix": lambda: model.mass_matrix(q),
        "mass_matrix(out=)": lambda: model.mass_matrix(q, out=M),
        "coriolis": lambda: model.coriolis(q, dq),
    }
    theirs = {
        "computeJointTorqueRegressor": lambda: pin.computeJointTorqueRegressor(pm, pd, q, dq, a),
        "rnea": lambda: pin.rnea(pm, pd, q, dq, a),
        "crba": lambda: pin.crba(pm, pd, q),
        "computeCoriolisMatrix": lambda: pin.computeCoriolisMatrix(pm, pd, q, dq),
    }
    return {label: _best_pair_us(ours[label], theirs[CALLS[label]]) for label in calls}


def ctypes_floor(model) -> dict[str, float]:
    """µs per call of ``NAME_torque`` through bare ctypes (no checks), for the binding choice.

    ``argtypes`` set, ``arr.ctypes.data`` taken per argument per call (what a ctypes binding
    must do for arrays that change), or all pointers built once (the floor of ctypes).
    """
    fn = getattr(model.library, model.manifest.c_api["torque"])
    fn.argtypes = [ctypes.c_void_p] * 6
    fn.restype = ctypes.c_int
    rng = np.random.default_rng(0)
    args = [*rng.uniform(-1.0, 1.0, (4, model.nv)), model.theta.copy(), np.empty(model.nv)]
    pointers = [a.ctypes.data for a in args]
    return {
        "ctypes, arr.ctypes.data per argument": _best_us(
            lambda: fn(*(a.ctypes.data for a in args))
        ),
        "ctypes, pointers built once": _best_us(lambda: fn(*pointers)),
        "model.torque(out=)": _best_us(lambda: model.torque(*args[:5], out=args[5])),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="ur5,panda")
    parser.add_argument("--binding", choices=("extension", "ctypes"), default=None)
    parser.add_argument(
        "--ctypes-floor",
        action="store_true",
        help="also time NAME_torque through bare ctypes (no input checks)",
    )
    args = parser.parse_args()
    if args.binding:
        os.environ["ARMDYN_BINDING"] = args.binding
    from armdyn.derive.fastcall import binding

    print(
        f"# {machine_line()}, Pinocchio {pin.__version__}, binding {binding()}, library "
        f"flags {' '.join(CFLAGS)}; best of {REPEAT} x {NUMBER} calls"
    )
    print("| robot | call | armdyn µs | Pinocchio µs | ratio |\n|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.robots.split(","):
            urdf = ROBOTS[name]()
            model = load(derive(urdf, out=Path(tmp)))
            for label, (ours, theirs) in compare(model, urdf).items():
                print(
                    f"| {name} | {label} vs {CALLS[label]} | {ours:.2f} | {theirs:.2f} | "
                    f"{ours / theirs:.2f}x |"
                )
            if args.ctypes_floor:
                for label, us in ctypes_floor(model).items():
                    print(f"| {name} | torque: {label} | {us:.2f} | - | - |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
