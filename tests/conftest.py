"""Shared robots, generated folders and random states for the tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from helpers import ARM_FILES, ROBOTS, ROOT, example_robot_urdf


@pytest.fixture(scope="session", params=sorted(ROBOTS), ids=sorted(ROBOTS))
def robot_urdf(request) -> Path:
    """Each robot's URDF: arm3, Panda, UR5."""
    return ROBOTS[request.param]()


@pytest.fixture(scope="session")
def generated_root(tmp_path_factory) -> Path:
    """A session folder to derive robots into."""
    return tmp_path_factory.mktemp("generated")


_derived: dict[Path, Path] = {}


@pytest.fixture(scope="session")
def derived(robot_urdf, generated_root) -> Path:
    """The robot derived once per session into ``generated_root``."""
    from armdyn.derive import derive

    if robot_urdf not in _derived:
        _derived[robot_urdf] = derive(robot_urdf, out=generated_root).folder
    return _derived[robot_urdf]


@pytest.fixture(scope="session")
def derived_arms(tmp_path_factory) -> dict:
    """robot -> the Manifest of UR5 and Panda derived once for the session (ARM_FILES)."""
    from armdyn.derive import derive

    return {
        robot: derive(example_robot_urdf(f), out=tmp_path_factory.mktemp(f"arm_{robot}") / "gen")
        for robot, f in sorted(ARM_FILES.items())
    }


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator: every random state in the tests is reproducible."""
    return np.random.default_rng(20261213)


# ---------------------------------------------------------------- sim fixtures (issue 3)


@pytest.fixture(scope="session")
def arm3():
    """The generated arm3 model (compiled once, cached)."""
    from armdyn.derive.loader import load

    return load(ROOT / "generated" / "arm3")


@pytest.fixture(scope="session")
def paper_config(arm3):
    """A factory of paper-like RunConfigs: make(kind="sin", **overrides)."""
    from armdyn.sim.config import RunConfig
    from armdyn.sim.plant import loaded_theta
    from armdyn.sim.trajectory import Sinusoids

    def make(kind: str = "sin", payload: float = 5.0, **kw):
        traj = Sinusoids.paper(kind, 0.1 if kind == "cos" else 0.5, 3)
        base = dict(
            model=arm3,
            theta_true=loaded_theta(arm3, payload),
            theta0=arm3.theta,
            traj=traj,
            Kd=np.full(3, 30.0),
            Lam=np.full(3, 30.0),
            eps0=10.0,
            eps_k=1.0,
            eps_min=3.0,
            L=1.0,
            q0=traj(0.0)[0],
            dq0=np.zeros(3),
        )
        base.update(kw)
        return RunConfig(**base)

    return make


# ---------------------------------------------------------------- end of sim fixtures


# ---------------------------------------------------------------- generated controllers


@pytest.fixture(scope="session")
def controllers(tmp_path_factory, derived_arms) -> dict:
    """(robot, law) -> the folder of ``armdyn controller`` on that arm (derived_arms) with
    the default settings, for ARM_FILES x CONTROLLER_LAWS: the ten generated once per
    session, two at a time in worker processes (the heaviest first), ~10 s on 2 cores."""
    import concurrent.futures
    import multiprocessing
    import os

    from helpers import CONTROLLER_LAWS, write_controller

    root = tmp_path_factory.mktemp("controllers")
    cases = [(r, law) for r in sorted(ARM_FILES) for law in CONTROLLER_LAWS]
    heavy = {"fuzzy": 0, "fixed": 1, "slotine-li": 2, "pd-gravity": 3, "computed-torque": 4}
    order = sorted(cases, key=lambda c: (heavy.get(c[1], 0), c[0] != "panda"))
    out = {c: root / f"{c[0]}_{c[1]}" for c in cases}
    workers = min(len(cases), os.cpu_count() or 2)
    spawn = multiprocessing.get_context("spawn")  # no fork of a process with BLAS threads
    with concurrent.futures.ProcessPoolExecutor(workers, mp_context=spawn) as pool:
        jobs = [
            pool.submit(write_controller, str(derived_arms[r].folder), law, str(out[r, law]))
            for r, law in order
        ]
        for job in jobs:
            job.result()
    return {c: out[c] for c in cases}
