"""Python-level call cost: armdyn's loaded model against Pinocchio's Python bindings.

What a user prototyping in Python feels: ``model.regressor``, ``model.torque`` and
``model.mass_matrix`` (with their input checks) against ``pin.computeJointTorqueRegressor``,
``pin.rnea`` and ``pin.crba``, timed in the same process, on the same inputs, with the
library exactly as ``armdyn.derive.load`` builds it. Prints µs per call and the ratios.

    python benchmarks/bench_python.py [--robots ur5,panda] [--binding extension|ctypes]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import timeit
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from armdyn.derive import derive, load  # noqa: E402
from armdyn.derive.loader import CFLAGS  # noqa: E402
from conftest import example_robot_urdf  # noqa: E402

ROBOTS = {"arm3": lambda: ROOT / "urdf" / "arm3.urdf",
          "ur5": lambda: example_robot_urdf("ur5_robot.urdf"),
          "panda": lambda: example_robot_urdf("panda.urdf")}


def _best_us(fn, number: int = 20000, repeat: int = 7) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def bench(name: str, folder: Path) -> list[tuple[str, float, float]]:
    """(label, armdyn µs, Pinocchio µs) for one robot."""
    urdf = ROBOTS[name]()
    model = load(derive(urdf, out=folder))
    pm = pin.buildModelFromUrdf(str(urdf))
    pd = pm.createData()
    rng = np.random.default_rng(0)
    q, dq, v, a = rng.uniform(-1.0, 1.0, (4, model.nv))
    qp = np.zeros(pm.nq)
    qp[:model.nv] = q  # fixed-base arms without continuous joints: the same q
    Y, tau, M = (np.empty((model.nv, model.n_params)), np.empty(model.nv),
                 np.empty((model.nv, model.nv)))
    return [
        ("regressor", _best_us(lambda: model.regressor(q, dq, v, a)),
         _best_us(lambda: pin.computeJointTorqueRegressor(pm, pd, qp, dq, a))),
        ("regressor(out=)", _best_us(lambda: model.regressor(q, dq, v, a, out=Y)),
         _best_us(lambda: pin.computeJointTorqueRegressor(pm, pd, qp, dq, a))),
        ("torque", _best_us(lambda: model.torque(q, dq, v, a)),
         _best_us(lambda: pin.rnea(pm, pd, qp, dq, a))),
        ("torque(out=)", _best_us(lambda: model.torque(q, dq, v, a, out=tau)),
         _best_us(lambda: pin.rnea(pm, pd, qp, dq, a))),
        ("mass_matrix", _best_us(lambda: model.mass_matrix(q)),
         _best_us(lambda: pin.crba(pm, pd, qp))),
        ("mass_matrix(out=)", _best_us(lambda: model.mass_matrix(q, out=M)),
         _best_us(lambda: pin.crba(pm, pd, qp))),
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="ur5,panda")
    parser.add_argument("--binding", choices=("extension", "ctypes"), default=None)
    args = parser.parse_args()
    if args.binding:
        os.environ["ARMDYN_BINDING"] = args.binding
    from armdyn.derive.fastcall import binding

    print(f"# {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
          f"Pinocchio {pin.__version__}, binding {binding()}, library flags {' '.join(CFLAGS)}")
    print("| robot | call | armdyn µs | Pinocchio µs | ratio |\n|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.robots.split(","):
            for label, ours, theirs in bench(name, Path(tmp)):
                print(f"| {name} | {label} | {ours:.2f} | {theirs:.2f} | {ours / theirs:.2f}x |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
