"""Minimum-effort point-to-point motion of UR5 with casadi.Opti + ipopt over the generated C.

Direct multiple shooting: the state x = (q, q̇) at N + 1 knots, τ constant over each of the
N intervals, x_{k+1} = RK4 step of q̈ = FD(q, q̇, τ) where FD is the generated
``NAME_forward_dynamics`` called through ``model.casadi("forward_dynamics")``. Its exact
Jacobians (the generated ``jac_`` entry points, from ``--derivatives``) give ipopt its
constraint Jacobian; the Hessian is ipopt's limited-memory approximation, since the
generated functions have first derivatives only. Cost: Σ_k h Σ_i (τ_k,i / effort_i)²;
rest to rest; the URDF's position, velocity and effort limits at every knot.

``--symbolic`` solves the same problem over the symbolic model instead
(``build_model(load_tree(urdf)).forward_dynamics``: CasADi's own graph, exact Hessian).

Run (needs example-robot-data for the default URDF, or pass ``--urdf``)::

    python examples/ur5_min_effort.py                   # derives UR5 into a temporary folder
    python examples/ur5_min_effort.py --model DIR       # a folder derived with --derivatives
"""

from __future__ import annotations

import argparse
import importlib.metadata
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

Q_START = np.array([0.0, -1.5, 1.2, -1.2, -1.6, 0.0])
"""Start configuration (rad): the arm raised, elbow bent."""
Q_GOAL = np.array([1.4, -0.6, 0.4, -1.6, -1.0, 0.8])
"""Goal configuration (rad)."""


@dataclass(frozen=True)
class Solution:
    """The optimal motion.

    Attributes:
        t: (N + 1,) knot times in s.
        q, dq: (N + 1, n) positions (rad) and velocities (rad/s) at the knots.
        tau: (N, n) joint torques (N m), constant over each interval.
        status: ipopt's return status, ``Solve_Succeeded`` on success.
        iterations: ipopt's iterations.
        seconds: wall time of the solve.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    status: str
    iterations: int
    seconds: float


def limits(manifest) -> dict[str, np.ndarray]:
    """The URDF's joint limits from a generated folder's manifest: lower, upper (rad),
    velocity (rad/s), effort (N m), each (n,); a missing limit is ±inf."""

    def column(values, default: float) -> np.ndarray:
        return np.array([default if x is None else x for x in values], dtype=float)

    lims = manifest.limits
    return {
        "lower": column((x.lower for x in lims), -np.inf),
        "upper": column((x.upper for x in lims), np.inf),
        "velocity": column((x.velocity for x in lims), np.inf),
        "effort": column((x.effort for x in lims), np.inf),
    }


def rk4(fd, q, dq, tau, h: float):
    """One RK4 step of (q̇, q̈ = fd(q, q̇, τ)) over h seconds; works on CasADi and numpy."""
    k1q, k1v = dq, fd(q, dq, tau)
    k2q, k2v = dq + h / 2 * k1v, fd(q + h / 2 * k1q, dq + h / 2 * k1v, tau)
    k3q, k3v = dq + h / 2 * k2v, fd(q + h / 2 * k2q, dq + h / 2 * k2v, tau)
    k4q, k4v = dq + h * k3v, fd(q + h * k3q, dq + h * k3v, tau)
    return (
        q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q),
        dq + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v),
    )


def solve_min_effort(
    fd: ca.Function,
    theta: np.ndarray,
    lim: dict[str, np.ndarray],
    q_start: np.ndarray,
    q_goal: np.ndarray,
    horizon: float = 2.0,
    knots: int = 40,
    exact_hessian: bool = False,
    print_level: int = 0,
) -> Solution:
    """Solve the minimum-effort rest-to-rest motion from ``q_start`` to ``q_goal``.

    Args:
        fd: ``fd(q, dq, tau, theta) -> ddq``, e.g. ``model.casadi("forward_dynamics")``.
        theta: (p,) the robot's parameters.
        lim: joint limits as :func:`limits` returns them.
        q_start, q_goal: (n,) configurations in rad.
        horizon: duration T in s; knots: the number N of intervals.
        exact_hessian: ipopt's exact Hessian (needs second derivatives: the symbolic
            route); else its limited-memory approximation.
        print_level: ipopt's print level (0: silent, 5: one line per iteration).
    """
    n, h = len(q_start), horizon / knots
    opti = ca.Opti()
    Q, V, U = opti.variable(n, knots + 1), opti.variable(n, knots + 1), opti.variable(n, knots)
    theta = ca.DM(theta)

    def accel(q, dq, tau):
        return fd(q, dq, tau, theta)

    effort = np.where(np.isfinite(lim["effort"]), lim["effort"], 1.0)
    opti.minimize(h * ca.sumsqr(U / ca.repmat(ca.DM(effort), 1, knots)))
    for k in range(knots):
        q_next, dq_next = rk4(accel, Q[:, k], V[:, k], U[:, k], h)
        opti.subject_to(Q[:, k + 1] == q_next)
        opti.subject_to(V[:, k + 1] == dq_next)
    opti.subject_to(Q[:, 0] == q_start)
    opti.subject_to(V[:, 0] == 0)
    opti.subject_to(Q[:, knots] == q_goal)
    opti.subject_to(V[:, knots] == 0)
    for i in range(n):  # the URDF's limits at every knot (finite ones only)
        if np.isfinite(lim["lower"][i]):
            opti.subject_to(opti.bounded(lim["lower"][i], Q[i, :], lim["upper"][i]))
        if np.isfinite(lim["velocity"][i]):
            opti.subject_to(opti.bounded(-lim["velocity"][i], V[i, :], lim["velocity"][i]))
        if np.isfinite(lim["effort"][i]):
            opti.subject_to(opti.bounded(-lim["effort"][i], U[i, :], lim["effort"][i]))
    s = np.linspace(0.0, 1.0, knots + 1)  # initial guess: a straight line at rest ends
    opti.set_initial(Q, np.outer(q_start, 1 - s) + np.outer(q_goal, s))
    ipopt = {"print_level": print_level, "tol": 1e-8, "max_iter": 500}
    if not exact_hessian:
        ipopt["hessian_approximation"] = "limited-memory"
    opti.solver("ipopt", {"print_time": False}, ipopt)
    start = time.perf_counter()
    sol = opti.solve()
    seconds = time.perf_counter() - start
    stats = sol.stats()
    return Solution(
        t=np.linspace(0.0, horizon, knots + 1),
        q=np.asarray(sol.value(Q)).T,
        dq=np.asarray(sol.value(V)).T,
        tau=np.atleast_2d(sol.value(U)).T,
        status=str(stats["return_status"]),
        iterations=int(stats["iter_count"]),
        seconds=seconds,
    )


def _default_urdf() -> Path:
    dist = importlib.metadata.distribution("example-robot-data")
    for f in dist.files or []:
        if f.name == "ur5_robot.urdf" and "robots" in f.parts:
            return Path(dist.locate_file(f))
    raise FileNotFoundError("example-robot-data has no ur5_robot.urdf; pass --urdf")


def main(argv: list[str] | None = None) -> int:
    """Derive (or load) UR5, solve, print the result; returns the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--urdf", type=Path, help="default: example-robot-data's UR5")
    parser.add_argument("--model", type=Path, help="a folder derived with --derivatives")
    parser.add_argument("--knots", type=int, default=40)
    parser.add_argument("--horizon", type=float, default=2.0, help="seconds")
    parser.add_argument(
        "--symbolic",
        action="store_true",
        help="the symbolic CasADi graph with ipopt's exact Hessian",
    )
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="armdyn-ur5-") as out:  # nothing left behind
        return _run(args, out)


def _run(args: argparse.Namespace, out: str) -> int:
    from armdyn.derive import DeriveOptions, derive, folder_model, load

    if args.model is not None:
        model = load(args.model)
    else:
        model = load(
            derive(args.urdf or _default_urdf(), out=out, options=DeriveOptions(derivatives=True))
        )
    lim = limits(model.manifest)
    if args.symbolic:  # the folder's own URDF and options
        fd = folder_model(model.manifest).forward_dynamics
    else:
        fd = model.casadi("forward_dynamics")
    sol = solve_min_effort(
        fd,
        model.theta,
        lim,
        Q_START,
        Q_GOAL,
        args.horizon,
        args.knots,
        exact_hessian=args.symbolic,
        print_level=0,
    )
    print(
        f"{sol.status}: {sol.iterations} iterations, {sol.seconds:.2f} s "
        f"({'symbolic graph, exact Hessian' if args.symbolic else 'generated C, L-BFGS'})"
    )
    print(
        "peak |tau| / effort per joint:",
        np.array2string(np.abs(sol.tau).max(axis=0) / lim["effort"], precision=2),
    )
    print(
        "peak |dq| / velocity limit per joint:",
        np.array2string(np.abs(sol.dq).max(axis=0) / lim["velocity"], precision=2),
    )
    return 0 if sol.status == "Solve_Succeeded" else 1


if __name__ == "__main__":
    sys.exit(main())
