"""benchmarks/harness.py times the library that derive.load opens; the README table's plumbing."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from armdyn.derive import load  # noqa: E402
from armdyn.derive.loader import CFLAGS  # noqa: E402
from benchmarks import bench_regressor, harness  # noqa: E402
from benchmarks.bench_flags import _code  # noqa: E402

ARM3 = ROOT / "generated" / "arm3"
ALL = ("regressor", "mass_matrix", "coriolis", "gravity", "torque")


@pytest.fixture()
def cache(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("ARMDYN_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _quick(tmp_path: Path, **kwargs) -> dict:
    return harness.run(ROOT / "urdf" / "arm3.urdf", ARM3, callgrind=False, pinocchio=False,
                       blocks=1, block_ms=0.5, build_dir=tmp_path / "bench", **kwargs)


def test_harness_times_the_file_load_opens(tmp_path, cache):
    res = _quick(tmp_path, functions=ALL)
    model = load(ARM3)
    assert res["library"] == str(model.library_path)
    assert res["library_flags"] == list(CFLAGS)
    for fn in ALL:
        entry = res["functions"][f"armdyn_{fn}"]
        assert entry["name"] == f"armdyn arm3_{fn}"
        assert entry["ns_per_call"] > 0
    assert res["functions"]["armdyn_regressor"]["shape"] == [3, model.n_params]


def test_library_flags_build_another_library_through_the_loader(tmp_path, cache):
    default = _quick(tmp_path)
    o3 = _quick(tmp_path, library_flags="-O3")
    assert o3["library_flags"] == [*CFLAGS, "-O3"]
    assert o3["library"] != default["library"]
    assert Path(o3["library"]).is_relative_to(cache)
    if shutil.which("objdump") is None:
        pytest.skip("objdump not installed")
    # docs/performance.md: the entry points are the same machine code at -O2 and -O3
    for fn in ALL:
        code = _code(Path(default["library"]), f"arm3_{fn}")
        assert code and code == _code(Path(o3["library"]), f"arm3_{fn}")


def test_driver_fixed_mode_and_bad_input(tmp_path, cache):
    driver = harness.build_library_bench(["-O2"], tmp_path / "bench")
    lib = str(load(ARM3).library_path)
    ok = subprocess.run([driver, lib, "arm3", "3", "30", "regressor,torque", "--fixed",
                         "torque", "5"], capture_output=True, text=True, check=True)
    assert json.loads(ok.stdout) == {"mode": "fixed", "function": "torque", "calls": 5}
    bad = subprocess.run([driver, lib, "arm3", "3", "30", "regressor,inertia"],
                         capture_output=True, text=True)
    assert bad.returncode == 2
    assert bad.stderr == "library_bench: unknown function: inertia\n"
    missing = subprocess.run([driver, lib, "arm4", "3", "30", "regressor"],
                             capture_output=True, text=True)
    assert missing.returncode == 2
    assert missing.stderr == "library_bench: symbol not in the library: arm4_regressor\n"


def test_unknown_entry_point_is_refused(tmp_path, cache):
    with pytest.raises(harness.HarnessError, match="unknown entry point 'inertia'"):
        _quick(tmp_path, functions=("inertia",))


def test_write_readme_replaces_only_the_marked_block(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\nbefore\n{bench_regressor.BEGIN}\nold table\n"
                      f"{bench_regressor.END}\nafter\n")
    bench_regressor.write_readme(readme, "| new | table |")
    assert readme.read_text() == (f"# x\n\nbefore\n{bench_regressor.BEGIN}\n| new | table |\n"
                                  f"{bench_regressor.END}\nafter\n")
    assert bench_regressor._has_markers(readme.read_text())
    assert not bench_regressor._has_markers("no markers")
    assert not bench_regressor._has_markers(f"{bench_regressor.END}\n{bench_regressor.BEGIN}")
