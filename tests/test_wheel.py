"""armdyn from a plain wheel, installed in a new venv, used from an empty folder.

The module fixture copies the build inputs (pyproject.toml, README.md and the package folders)
to a temporary folder, builds the wheel there with ``pip wheel --no-deps`` (so nothing is
written into the checkout), makes a new venv and installs the wheel with ``--no-deps``. The
dependencies (Pinocchio, CasADi, matplotlib, ... about 1.6 GB) come from the interpreter
running the tests: a ``.pth`` file in the new venv lists its site-packages. A path listed in a
``.pth`` is not a site dir, so the editable install's own ``__editable__*.pth`` finder does not
run there; the test checks that ``armdyn`` is imported from the new venv. Measured on the 2-core
VM: installing the dependencies for real takes 43 s with pip's cache warm, this way the whole
module takes about 30 s. Every command runs in an empty folder, with a clean environment (no
PYTHONPATH) and ``ARMDYN_CACHE`` in the temporary folder.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import site
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import armdyn
from helpers import ROOT

pytestmark = pytest.mark.slow

DIST_INFO = f"armdyn-{armdyn.__version__}.dist-info"


def _package_dirs() -> list[str]:
    """The top folders of pyproject's ``[tool.setuptools.package-dir]``, read from the file
    itself (so a new package cannot be left out of the wheel's build inputs)."""
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    section = text.split("[tool.setuptools.package-dir]", 1)[1].split("\n[", 1)[0]
    dirs = re.findall(r'^"armdyn[\w.]*"\s*=\s*"([^"]+)"', section, flags=re.M)
    return sorted({d.split("/")[0] for d in dirs})


BUILD_INPUTS = ("pyproject.toml", "README.md", *_package_dirs())
"""What the build reads: pyproject's ``readme`` and the folders of its ``package-dir``."""

PACKAGED_FILES = (
    "armdyn/_data/urdf/arm3.urdf",
    "armdyn/_data/generated/arm3/arm3.c",
    "armdyn/_data/generated/arm3/arm3.h",
    "armdyn/_data/generated/arm3/manifest.json",
    "armdyn/_data/generated/arm3/source.urdf",
    "armdyn/derive/_fastcall.c",
    "armdyn/sim/fuzzy_table1.json",
    "armdyn/sim/csrc/fuzzy.c",
    "armdyn/sim/csrc/simloop.c",
    "armdyn/sim/scenarios/paper-cos.json",
    "armdyn/sim/scenarios/paper-sin.json",
    "armdyn/sim/scenarios/sweep-L.json",
)


class WheelEnv:
    """The built wheel and a venv holding it; ``run`` calls a command of that venv."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.wheel = next((root / "dist").glob("armdyn-*.whl"))
        self.bin = root / "venv" / "bin"
        self.env = {
            k: v
            for k, v in os.environ.items()
            if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "PYTHONSTARTUP")
        }
        self.env.update(
            ARMDYN_CACHE=str(root / "cache"),
            MPLCONFIGDIR=str(root / "mpl"),
            PATH=f"{self.bin}{os.pathsep}{os.environ.get('PATH', '')}",
        )
        self.site = Path(
            self.run(
                "python", "-c", "import sysconfig; print(sysconfig.get_path('purelib'))", cwd=root
            ).stdout.strip()
        )

    def run(self, exe: str, *args: str, cwd: Path, check: bool = True):
        proc = subprocess.run(
            [str(self.bin / exe), *args],
            cwd=cwd,
            env=self.env,
            text=True,
            capture_output=True,
            timeout=300,
        )
        if check:
            assert proc.returncode == 0, f"{exe} {' '.join(args)}:\n{proc.stdout}\n{proc.stderr}"
        return proc


def _copy_inputs(dest: Path) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.so", ".*.lock", "*.egg-info")
    dest.mkdir()
    for name in BUILD_INPUTS:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=ignore)
        else:
            shutil.copy2(src, dest / name)


def _link_dependencies(venv_site: Path) -> None:
    """Make the running interpreter's packages importable in the venv, armdyn's excluded."""
    parents = [Path(p) for p in site.getsitepackages() if Path(p).is_dir()]
    (venv_site / "00-armdyn-test-deps.pth").write_text("".join(f"{p}\n" for p in parents))
    for parent in parents:  # other .pth hooks (cmeel's, for Pinocchio), never armdyn's own
        for pth in parent.glob("*.pth"):
            if not pth.name.startswith("__editable__") and "armdyn" not in pth.read_text():
                shutil.copy2(pth, venv_site / pth.name)


@pytest.fixture(scope="module")
def wheel_env(tmp_path_factory) -> WheelEnv:
    """The wheel built from this checkout, installed alone in a new venv."""
    root = tmp_path_factory.mktemp("wheel")
    _copy_inputs(root / "src")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    build = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "-v",
            "-w",
            str(root / "dist"),
            str(root / "src"),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    log = build.stdout + build.stderr  # -v: the backend's output, setuptools' warnings too
    assert build.returncode == 0, log
    assert "Warning" not in log, log  # e.g. a data folder not declared as a package
    subprocess.run([sys.executable, "-m", "venv", str(root / "venv")], check=True, timeout=300)
    wheel_env = WheelEnv(root)
    _link_dependencies(wheel_env.site)
    wheel_env.run(
        "python",
        "-m",
        "pip",
        "install",
        "-q",
        "--no-deps",
        "--no-index",
        str(wheel_env.wheel),
        cwd=root,
    )
    return wheel_env


def _snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    return {
        str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in sorted(folder.rglob("*"))
    }


def test_wheel_holds_one_import_package_and_the_data(wheel_env):
    names = zipfile.ZipFile(wheel_env.wheel).namelist()
    assert {n.split("/")[0] for n in names} == {"armdyn", DIST_INFO}
    assert not set(PACKAGED_FILES) - set(names)
    dist_info = wheel_env.site / DIST_INFO
    assert (dist_info / "top_level.txt").read_text().split() == ["armdyn"]
    record = [line.split(",")[0] for line in (dist_info / "RECORD").read_text().splitlines()]
    tops = {r.split("/")[0] for r in record if not r.startswith("../")}  # ../bin: scripts
    assert tops == {"armdyn", DIST_INFO}


def test_installed_armdyn_is_the_wheel_and_bare_names_fail(wheel_env, tmp_path):
    where = wheel_env.run("python", "-c", "import armdyn; print(armdyn.__file__)", cwd=tmp_path)
    assert Path(where.stdout.strip()) == wheel_env.site / "armdyn" / "__init__.py"
    for bare in ("controller", "derive", "sim"):
        proc = wheel_env.run("python", "-c", f"import {bare}", cwd=tmp_path, check=False)
        assert proc.returncode == 1
        assert f"ModuleNotFoundError: No module named '{bare}'" in proc.stderr


def test_version_from_the_script_and_python_m(wheel_env, tmp_path):
    script = wheel_env.run("armdyn", "--version", cwd=tmp_path).stdout
    module = wheel_env.run("python", "-m", "armdyn", "--version", cwd=tmp_path).stdout
    assert script == module == f"armdyn {armdyn.__version__}\n"
    meta = wheel_env.run(
        "python",
        "-c",
        "import importlib.metadata as m; print(m.distribution('armdyn').version)",
        cwd=tmp_path,
    ).stdout
    assert meta == f"{armdyn.__version__}\n"


def test_verify_the_packaged_arm_without_writing_into_it(wheel_env, tmp_path):
    data = wheel_env.site / "armdyn" / "_data"
    before = _snapshot(data)
    proc = wheel_env.run("armdyn", "verify", "arm3", "--states", "5", cwd=tmp_path)
    assert proc.stdout.rstrip().endswith("all checks passed")
    assert _snapshot(data) == before
    assert list(tmp_path.iterdir()) == []

    bad = wheel_env.run("armdyn", "verify", "arm9", cwd=tmp_path, check=False)
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.count("\n") == 1 and "Traceback" not in bad.stderr
    assert f"looked at {tmp_path / 'arm9'}" in bad.stderr
    assert "packaged robot (arm3)" in bad.stderr


def test_simulate_the_paper_scenarios(wheel_env, tmp_path):
    wheel_env.run("armdyn", "simulate", "--scenario", "paper", "--out", "o", cwd=tmp_path)
    runs = json.loads((tmp_path / "o" / "metrics.json").read_text())["runs"]
    assert [(r["scenario"], r["controller"]) for r in runs] == [
        ("paper-cos", "fixed"),
        ("paper-cos", "fuzzy"),
        ("paper-sin", "fixed"),
        ("paper-sin", "fuzzy"),
    ]
    assert len(list((tmp_path / "o").glob("fig-*.png"))) == 6


def test_study_writes_report_and_figures(wheel_env, tmp_path):
    data = wheel_env.site / "armdyn" / "_data"
    before = _snapshot(data)
    wheel_env.run("armdyn", "study", "--out", "out", cwd=tmp_path)
    out = tmp_path / "out"
    report = (out / "report.md").read_text()
    assert "all checks passed" in report
    runs = json.loads((out / "metrics.json").read_text())["runs"]
    assert {r["scenario"] for r in runs} >= {"paper-cos", "paper-sin", "sweep-L"}
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert "fig-paper-sin-errors.png" in pngs and "fig-sweep-L.png" in pngs
    assert _snapshot(data) == before  # the packaged arm is up to date: nothing re-derived


def test_user_scenario_names_a_model_relative_to_itself(wheel_env, tmp_path):
    urdf = (wheel_env.site / "armdyn" / "_data" / "urdf" / "arm3.urdf").read_text()
    assert urdf.count('<mass value="15.0"/>') == 1
    (tmp_path / "heavy.urdf").write_text(
        urdf.replace('<mass value="15.0"/>', '<mass value="20.0"/>')
    )
    sub = tmp_path / "sub"
    wheel_env.run(
        "armdyn", "derive", "heavy.urdf", "--out", "sub/gen", "--name", "heavy", cwd=tmp_path
    )
    for name, model in (("heavy", "gen/heavy"), ("packaged", "arm3")):
        (sub / f"{name}.json").write_text(json.dumps({"extends": "paper-sin", "model": model}))
        wheel_env.run(
            "armdyn",
            "simulate",
            "--scenario",
            f"sub/{name}.json",
            "--out",
            name,
            "--no-figures",
            cwd=tmp_path,
        )
    heavy, packaged = (
        {
            (r["controller"]): r
            for r in json.loads((tmp_path / name / "metrics.json").read_text())["runs"]
        }
        for name in ("heavy", "packaged")
    )
    for law in ("fixed", "fuzzy"):  # a heavier third link: the tracking errors change
        h, p = np.array(heavy[law]["rms_tail"]), np.array(packaged[law]["rms_tail"])
        assert np.abs(h - p).max() > 1e-3 * np.abs(p).max()

    wheel_env.run(
        "armdyn",
        "simulate",
        "--scenario",
        "paper-sin",
        "--out",
        "paper",
        "--no-figures",
        cwd=tmp_path,
    )
    ref = {
        r["controller"]: r
        for r in json.loads((tmp_path / "paper" / "metrics.json").read_text())["runs"]
    }
    for law in ("fixed", "fuzzy"):  # model "arm3" in a user's file is the packaged arm
        np.testing.assert_allclose(packaged[law]["rms_tail"], ref[law]["rms_tail"], rtol=0, atol=0)


@pytest.mark.parametrize("model", ["arm9", "gen/missing"])
def test_user_scenario_with_a_bad_model_names_the_users_file(wheel_env, tmp_path, model):
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "bad.json").write_text(json.dumps({"extends": "paper-sin", "model": model}))
    proc = wheel_env.run(
        "armdyn", "simulate", "--scenario", "sub/bad.json", "--out", "o", cwd=tmp_path, check=False
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    line = proc.stderr.strip()
    assert "\n" not in line
    assert "sub/bad.json" in line and f"no generated folder at {sub / model}" in line
    assert "armdyn derive" in line and "packaged robot (arm3)" in line
    assert "site-packages" not in line
    assert not (tmp_path / "o").exists()


def test_wheel_calls_through_the_extension(wheel_env, tmp_path):
    code = (
        "import numpy as np\n"
        "from armdyn.derive import fastcall, load\n"
        "from armdyn.packaged import packaged_generated\n"
        "m = load(packaged_generated())\n"
        "print(fastcall.binding(), m.gravity(np.zeros(3)).shape)\n"
    )
    proc = wheel_env.run("python", "-c", code, cwd=tmp_path)
    assert proc.stdout.split() == ["extension", "(3,)"], proc.stdout
