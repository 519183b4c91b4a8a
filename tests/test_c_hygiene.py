"""Generated C hygiene: zero warnings, zero sanitizer reports, zero valgrind errors.

arm3 is checked in its committed form (generated/arm3); UR5 and Panda are derived once per
session. ``tests/data/c_driver.c`` calls every entry point on random inputs and checks the
identities between them; it is compiled once per robot and configuration.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from helpers import ARM3_GENERATED, example_robot_urdf

DRIVER = Path(__file__).resolve().parent / "data" / "c_driver.c"
STRICT = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
SANITIZE = (
    "-fsanitize=address,undefined",
    "-fno-sanitize-recover=all",
    "-g",
    "-O0",
    "-fno-omit-frame-pointer",
)
ITERATIONS = 300  # random inputs per robot under the sanitizers
VALGRIND_ITERATIONS = 50
ROBOT_FILES = {"ur5": "ur5_robot.urdf", "panda": "panda.urdf"}
_folders: dict[str, Path] = {}

CC = shutil.which("gcc")
pytestmark = pytest.mark.skipif(CC is None, reason="gcc is not installed")


@pytest.fixture(scope="session")
def hygiene_root(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("c_hygiene")


@pytest.fixture(scope="module", params=["arm3", "arm3-derivatives", "ur5", "panda"])
def generated(request, hygiene_root) -> Path:
    """A generated folder: committed arm3, arm3 with --derivatives, or UR5/Panda derived once
    into a temp folder."""
    robot = request.param
    if robot == "arm3":
        return ARM3_GENERATED
    if robot == "arm3-derivatives" and robot not in _folders:
        from armdyn.derive.pipeline import DeriveOptions, derive

        _folders[robot] = derive(
            ARM3_GENERATED / "source.urdf",
            out=hygiene_root / "deriv",
            name="arm3",
            options=DeriveOptions(derivatives=True),
        ).folder
    if robot not in _folders:
        from armdyn.derive.pipeline import derive

        _folders[robot] = derive(
            example_robot_urdf(ROBOT_FILES[robot]), out=hygiene_root / "generated"
        ).folder
    return _folders[robot]


def _build(folder: Path, out: Path, flags: tuple[str, ...]) -> subprocess.CompletedProcess:
    """Compile and link the driver with a generated folder."""
    manifest = json.loads((folder / "manifest.json").read_text())
    name = manifest["name"]
    if manifest["options"].get("derivatives"):
        flags = (*flags, "-DARMDYN_DERIVATIVES")
    cmd = [
        CC,
        *STRICT,
        *flags,
        "-include",
        str(folder / manifest["c_files"]["header"]),
        f"-DARMDYN_NAME={name}",
        f"-DARMDYN_NQ={name.upper()}_NQ",
        f"-DARMDYN_NP={name.upper()}_NP",
        str(DRIVER),
        str(folder / manifest["c_files"]["source"]),
        "-o",
        str(out),
        "-lm",
    ]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def test_strict_compile_has_no_warnings(generated, tmp_path):
    """-O2 too, so that warnings needing the optimizer's analysis show up."""
    proc = _build(generated, tmp_path / "driver", ("-O2",))
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    run = subprocess.run(
        [str(tmp_path / "driver"), "20"], capture_output=True, text=True, timeout=60
    )
    assert run.returncode == 0 and run.stderr == "", run.stderr


def test_sanitizers_report_nothing(generated, tmp_path):
    proc = _build(generated, tmp_path / "driver_asan", SANITIZE)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    env = {
        "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:exitcode=23",
        "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1:exitcode=24",
        "PATH": "/usr/bin:/bin",
    }
    run = subprocess.run(
        [str(tmp_path / "driver_asan"), str(ITERATIONS), "7"],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stderr == "", run.stderr[-3000:]
    assert run.stdout.strip() == f"ok {ITERATIONS}"


def test_valgrind_reports_nothing(generated, tmp_path):
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind)")
    proc = _build(generated, tmp_path / "driver_vg", ("-g", "-O0"))
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    run = subprocess.run(
        [
            valgrind,
            "--error-exitcode=1",
            "--leak-check=full",
            "--errors-for-leak-kinds=all",
            "--track-origins=yes",
            "-q",
            str(tmp_path / "driver_vg"),
            str(VALGRIND_ITERATIONS),
            "11",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stderr == "", run.stderr[-3000:]
    assert run.stdout.strip() == f"ok {VALGRIND_ITERATIONS}"


def test_sanitizers_catch_a_planted_overflow(tmp_path):
    """The check above is meaningful: one write past Y's end is reported."""
    folder = tmp_path / "arm3"
    shutil.copytree(ARM3_GENERATED, folder)
    src = folder / "arm3.c"
    text = src.read_text()
    head, sep, tail = text.partition("int arm3_regressor(")
    src.write_text(
        head + sep + tail.replace("  return 0;", "  Y[ARM3_NQ * ARM3_NP] = 0.0;\n  return 0;", 1)
    )
    assert _build(folder, tmp_path / "bad", SANITIZE).returncode == 0
    run = subprocess.run(
        [str(tmp_path / "bad"), "1"],
        capture_output=True,
        text=True,
        timeout=60,
        env={"PATH": "/usr/bin:/bin"},
    )
    assert run.returncode != 0 and "heap-buffer-overflow" in run.stderr
