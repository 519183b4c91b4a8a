"""examples/ur5_controller.c: a generated controller driving the generated forward dynamics
(UR5 with the payload of examples/ur5-1khz.json, 1 kHz, 10 s), built as its top comment says
and compared with the simulator's run of the same scenario and law (``sim.simloop.run_c``).

Both take the same steps in the same order: the generated step at t_k, tau held over the
period, one RK4 step of NAME_forward_dynamics with the plant's theta. The one difference is
the reference: the example evaluates sin and cos at every t_k, the simulator only every 512
periods and rotates them in between (exact to ~1e-13 rad, sim/csrc/simloop.c). Measured:
the printed max and RMS errors agree with the simulator's to 1e-15 rad (slotine-li, fuzzy);
the bar is 1e-12 rad, 10x the rotation's bound (a reference clock off by 1 part in 1e9
already moves the errors by 2.5e-12 rad).
"""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from armdyn.sim.metrics import Tracking
from armdyn.sim.scenario import load_scenario, runs
from armdyn.sim.simloop import run_c
from helpers import ROOT, example_robot_urdf, run_armdyn

EXAMPLE = ROOT / "examples" / "ur5_controller.c"
SCENARIO = ROOT / "examples" / "ur5-1khz.json"
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic")
ATOL = 1e-12
"""rad: the example's errors against the simulator's (measured 1e-15; module docstring)."""


@pytest.fixture(scope="module")
def ur5_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """UR5 derived by ``armdyn derive`` (the example's first build step)."""
    out = tmp_path_factory.mktemp("ur5-example")
    proc = run_armdyn("derive", str(example_robot_urdf("ur5_robot.urdf")), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    return out / "ur5"


def _parse(stdout: str) -> tuple[np.ndarray, np.ndarray, int]:
    """The example's output: per-joint rows then ``all``: (max, rms) each, and the clamped
    steps."""
    rows = re.findall(r"^(\d+|all)\s+(\S+)\s+(\S+)$", stdout, flags=re.M)
    table = np.array([[float(a), float(b)] for _, a, b in rows])
    assert [r[0] for r in rows] == [*map(str, range(1, len(rows))), "all"], stdout
    clamped = re.search(r"^clamped steps: (\d+) of (\d+)$", stdout, flags=re.M)
    assert clamped is not None, stdout
    return table[:, 0], table[:, 1], int(clamped[1])


@pytest.mark.parametrize("law", ["slotine-li", "fuzzy"])
def test_example_matches_the_simulator(ur5_folder: Path, tmp_path: Path, law: str) -> None:
    ctrl = tmp_path / "ctrl"
    proc = run_armdyn(
        "controller",
        str(ur5_folder),
        "--law",
        law,
        "--scenario",
        str(SCENARIO),
        "--out",
        str(ctrl),
    )
    assert proc.returncode == 0, proc.stderr
    manifest = json.loads((ctrl / "controller.json").read_text())
    pre = manifest["prefix"]
    exe = tmp_path / "ur5_controller"
    build = [
        "cc",
        *CFLAGS,
        *([] if pre == "ur5_slotine_li" else [f"-DCTRL={pre}"]),  # the example's default
        f"-I{ur5_folder}",
        f"-I{ctrl}",
        str(EXAMPLE),
        str(ur5_folder / "ur5.c"),
        str(ctrl / f"{pre}.c"),
        str(ctrl / f"{pre}_defaults.c"),
        "-lm",
        "-o",
        str(exe),
    ]
    cc = subprocess.run(build, capture_output=True, text=True)
    assert cc.returncode == 0, cc.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    got_max, got_rms, clamped = _parse(out.stdout)

    # The simulator's run of the same law on the same model, with the controller's limits:
    # `armdyn controller` clamps to the URDF's effort (its default --tau-max urdf).
    sc = load_scenario(str(SCENARIO), model=str(ur5_folder))
    spec = next(s for s in runs(sc) if s.controller == law and s.sweep_value is None)
    effort = [j.limits.effort for j in spec.config.model.manifest.joints]
    tau_max = np.array([np.inf if e is None else float(e) for e in effort])
    assert manifest["defaults"]["tau_max"] == tau_max.tolist()
    cfg = dataclasses.replace(spec.config, tau_max=tau_max)
    # What the example assumes of the run: an RK4 plant (it refuses another) and no noise.
    assert (cfg.dt, cfg.t_end, cfg.integrator) == (1e-3, 10.0, "rk4")
    assert (cfg.noise_q, cfg.noise_dq) == (0.0, 0.0)
    res = run_c(cfg)
    assert res.status == 0 and len(res.t) == cfg.n_steps + 1 == 10001
    ref = Tracking.of(res)
    e = res.error
    want_max = np.array([*ref.max_abs, np.max(np.abs(e))])
    want_rms = np.array([*ref.rms, np.sqrt(np.mean(e**2))])
    np.testing.assert_allclose(got_max, want_max, rtol=0, atol=ATOL)
    np.testing.assert_allclose(got_rms, want_rms, rtol=0, atol=ATOL)
    want_clamped = int(np.sum(np.any(np.abs(res.tau) >= tau_max, axis=1)))
    assert clamped == want_clamped
    # It tracks: every joint within 0.2 mrad of its reference over the whole run.
    assert np.all(got_max < 2e-4), got_max
