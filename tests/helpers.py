"""Shared paths and robots of the tests (fixtures built on them are in conftest.py).

Tests import these by name (``from helpers import ARM3_URDF``); pytest puts this folder on
``sys.path`` as it does for conftest.py.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from armdyn.derive.loader import CompiledModel, load
from armdyn.sim.models import derived_folder
from armdyn.sim.models import example_robot_urdf as _installed_urdf

ROOT = Path(__file__).resolve().parents[1]
ARM3_URDF = ROOT / "urdf" / "arm3.urdf"
ARM3_GENERATED = ROOT / "generated" / "arm3"


def example_robot_urdf(file_name: str) -> Path:
    """A URDF of the installed example-robot-data (``armdyn.sim.models.example_robot_urdf``);
    the test is skipped, saying so, when the installed version has no such file."""
    path = _installed_urdf(file_name)
    if path is None:
        pytest.skip(f"example-robot-data has no {file_name}")
    return path


def run_armdyn(*args: str) -> subprocess.CompletedProcess[str]:
    """``python -m armdyn.cli ARGS`` in a new process (what a user's shell runs: its own
    interpreter, exit code and streams), stdout and stderr captured as text."""
    return subprocess.run(
        [sys.executable, "-m", "armdyn.cli", *args], capture_output=True, text=True
    )


def example_robot_model(file_name: str) -> CompiledModel:
    """An example-robot-data URDF derived into armdyn's cache and loaded (skipped when the
    installed version has no such file)."""
    return load(derived_folder(example_robot_urdf(file_name)))


ARM_FILES = {"ur5": "ur5_robot.urdf", "panda": "panda.urdf"}
"""The arms the C-level proofs run on (tests/test_realtime.py, tests/test_cross_build.py)."""
DYNAMICS_ENTRY_POINTS = (
    "regressor",
    "torque",
    "mass_matrix",
    "coriolis",
    "gravity",
    "regressor_transpose",
    "forward_dynamics",
)
"""The generated dynamics entry points, in the order tests/data/rt_harness.c and
tests/data/cross_driver.c call them."""


ROBOTS = {
    "arm3": lambda: ARM3_URDF,
    "ur5": lambda: example_robot_urdf("ur5_robot.urdf"),
    "panda": lambda: example_robot_urdf("panda.urdf"),
}
"""The robots most tests run on, by id."""


CONTROLLER_LAWS = ("fixed", "fuzzy", "slotine-li", "computed-torque", "pd-gravity")
"""The generated control laws the C-level proofs run on, on each of ARM_FILES
(``armdyn.controller.LAW_NAMES``, in the order of docs/realtime.md's tables)."""


def write_controller(model: str, law: str, out: str) -> str:
    """The folder ``armdyn controller MODEL --law LAW --out OUT`` writes with its defaults
    (scenario any-arm, ``--tau-max urdf``), made in this process (a worker of the
    ``controllers`` fixture) by the command's own steps (``armdyn.controller.cli``) but its
    last one, the compile-and-load check of the folder (a compile the tests redo with their
    own flags; test_realtime.py checks the folder is the command's). Returns the prefix."""
    import dataclasses
    import json
    import shlex

    from armdyn.atomic_write import write_folder
    from armdyn.controller.cli import _effort, _run_of
    from armdyn.controller.generate import MANIFEST, controller_files

    cfg = _run_of("any-arm", model, law)
    cfg = dataclasses.replace(cfg, tau_max=_effort(cfg))
    args = (model, "--law", law, "--out", out)
    command = "armdyn controller " + " ".join(shlex.quote(a) for a in args)
    files = controller_files(cfg.model, cfg, command, "any-arm")
    write_folder(out, dict[str, str | bytes](files), marker=MANIFEST)
    return str(json.loads(files[MANIFEST])["prefix"])
