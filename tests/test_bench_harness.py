"""benchmarks/harness.py times the library that derive.load opens: one build layer (armdyn's
compile cache), one timing layer (bench_timing.h), the entry points from the registry."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from armdyn.derive import entry_points as registry  # noqa: E402
from armdyn.derive.cache import RECORD_SUFFIX  # noqa: E402
from armdyn.derive.loader import CFLAGS  # noqa: E402
from benchmarks import bench_regressor, build, harness, kernels, timing  # noqa: E402
from benchmarks.bench_flags import _code  # noqa: E402
from benchmarks.cxx_config import pinocchio_cxx_config  # noqa: E402
from benchmarks.errors import HarnessError  # noqa: E402
from benchmarks.generated import load_generated  # noqa: E402

ARM3 = ROOT / "generated" / "arm3"
ARM3_URDF = ROOT / "urdf" / "arm3.urdf"


@pytest.fixture()
def cache(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("ARMDYN_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _arm3_keys() -> list[str]:
    return list(load_generated(ARM3).entry_points)


def _quick(**kwargs) -> dict:
    return harness.run(
        ARM3_URDF, ARM3, callgrind=False, pinocchio=False, blocks=3, block_ms=0.5, **kwargs
    )


def test_harness_times_the_file_load_opens(cache):
    from armdyn.derive import load

    keys = _arm3_keys()
    assert {"regressor", "torque", "forward_dynamics"} <= set(keys)
    res = _quick(functions=keys)
    model = load(ARM3)
    assert res["library"] == str(model.library_path)
    assert res["library_flags"] == list(CFLAGS)
    for key in keys:
        entry = res["functions"][f"armdyn_{key}"]
        assert entry["name"] == f"armdyn arm3_{key}"
        assert entry["ns_per_call_min"] <= entry["ns_per_call"] <= entry["ns_per_call_max"]
        assert entry["blocks"] == 3 and entry["ns_per_call_min"] > 0
        row = registry.lookup(key)
        assert tuple(entry["shape"]) == row.output_shapes(3, model.n_params)[0]
    assert res["functions"]["armdyn_regressor"]["shape"] == [3, model.n_params]
    assert res["ratios"] == {}  # no Pinocchio, no ratio
    # one build layer: the driver is an entry of armdyn's compile cache, with a build record
    driver = Path(res["driver"])
    assert driver.is_relative_to(cache)
    assert driver.with_name(driver.name + RECORD_SUFFIX).is_file()


def test_library_flags_build_another_library_through_the_loader(cache):
    default = _quick()
    o2, o3 = _quick(library_flags="-O2"), _quick(library_flags="-O3")
    assert o3["library_flags"] == [*CFLAGS, "-O3"]
    assert len({default["library"], o2["library"], o3["library"]}) == 3
    assert Path(o3["library"]).is_relative_to(cache)
    if shutil.which("objdump") is None:
        pytest.skip("objdump not installed")
    # docs/performance.md: the entry points are the same machine code at -O2 and -O3
    for fn in ("regressor", "mass_matrix", "coriolis", "gravity", "torque"):
        code = _code(Path(o2["library"]), f"arm3_{fn}")
        assert code and code == _code(Path(o3["library"]), f"arm3_{fn}")


def test_a_damaged_driver_is_rebuilt_before_it_runs(cache, capfd):
    driver = build.library_driver()
    good = driver.read_bytes()
    driver.write_bytes(good[: len(good) // 2])  # truncated: its build record disagrees
    again = build.library_driver()
    assert again == driver and again.read_bytes() == good
    assert "rebuilding it" in capfd.readouterr().err


def test_c_is_built_by_the_library_compiler(monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.delenv("CXX", raising=False)
    assert (build.c_compiler(), build.cxx_compiler()) == ("cc", "c++")
    monkeypatch.setenv("CC", "gcc")
    monkeypatch.setenv("CXX", "clang++")
    assert (build.c_compiler(), build.cxx_compiler()) == ("gcc", "clang++")


def _plan(lib: str, *extra: str) -> list[str]:
    return [
        "--nv",
        "3",
        "--np",
        "30",
        "--library",
        lib,
        "--kernel",
        "armdyn_regressor",
        "arm3_regressor",
        "q,dq,v,a",
        "90",
        "--kernel",
        "armdyn_torque",
        "arm3_torque",
        "q,dq,v,a,theta",
        "3",
        *extra,
    ]


def test_driver_timing_fixed_mode_and_bad_input(cache):
    from armdyn.derive import load

    driver = str(build.library_driver())
    lib = str(load(ARM3).library_path)
    out = subprocess.run(
        [driver, *_plan(lib, "--blocks", "5", "--block-ms", "0.2")],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    res = json.loads(out)
    assert res["driver"] == "library_bench" and res["mode"] == "timing"
    assert res["sizes"] == {"nq": 3, "nv": 3, "np": 30}
    assert list(res["kernels"]) == ["armdyn_regressor", "armdyn_torque"]  # argv order
    for entry in res["kernels"].values():
        assert len(entry["block_ns"]) == 5
        assert entry["ns_per_call"] == sorted(entry["block_ns"])[2]
        assert entry["ns_per_call_min"] == min(entry["block_ns"])
    ok = subprocess.run(
        [driver, *_plan(lib, "--fixed", "armdyn_torque", "5")],
        capture_output=True,
        text=True,
        check=True,
    )
    fixed = json.loads(ok.stdout)
    assert {k: fixed[k] for k in ("mode", "kernel", "calls")} == {
        "mode": "fixed",
        "kernel": "armdyn_torque",
        "calls": 5,
    }
    for argv, message in [
        ([*_plan(lib)[:9], "q,dq,w,a", "90"], "unknown input in q,dq,w,a"),
        (
            [*_plan(lib)[:8], "arm4_regressor", "q,dq,v,a", "90"],
            "symbol not in the library: arm4_regressor",
        ),
        ([*_plan(lib), "--inertia"], "unknown option: --inertia"),
        (
            [*_plan(lib), "--fixed", "armdyn_gravity", "5"],
            "--fixed takes the label of a kernel, not armdyn_gravity",
        ),
        (["--kernel", "x", "arm3_torque", "q", "3"], "--kernel before any --library: x"),
    ]:
        bad = subprocess.run([driver, *argv], capture_output=True, text=True)
        assert (bad.returncode, bad.stderr) == (2, f"library_bench: {message}\n"), argv


def test_kernels_come_from_the_registry(cache, tmp_path):
    gen = load_generated(ARM3)
    lib = tmp_path / "libarm3.so"
    for key in gen.entry_points:
        row = registry.lookup(key)
        k = kernels.entry_point_kernel(gen, key, lib)
        assert (k.label, k.symbol, k.inputs) == (f"armdyn_{key}", f"arm3_{key}", row.inputs)
        sizes = [a * (b[0] if b else 1) for a, *b in row.output_shapes(3, gen.n_params)]
        assert list(k.outputs) == sizes
        assert kernels.peer(key) == row.pinocchio
        if row.pinocchio is not None:
            assert row.pinocchio in kernels.PINOCCHIO_FUNCTIONS
    argv = kernels.plan_argv(
        [
            kernels.entry_point_kernel(gen, "torque", lib),
            kernels.pinocchio_kernel("pinocchio_rnea"),
            kernels.entry_point_kernel(gen, "gravity", lib),
        ],
        nv=3,
        nq=3,
        n_params=30,
        theta=[0.5] * 30,
    )
    assert argv[:6] == ["--nv", "3", "--nq", "3", "--np", "30"]
    assert argv[6:8] == ["--theta", ",".join(["0.5"] * 30)]
    assert argv[8:] == [
        "--library",
        str(lib),
        "--kernel",
        "armdyn_torque",
        "arm3_torque",
        "q,dq,v,a,theta",
        "3",
        "--pinocchio",
        "pinocchio_rnea",
        "--kernel",
        "armdyn_gravity",
        "arm3_gravity",
        "q,theta",
        "3",
    ]
    with pytest.raises(HarnessError, match="no kernel 'pinocchio_inertia'"):
        kernels.pinocchio_kernel("pinocchio_inertia")


def test_statistics_pool_the_blocks_of_all_runs():
    runs = [
        {
            "kernels": {
                "k": {"calls_per_block": 10, "ns_per_call": 2.0, "block_ns": [3.0, 1.0, 2.0]}
            }
        },
        {
            "kernels": {
                "k": {"calls_per_block": 12, "ns_per_call": 5.0, "block_ns": [5.0, 4.0, 6.0]}
            }
        },
    ]
    assert timing.kernel_stats(runs, "k") == {
        "ns_per_call": 3.5,
        "ns_per_call_min": 1.0,
        "ns_per_call_max": 6.0,
        "blocks": 6,
        "calls_per_block": 10,
        "run_medians": [2.0, 5.0],
    }
    a = {"ns_per_call": 2.0, "ns_per_call_min": 1.0, "instructions_per_call": 30.0}
    b = {"ns_per_call": 8.0, "ns_per_call_min": 5.0}  # no instruction count: no such ratio
    assert timing.ratio(a, b) == {"ns_per_call_min": 0.2, "ns_per_call": 0.25}


def test_unknown_entry_point_is_refused(cache):
    with pytest.raises(HarnessError, match="unknown entry point 'inertia'"):
        _quick(functions=("inertia",))


@pytest.mark.slow
def test_pinocchio_and_armdyn_alternate_in_one_process():
    """A registry row with a Pinocchio peer gets a ratio; one without (gravity) is timed only.

    In the session's compile cache ($ARMDYN_CACHE): the C++ driver takes a minute to build.
    """
    try:
        pinocchio_cxx_config()
    except HarnessError as exc:  # no Eigen or urdfdom headers here: say how to install them
        pytest.skip(str(exc))
    if shutil.which(build.cxx_compiler()) is None:
        pytest.skip(f"no C++ compiler {build.cxx_compiler()!r}")
    res = harness.run(
        ARM3_URDF,
        ARM3,
        callgrind=shutil.which("valgrind") is not None,
        functions=("regressor", "gravity", "mass_matrix"),
        blocks=3,
        block_ms=0.5,
    )
    assert Path(res["driver"]).name == "pinocchio_bench"
    assert list(res["functions"]) == [
        "armdyn_regressor",
        "pinocchio_regressor",
        "armdyn_mass_matrix",
        "pinocchio_crba",
        "armdyn_gravity",
    ]
    assert set(res["ratios"]) == {"regressor", "mass_matrix"}
    one = res["timing_runs"][0]
    assert set(one["kernels"]) == set(res["functions"])  # one process timed them all
    assert res["pinocchio"]["nv"] == 3 and res["pinocchio"]["regressor_shape"] == [3, 30]
    assert res["functions"]["pinocchio_crba"]["shape"] == [3, 3]
    f, ratio = res["functions"], res["ratios"]["regressor"]
    for key in (timing.HEADLINE, "ns_per_call"):  # the fastest blocks, and the medians
        assert ratio[key] == f["armdyn_regressor"][key] / f["pinocchio_regressor"][key]
    if "instructions_per_call" in ratio:
        assert 0 < ratio["instructions_per_call"] < 1
    assert harness.format_table(res).count("ratio armdyn") == 2


def test_write_readme_replaces_only_the_marked_block(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(
        f"# x\n\nbefore\n{bench_regressor.BEGIN}\nold table\n{bench_regressor.END}\nafter\n"
    )
    bench_regressor.write_readme(readme, "| new | table |")
    assert readme.read_text() == (
        f"# x\n\nbefore\n{bench_regressor.BEGIN}\n| new | table |\n{bench_regressor.END}\nafter\n"
    )
    assert bench_regressor._has_markers(readme.read_text())
    assert not bench_regressor._has_markers("no markers")
    assert not bench_regressor._has_markers(f"{bench_regressor.END}\n{bench_regressor.BEGIN}")


def test_scratch_cache_restores_the_users_cache(tmp_path, cache):
    with build.scratch_cache(tmp_path / "scratch") as scratch:
        assert os.environ["ARMDYN_CACHE"] == str(scratch)
    assert os.environ["ARMDYN_CACHE"] == str(cache)


def test_controller_bench_plan_orders_and_picks_kernels():
    from benchmarks import bench_controller as bc

    p = bc.Plan(("exe", "urdf"), (("a", ("--pinocchio", "a")), ("b", ("--controller", "b"))))
    assert p.labels == ["a", "b"]
    assert p.command() == ["exe", "urdf", "--pinocchio", "a", "--controller", "b"]
    assert p.command(["b"]) == ["exe", "urdf", "--controller", "b"]
    labels = ["pinocchio_rnea", "pinocchio_ct", "torque_o2", "ct_o2", "fixed_o1", "fixed_o2"]
    assert bc.tail_labels(labels) == [
        "ct_o2",
        "fixed_o2",
        "torque_o2",
        "pinocchio_rnea",
        "pinocchio_ct",
    ]
    # 10 calls slower than 3x the median in 1e6 calls of 1 us: 10 per second of calls
    assert bc._spike_rate({"over_3x_p50": 10, "calls": 1_000_000, "mean": 1000.0}) == 10.0


def test_controller_bench_checks_and_times_generated_steps(tmp_path):
    """bench_controller.py's blocks on arm3: armdyn controller writes the laws, their C builds
    as a user's -O2, the driver finds the generated computed torque (and one period with the
    plant's forward dynamics) equal to the same law on pinocchio::rnea (+ aba), then times
    every kernel in alternating blocks and one call at a time. No timing is asserted.

    In the session's compile cache ($ARMDYN_CACHE): the C++ driver takes a minute to build.
    """
    from benchmarks import bench_controller as bc

    try:
        pinocchio_cxx_config()
    except HarnessError as exc:
        pytest.skip(str(exc))
    if shutil.which(build.cxx_compiler()) is None:
        pytest.skip(f"no C++ compiler {build.cxx_compiler()!r}")
    laws = [law for law in bc.LAWS if law.label in ("ct", "fixed", "fixed_paper")]
    ctrls = bc.generate(ARM3, tmp_path, laws)
    assert ctrls["fixed"].structure == {"kd_form": "mass", "layer_guard": True}
    assert ctrls["fixed_paper"].structure == {"kd_form": "constant", "layer_guard": False}
    gen = load_generated(ARM3)
    p = bc.plan(bc.driver(), ARM3_URDF, gen, ctrls, levels=("o2",))
    assert p.labels == [
        "pinocchio_rnea",
        "pinocchio_aba",
        "pinocchio_ct",
        "pinocchio_ct_period",
        "torque_o2",
        "forward_dynamics_o2",
        "ct_o2",
        "ct_period_o2",
        "fixed_o2",
        "fixed_paper_o2",
    ]
    checks = bc.check(p, ["o2"])
    assert [(c["a"], c["b"]) for c in checks] == [
        ("ct_o2", "pinocchio_ct"),
        ("ct_period_o2", "pinocchio_ct_period"),
    ]
    assert all(c["max_abs_b"] > 0 for c in checks)  # compared something, within 1e-9
    res = bc.blocks(p, 1, 3, 0.5, 42)
    assert set(res["pooled"]) == set(p.labels)
    assert all(s["blocks"] == 3 for s in res["pooled"].values())
    t = bc.tail(p, ["ct_o2", "pinocchio_ct"], 2000, "none", 42)
    assert t["mode"] == "tail" and t["policy"] == "SCHED_OTHER"
    assert t["pinned_cpu"] == bc.tail_cpus()[0] == t["cpu"]
    assert t["seconds"] > 0 and all(n > 0 for n in t["interrupts"].values())
    for k in [t["clock_floor"], *t["kernels"].values()]:
        assert k["calls"] == 2000 and 0 < k["p50"] <= k["p99_9"] <= k["p99_99"] <= k["max"]
        assert k["largest"][0] == k["max"]
    results = {"arm3": {"blocks": res, "structures": {}, "tail": [t]}}
    results["arm3"]["structures"] = {c.law.label: c.structure for c in ctrls.values()}
    text = bc.tables(results, 1, ["o2"])
    assert "| arm3 | CT step | rnea CT law | -O2 |" in text
    assert "| arm3 | none | ct_o2 |" in text and "| arm3 | none (SCHED_OTHER, irq/s" in text
