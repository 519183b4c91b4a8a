"""The generated C on ARM (issue 24, item 3, "Portable C99").

On UR5 and Panda, derived into a temp folder:

- **Cortex-M4F**: ``NAME.c`` compiles with ``arm-none-eabi-gcc`` (M4F_FLAGS: hard float,
  ``-std=c99 -Wall -Wextra -pedantic -Werror``) with stderr empty; ``arm-none-eabi-size``
  gives the code size, written to ``cross_build.json`` in the test's tmp_path. The object then
  links against newlib with no system-call layer at all (no ``nosys.specs``, no
  ``librdimon``): what it needs must come from libm, libgcc (the soft double arithmetic: the
  M4F's FPU is single precision) and libc's ``memcpy``/``memset``/``memmove``, as the linker
  map must show. Control: an object calling ``malloc`` does not link (newlib's ``_sbrk_r``
  needs ``_sbrk``).
- **armhf under qemu-arm**: ``tests/data/cross_driver.c`` replays a recorded trajectory
  (a seeded Fourier trajectory, written by the test as doubles) through the seven entry
  points and prints every output's IEEE bits. It is built with the host ``cc`` and with
  ``arm-linux-gnueabihf-gcc -static`` (same flags, ``-ffp-contract=off`` on both); the ARM
  build runs under ``qemu-arm``; the outputs must equal the host's to 1e-12 relative, and
  the bit-wise differences are counted and recorded.

The generated controllers (the session's ``controllers`` fixture, CROSS_CONTROLLERS: the
five laws on UR5, the two cheapest on Panda) get the same: ``PRE.c`` and ``PRE_defaults.c``
built for the M4F warning-free (sizes recorded) and linked from ``PRE_step`` against newlib
without a syscall layer (libm's errno aside, LIBM_ERRNO); ``tests/data/cross_controller.c``
steps each, from init with the default parameters and its state carried along, through 2000
records of its scenario_run reference with small errors, on the host and under qemu-arm:
the statuses equal, tau and the final state equal to 1e-12 of their scale.

Each test is skipped, naming the Debian package, where a tool is missing (``.ci/run``
installs them). See ``docs/realtime.md``.
"""

from __future__ import annotations

import concurrent.futures
import json
import os
import platform
import re
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from helpers import ARM_FILES, CONTROLLER_LAWS, DYNAMICS_ENTRY_POINTS

DRIVER = Path(__file__).resolve().parent / "data" / "cross_driver.c"
CONTROLLER_DRIVER = Path(__file__).resolve().parent / "data" / "cross_controller.c"
ENTRY_POINTS = DYNAMICS_ENTRY_POINTS
STRICT = ("-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror")
# -O1: the level of the x86-64 proof (test_realtime.py), and on the M4F both smaller than -O2
# (Panda 216,625 against 220,454 bytes of text) and half its compile time (4 s against 8 s);
# -Os is 4 % smaller but takes 7 s. -O2 and -Os were checked warning-free once too.
OPT = "-O1"
M4F_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16")
# Both builds of the equality test. -ffp-contract=off is already GCC's default under -std=c99
# (ISO mode), and neither armv7-a+fp (VFPv3-D16) nor baseline x86-64 has a fused multiply-add;
# it is spelled out so that a -march with FMA cannot change the comparison.
EQ_FLAGS = (*STRICT, OPT, "-ffp-contract=off")
SAMPLES = 200  # trajectory samples: 2 s at 100 Hz
SEED = 20261224
RTOL = 1e-12
# glibc's x86-64 libm picks FMA-compiled sin/cos/sincos (ifunc) on a CPU with FMA and AVX2;
# this turns them off for the second host run, which should then match armhf bit for bit.
NO_FMA_LIBM = "glibc.cpu.hwcaps=-FMA"
# What the M4F image may take from newlib: libm, libgcc and the string copies; no member of
# libc beyond these, no syscall layer (the link has none, so one needed would not resolve).
LIBC_ALLOWED = {"lib_a-memcpy.o", "lib_a-memset.o", "lib_a-memmove.o"}

M4F_GCC = shutil.which("arm-none-eabi-gcc")
M4F_SIZE = shutil.which("arm-none-eabi-size")
ARMHF_GCC = shutil.which("arm-linux-gnueabihf-gcc")
QEMU_ARM = shutil.which("qemu-arm")
CC = shutil.which("cc")
ARMHF_SYSROOT = Path("/usr/arm-linux-gnueabihf")  # libc6-armhf-cross: for a dynamic build


def _headers_missing(gcc: str | None, package: str, *flags: str) -> str | None:
    """Why gcc cannot compile ``#include <math.h>`` (the C library's package), or None."""
    if gcc is None:
        return None
    probe = [gcc, *flags, "-std=c99", "-fsyntax-only", "-x", "c", "-"]
    source = "#include <math.h>\n#include <string.h>\n"
    proc = subprocess.run(probe, input=source, capture_output=True, text=True, timeout=60)
    if proc.returncode == 0:
        return None
    first = (proc.stderr.strip().splitlines() or ["?"])[0]
    return f"{Path(gcc).name} has no C library headers (Debian {package}): {first}"


def _why_no_m4f() -> str | None:
    if M4F_GCC is None:
        return "arm-none-eabi-gcc is not installed (Debian gcc-arm-none-eabi)"
    if M4F_SIZE is None:
        return "arm-none-eabi-size is not installed (Debian binutils-arm-none-eabi)"
    return _headers_missing(M4F_GCC, "libnewlib-dev and libnewlib-arm-none-eabi", *M4F_FLAGS)


def _why_no_qemu() -> str | None:
    if CC is None:
        return "no host C compiler: cc is not installed (Debian gcc)"
    if ARMHF_GCC is None:
        return "arm-linux-gnueabihf-gcc is not installed (Debian gcc-arm-linux-gnueabihf)"
    if QEMU_ARM is None:
        return "qemu-arm is not installed (Debian qemu-user)"
    return _headers_missing(ARMHF_GCC, "libc6-dev-armhf-cross")


def _why_no_newlib() -> str | None:
    """Why the M4F link cannot run (no newlib libm.a for these flags), or None."""
    if WHY_NO_M4F is not None:
        return WHY_NO_M4F
    cmd = [M4F_GCC, *M4F_FLAGS, "-print-file-name=libm.a"]
    found = subprocess.run(cmd, capture_output=True, text=True, timeout=60).stdout.strip()
    if not Path(found).is_absolute() or not Path(found).is_file():
        return "newlib's libm.a for the M4F is not installed (Debian libnewlib-arm-none-eabi)"
    return None


WHY_NO_M4F = _why_no_m4f()
WHY_NO_NEWLIB = _why_no_newlib()
WHY_NO_QEMU = _why_no_qemu()
needs_m4f = pytest.mark.skipif(WHY_NO_M4F is not None, reason=str(WHY_NO_M4F))
needs_newlib = pytest.mark.skipif(WHY_NO_NEWLIB is not None, reason=str(WHY_NO_NEWLIB))
needs_qemu = pytest.mark.skipif(WHY_NO_QEMU is not None, reason=str(WHY_NO_QEMU))


@dataclass
class Build:
    """One command's result: what it was, its return code and stderr."""

    cmd: list[str]
    returncode: int
    stderr: str

    def check(self, what: str) -> None:
        assert self.returncode == 0 and self.stderr == "", (
            f"{what}: exit {self.returncode}, stderr not empty\n"
            f"{' '.join(self.cmd)}\n{self.stderr[-5000:]}"
        )


@dataclass
class Robot:
    """A robot derived, with the generated C compiled for each target whose tools exist."""

    robot: str
    name: str
    folder: Path
    source: Path
    nq: int
    n_params: int
    theta: np.ndarray
    root: Path
    builds: dict[str, Build] = field(default_factory=dict)

    def output(self, target: str) -> Path:
        """The object of one compilation: m4f, host, armhf, driver_host or driver_armhf."""
        return self.root / f"{self.name}_{target}.o"


def _commands(r: Robot) -> dict[str, list[str]]:
    """The compilations of r whose tools exist: the generated C per target and the driver."""
    cmds: dict[str, list[str]] = {}
    if WHY_NO_M4F is None:
        cmds["m4f"] = [M4F_GCC, *M4F_FLAGS, *STRICT, OPT, "-c", str(r.source)]
    if WHY_NO_QEMU is None:
        driver = ["-include", str(r.folder / f"{r.name}.h"), f"-DARMDYN_NAME={r.name}"]
        driver += [f"-DARMDYN_NQ={r.name.upper()}_NQ", f"-DARMDYN_NP={r.name.upper()}_NP"]
        for target, gcc in (("host", CC), ("armhf", ARMHF_GCC)):
            cmds[target] = [gcc, *EQ_FLAGS, "-c", str(r.source)]
            cmds[f"driver_{target}"] = [gcc, *EQ_FLAGS, *driver, "-c", str(DRIVER)]
    return {t: [*cmd, "-o", str(r.output(t))] for t, cmd in cmds.items()}


@pytest.fixture(scope="module")
def robots(tmp_path_factory, derived_arms) -> dict[str, Robot]:
    """UR5 and Panda derived, and every compilation of both started at once (2 cores: the
    Panda M4F and armhf builds dominate, ~4 s each)."""
    out: dict[str, Robot] = {}
    running: list[tuple[Robot, str, list[str], subprocess.Popen]] = []
    try:
        for robot in sorted(ARM_FILES):
            root = tmp_path_factory.mktemp(f"cross_{robot}")
            manifest = derived_arms[robot]
            data = json.loads((manifest.folder / "manifest.json").read_text())
            r = Robot(
                robot,
                manifest.name,
                manifest.folder,
                manifest.folder / data["c_files"]["source"],
                int(data["nq"]),
                int(data["n_params"]),
                np.asarray(data["theta"], dtype=float),
                root,
            )
            assert r.theta.shape == (r.n_params,)
            out[robot] = r
            for target, cmd in _commands(r).items():
                proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
                running.append((r, target, cmd, proc))
        for r, target, cmd, proc in running:
            _, stderr = proc.communicate(timeout=300)
            r.builds[target] = Build(cmd, proc.returncode, stderr)
        return out
    finally:  # a failed robot leaves no compiler of the other behind
        for *_, proc in running:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


@pytest.fixture(params=sorted(ARM_FILES))
def robot(request, robots) -> Robot:
    """UR5 or Panda, derived and compiled."""
    return robots[request.param]


def _run(cmd: list[str], timeout: float = 120, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kw)


def _size(path: Path) -> dict[str, int]:
    """arm-none-eabi-size (Berkeley format): text, data and bss bytes."""
    proc = _run([M4F_SIZE, str(path)])
    assert proc.returncode == 0, proc.stderr
    text, data, bss = map(int, proc.stdout.splitlines()[1].split()[:3])
    return {"text": text, "data": data, "bss": bss}


def _record(tmp_path: Path, doc: dict) -> Path:
    path = tmp_path / "cross_build.json"
    path.write_text(json.dumps(doc, indent=2) + "\n")
    return path


def _m4f_link(objects: list[Path], entry: str, out: Path) -> subprocess.CompletedProcess:
    """Link for the M4F against newlib without start files and without any syscall layer."""
    cmd = [M4F_GCC, *M4F_FLAGS, "-nostartfiles", f"-Wl,-e,{entry}", f"-Wl,-Map={out}.map"]
    return _run([*cmd, *map(str, objects), "-lm", "-o", str(out)])


@needs_m4f
def test_cortex_m4f_builds_warning_free(robot, tmp_path):
    build = robot.builds["m4f"]
    build.check(f"the generated {robot.source.name} for the Cortex-M4F")
    size = _size(robot.output("m4f"))
    assert size["text"] > 0 and size["data"] == 0 and size["bss"] == 0, size
    version = _run([M4F_GCC, "-dumpversion"]).stdout.strip()
    doc = {"robot": robot.robot, "name": robot.name, "target": "cortex-m4f"}
    doc |= {"gcc": f"arm-none-eabi-gcc {version}", "flags": build.cmd[1:-4], "object": size}
    path = _record(tmp_path, doc)
    print(
        f"\n{robot.robot} M4F {OPT}: text {size['text']:,} data {size['data']} bss "
        f"{size['bss']} bytes  ({path})"
    )


@needs_newlib
def test_cortex_m4f_links_with_libm_libgcc_only(robot, tmp_path):
    """Every symbol the object needs is in newlib's libm, libgcc or libc's memory copies:
    the link has no syscall layer, and the map lists what was taken from each archive."""
    robot.builds["m4f"].check("the M4F object")
    elf = tmp_path / f"{robot.name}.elf"
    proc = _m4f_link([robot.output("m4f")], f"{robot.name}_torque", elf)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr[-5000:]
    members: dict[str, set[str]] = {}
    for archive, member in re.findall(r"/(lib\w+)\.a\(([^)]+)\)", Path(f"{elf}.map").read_text()):
        members.setdefault(archive, set()).add(member)
    assert set(members) <= {"libm", "libgcc", "libc"}, sorted(members)
    assert members.get("libc", set()) <= LIBC_ALLOWED, sorted(members["libc"])
    size = _size(elf)
    doc = {"robot": robot.robot, "name": robot.name, "target": "cortex-m4f", "image": size}
    path = _record(tmp_path, doc | {"archive_members": {a: sorted(m) for a, m in members.items()}})
    print(
        f"\n{robot.robot} M4F image (libm, libgcc, memcpy linked): text {size['text']:,} "
        f"bytes; {', '.join(f'{a} {len(m)}' for a, m in sorted(members.items()))} members "
        f"({path})"
    )


@needs_newlib
def test_cortex_m4f_link_control_malloc_fails(robot, tmp_path):
    """Control: the same link with one object calling malloc fails: newlib's allocator
    needs _sbrk, which nothing provides, so a system call cannot hide in the image."""
    robot.builds["m4f"].check("the M4F object")
    canary = tmp_path / "canary.c"
    canary.write_text("#include <stdlib.h>\nvoid *canary(void) { return malloc(8); }\n")
    obj = tmp_path / "canary.o"
    proc = _run([M4F_GCC, *M4F_FLAGS, *STRICT, OPT, "-c", str(canary), "-o", str(obj)])
    assert proc.returncode == 0, proc.stderr
    proc = _m4f_link([robot.output("m4f"), obj], f"{robot.name}_torque", tmp_path / "canary.elf")
    assert proc.returncode != 0 and "undefined reference to `_sbrk'" in proc.stderr, proc.stderr


def _trajectory(r: Robot) -> np.ndarray:
    """SAMPLES records of q, dq, v, a, r, tau (nq each) and theta (n_params), seeded: q a
    five-harmonic Fourier trajectory (|q| up to ~3 rad, so sin/cos leave [-pi/4, pi/4]) with
    its analytic dq and a = ddq; v, r and tau random; theta the manifest's scaled by a factor
    in [0.5, 2] per sample, so M(q, theta) stays positive definite."""
    rng = np.random.default_rng(SEED)
    t = np.arange(SAMPLES) / 100.0
    w = 2 * np.pi * 0.5 * np.arange(1, 6)  # rad/s of the harmonics
    ca, cb = rng.uniform(-1, 1, (2, r.nq, 5)) * 0.4
    q0 = rng.uniform(-3, 3, r.nq)
    s, c = np.sin(np.outer(t, w)), np.cos(np.outer(t, w))  # (SAMPLES, 5)
    q = q0 + s @ (ca / w).T - c @ (cb / w).T
    dq = c @ ca.T + s @ cb.T
    a = -s @ (ca * w).T + c @ (cb * w).T
    v = dq + rng.uniform(-0.5, 0.5, dq.shape)
    rr = rng.uniform(-1, 1, dq.shape)
    tau = rng.uniform(-20, 20, dq.shape)
    theta = np.outer(rng.uniform(0.5, 2.0, SAMPLES), r.theta)
    return np.hstack([q, dq, v, a, rr, tau, theta]).astype("<f8")


def _outputs(stdout: str, samples: int) -> dict[str, np.ndarray]:
    """cross_driver.c's lines: {entry point: (samples, n) float64 array}, statuses all 0."""
    lines = stdout.splitlines()
    assert lines[-1] == f"records {samples}", lines[-1:]
    by_entry: dict[str, list[str]] = {ep: [] for ep in ENTRY_POINTS}
    for k, line in enumerate(lines[:-1]):
        entry, status, bits = line.split(" ", 2)
        assert entry == ENTRY_POINTS[k % len(ENTRY_POINTS)] and status == "0", line[:200]
        by_entry[entry].append(bits.replace(" ", ""))
    out = {}
    for ep, rows in by_entry.items():
        raw = np.frombuffer(bytes.fromhex("".join(rows)), dtype=">u8")
        out[ep] = raw.astype(np.uint64).view(np.float64).reshape(samples, -1)
    return out


def _link_driver(r: Robot, target: str, exe: Path) -> list[str]:
    """The driver linked with the generated object: the command to run it."""
    for t in (target, f"driver_{target}"):
        r.builds[t].check(f"{r.name} {t} build")
    return _link([r.output(f"driver_{target}"), r.output(target)], target, exe)


def _link(objects: list[Path], target: str, exe: Path) -> list[str]:
    """Objects linked for the host or (static if it can) armhf: the command to run it."""
    objs = list(map(str, objects))
    if target == "host":
        proc = _run([CC, *objs, "-o", str(exe), "-lm"])
        assert proc.returncode == 0, proc.stderr[-5000:]
        return [str(exe)]
    static = _run([ARMHF_GCC, "-static", *objs, "-o", str(exe), "-lm"])
    if static.returncode == 0:
        return [QEMU_ARM, str(exe)]
    dynamic = _run([ARMHF_GCC, *objs, "-o", str(exe), "-lm"])
    assert dynamic.returncode == 0, static.stderr + dynamic.stderr
    return [QEMU_ARM, "-L", str(ARMHF_SYSROOT), str(exe)]


def _compare(x: np.ndarray, y: np.ndarray) -> dict[str, float | int]:
    """How y differs from x: values whose bits differ, the largest ULP distance among the
    values at least 1e-3 of the largest magnitude, the largest difference over that."""
    scale = float(np.abs(x).max())
    significant = np.abs(x) >= 1e-3 * scale
    ulps = np.abs(x.view(np.int64) - y.view(np.int64))[significant]  # same sign there
    return {
        "values": int(x.size),
        "bit_different": int(np.count_nonzero(x.view(np.uint64) != y.view(np.uint64))),
        "max_ulps_significant": int(ulps.max(initial=0)),
        "max_abs_diff": float(np.abs(x - y).max()),
        "max_diff_over_scale": float(np.abs(x - y).max() / scale),
        "scale": scale,
    }


@needs_qemu
def test_armhf_under_qemu_equals_host(robot, tmp_path):
    """The trajectory replayed by the host build and by the armhf build under qemu-arm: every
    output equal to RTOL relative (atol RTOL times the output's largest magnitude over the
    trajectory). The bits that differ are counted and recorded, against the host run as is
    and against the host run with glibc's FMA variants of sin/cos/sincos turned off
    (GLIBC_TUNABLES, NO_FMA_LIBM): the difference is libm's, not the generated code's."""
    traj = tmp_path / "trajectory.f64"
    _trajectory(robot).tofile(traj)
    runs = {"host": ("host", None), "host_no_fma_libm": ("host", NO_FMA_LIBM)}
    runs["armhf"] = ("armhf", None)
    argv = {t: _link_driver(robot, t, tmp_path / f"cross_driver_{t}") for t in ("host", "armhf")}
    results = {}
    for run, (target, tunables) in runs.items():
        env = None if tunables is None else {**os.environ, "GLIBC_TUNABLES": tunables}
        proc = _run([*argv[target], str(traj)], env=env)
        assert proc.returncode == 0 and proc.stderr == "", (
            f"{' '.join(argv[target])}: exit {proc.returncode}\n{proc.stderr[-3000:]}"
        )
        results[run] = _outputs(proc.stdout, SAMPLES)
    host, arm, plain = results["host"], results["armhf"], results["host_no_fma_libm"]
    record = {}
    for ep in ENTRY_POINTS:
        assert np.isfinite(host[ep]).all() and np.abs(host[ep]).max() > 0, ep
        record[ep] = _compare(host[ep], arm[ep])
        without = _compare(plain[ep], arm[ep])
        record[ep]["bit_different_host_no_fma_libm"] = without["bit_different"]
        atol = RTOL * record[ep]["scale"]
        np.testing.assert_allclose(arm[ep], host[ep], rtol=RTOL, atol=atol, err_msg=ep)
    doc = {"robot": robot.robot, "name": robot.name, "samples": SAMPLES, "seed": SEED}
    doc |= {"host": platform.machine(), "flags": list(EQ_FLAGS), "no_fma_libm": NO_FMA_LIBM}
    path = _record(tmp_path, doc | {"entry_points": record})
    print(
        f"\n{robot.robot}: armhf (qemu-arm) against {platform.machine()}, {SAMPLES} samples"
        f" ({path})"
    )
    for ep, rec in record.items():
        print(
            f"  {ep:20s} {rec['bit_different']:6d} of {rec['values']:6d} values differ"
            f" ({rec['bit_different_host_no_fma_libm']} with {NO_FMA_LIBM}),"
            f" max {rec['max_ulps_significant']} ulp, |diff|/scale {rec['max_diff_over_scale']:.1e}"
        )


# ------------------------------------------------------------ the generated controllers
#
# Each generated controller of CROSS_CONTROLLERS (the controllers fixture: default settings)
# built for the Cortex-M4F (PRE.c and PRE_defaults.c, warning-free, sizes recorded, linked
# against newlib without a syscall layer) and for armhf: tests/data/cross_controller.c steps
# it through CONTROLLER_STEPS records of the scenario_run reference with small errors, state
# carried along, on the host and under qemu-arm; tau and the final state must agree to RTOL.

CROSS_CONTROLLERS = [
    *(("ur5", law) for law in CONTROLLER_LAWS),
    # Panda where the time allows: its Spong and Slotine-Li files take 5-9 s each on the M4F
    # (docs/realtime.md has their sizes, measured once); these two take ~1 s.
    ("panda", "computed-torque"),
    ("panda", "pd-gravity"),
]
CONTROLLER_STEPS = 2000  # 0.5 s of the scenario's run at its 4 kHz
CONTROLLER_SEED = 20261225
ERR_Q, ERR_DQ = 1e-5, 1e-3  # rad, rad/s: |q - q_d|, |dq - dq_d| as in tests/data/rt_harness.c


@dataclass
class ControllerBuilds:
    """A generated controller compiled for each target whose tools exist."""

    robot: str
    law: str
    folder: Path
    manifest: dict
    root: Path
    builds: dict[str, Build] = field(default_factory=dict)
    steps: concurrent.futures.Future | None = None  # of _step_runs

    @property
    def prefix(self) -> str:
        return str(self.manifest["prefix"])

    @property
    def n(self) -> int:
        return int(self.manifest["model"]["n"])

    def output(self, target: str) -> Path:
        """The object of one compilation: {,defaults_,driver_}{m4f,host,armhf}."""
        return self.root / f"{self.prefix}_{target}.o"

    def check(self, *targets: str) -> None:
        for t in targets:
            self.builds[t].check(f"{self.prefix} {t} build")


def _controller_commands(c: ControllerBuilds) -> dict[str, list[str]]:
    """The compilations of c whose tools exist: its two C files per target, and the driver."""
    source, defaults = (str(c.folder / f) for f in c.manifest["c_files"])
    cmds: dict[str, list[str]] = {}
    if WHY_NO_M4F is None:
        cmds["m4f"] = [M4F_GCC, *M4F_FLAGS, *STRICT, OPT, "-c", source]
        cmds["defaults_m4f"] = [M4F_GCC, *M4F_FLAGS, *STRICT, OPT, "-c", defaults]
    if WHY_NO_QEMU is None:
        upper = c.prefix.upper()
        driver = ["-include", str(c.folder / f"{c.prefix}.h"), f"-DARMDYN_NAME={c.prefix}"]
        driver += [f"-DARMDYN_NQ={upper}_N", f"-DARMDYN_NP={upper}_P"]
        driver += [f"-DARMDYN_NSTATE={upper}_NSTATE"]
        for target, gcc in (("host", CC), ("armhf", ARMHF_GCC)):
            cmds[target] = [gcc, *EQ_FLAGS, "-c", source]
            cmds[f"defaults_{target}"] = [gcc, *EQ_FLAGS, "-c", defaults]
            cmds[f"driver_{target}"] = [gcc, *EQ_FLAGS, *driver, "-c", str(CONTROLLER_DRIVER)]
    return {t: [*cmd, "-o", str(c.output(t))] for t, cmd in cmds.items()}


def _build(cmd: list[str]) -> Build:
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    return Build(cmd, proc.returncode, proc.stderr)


@pytest.fixture(scope="module")
def controller_builds(tmp_path_factory, controllers) -> dict[tuple[str, str], ControllerBuilds]:
    """Every compilation of CROSS_CONTROLLERS on a pool of os.cpu_count() threads, the
    largest sources first (UR5's Spong M4F builds dominate, ~4 s each)."""
    out = {}
    jobs = []
    for robot, law in CROSS_CONTROLLERS:
        folder = controllers[robot, law]
        manifest = json.loads((folder / "controller.json").read_text())
        c = ControllerBuilds(
            robot, law, folder, manifest, tmp_path_factory.mktemp(f"cross_{robot}_{law}")
        )
        out[robot, law] = c
        for target, cmd in _controller_commands(c).items():
            weight = Path(cmd[cmd.index("-c") + 1]).stat().st_size * (2 if "m4f" in target else 1)
            jobs.append((weight, c, target, cmd))
    with concurrent.futures.ThreadPoolExecutor(os.cpu_count() or 2) as pool:
        running = [
            (c, target, pool.submit(_build, cmd))
            for _, c, target, cmd in sorted(jobs, key=lambda j: -j[0])
        ]
        for c, target, future in running:
            c.builds[target] = future.result()
        if WHY_NO_QEMU is None:  # the host and qemu-arm runs, two at a time too
            for c in out.values():
                c.steps = pool.submit(_step_runs, c)
            concurrent.futures.wait([c.steps for c in out.values()])
    return out


@pytest.fixture(params=CROSS_CONTROLLERS, ids=[f"{r}-{law}" for r, law in CROSS_CONTROLLERS])
def cross_ctrl(request, controller_builds) -> ControllerBuilds:
    """One generated controller of CROSS_CONTROLLERS, compiled."""
    return controller_builds[request.param]


@needs_m4f
def test_controller_cortex_m4f_builds_warning_free(cross_ctrl, tmp_path):
    c = cross_ctrl
    c.check("m4f", "defaults_m4f")
    size = _size(c.output("m4f"))
    defaults = _size(c.output("defaults_m4f"))
    assert size["text"] > 0 and size["data"] == 0 and size["bss"] == 0, size
    assert defaults["data"] == 0 and defaults["bss"] == 0, defaults  # const: all in text
    doc = {"robot": c.robot, "law": c.law, "prefix": c.prefix, "target": "cortex-m4f"}
    doc |= {"flags": c.builds["m4f"].cmd[1:-4], "object": size, "defaults_object": defaults}
    path = _record(tmp_path, doc)
    print(
        f"\n{c.prefix} M4F {OPT}: text {size['text']:,} B (+ defaults {defaults['text']:,} B)"
        f" ({path})"
    )


# newlib's libm wrappers of exp and sqrt (w_exp.o, w_sqrt.o) set errno on a range or domain
# error: they bring libc's __errno and the reentrancy struct it points into (impure.o: 1 KiB
# of .data, initialized, no system call). Allowed when a libm member is what needs them.
LIBM_ERRNO = {"lib_a-errno.o", "lib_a-impure.o"}


def _included_by(map_text: str) -> dict[str, str]:
    """The linker map's "Archive member included to satisfy reference by file (symbol)"
    section: {archive(member): the archive(member) or object that needed it}."""
    section = map_text.split("\nMemory Configuration", 1)[0]  # the map's first section
    pairs = re.findall(r"/(lib\w+\.a\([^)]+\))\n\s+(\S+) \(\w+\)", section)
    return {member: Path(by).name for member, by in pairs}


@needs_newlib
def test_controller_cortex_m4f_links_with_libm_libgcc_only(cross_ctrl, tmp_path):
    """The controller's two objects, linked from PRE_step against newlib with no syscall
    layer: what they need comes from libm, libgcc and libc's memory copies only, and from
    the errno of libm's own wrappers (LIBM_ERRNO, reached from libm members only)."""
    c = cross_ctrl
    c.check("m4f", "defaults_m4f")
    elf = tmp_path / f"{c.prefix}.elf"
    objects = [c.output("m4f"), c.output("defaults_m4f")]
    proc = _m4f_link(objects, f"{c.prefix}_step", elf)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr[-5000:]
    text = Path(f"{elf}.map").read_text()
    members: dict[str, set[str]] = {}
    for archive, member in re.findall(r"/(lib\w+)\.a\(([^)]+)\)", text):
        members.setdefault(archive, set()).add(member)
    assert set(members) <= {"libm", "libgcc", "libc"}, sorted(members)
    assert members.get("libc", set()) <= LIBC_ALLOWED | LIBM_ERRNO, sorted(members["libc"])
    by = _included_by(text)
    for member in members.get("libc", set()) & LIBM_ERRNO:
        needer = by[f"libc.a({member})"]
        assert needer.startswith(("libm.a(", "libc.a(lib_a-errno.o)")), (member, needer)
    size = _size(elf)
    doc = {"robot": c.robot, "law": c.law, "prefix": c.prefix, "image": size}
    _record(tmp_path, doc | {"archive_members": {a: sorted(m) for a, m in members.items()}})
    errno = sorted(m for m in members.get("libc", set()) & LIBM_ERRNO)
    print(
        f"\n{c.prefix} M4F image from {c.prefix}_step: text {size['text']:,} data "
        f"{size['data']:,} B{' (libm errno: ' + ', '.join(errno) + ')' if errno else ''}"
    )


def _controller_trajectory(c: ControllerBuilds) -> np.ndarray:
    """CONTROLLER_STEPS records of q, dq, q_d, dq_d, ddq_d: the controller's scenario_run
    reference q_d = c + A sin(w t + phi) at t = k dt, with its rates, and q, dq off it by
    seeded uniform errors of at most ERR_Q, ERR_DQ."""
    run = c.manifest["scenario_run"]
    (dt,) = run["dt"]
    t = np.arange(CONTROLLER_STEPS)[:, None] * dt
    A, w = np.asarray(run["traj_A"]), np.asarray(run["traj_w"])
    phase = w * t + np.asarray(run["traj_phi"])
    q_d = np.asarray(run["traj_c"]) + A * np.sin(phase)
    dq_d = A * w * np.cos(phase)
    ddq_d = -A * w**2 * np.sin(phase)
    rng = np.random.default_rng(CONTROLLER_SEED)
    q = q_d + rng.uniform(-ERR_Q, ERR_Q, q_d.shape)
    dq = dq_d + rng.uniform(-ERR_DQ, ERR_DQ, q_d.shape)
    return np.hstack([q, dq, q_d, dq_d, ddq_d]).astype("<f8")


def _controller_outputs(stdout: str, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """cross_controller.c's lines: statuses (steps,), tau (steps, n), the final state."""
    lines = stdout.splitlines()
    assert lines[-1] == f"steps {CONTROLLER_STEPS}", lines[-1:]
    state_line = lines[-2].split()
    assert state_line[0] == "state", lines[-2][:200]

    def floats(words: list[str]) -> np.ndarray:
        raw = np.frombuffer(bytes.fromhex("".join(words)), dtype=">u8")
        return raw.astype(np.uint64).view(np.float64)

    rows = [line.split() for line in lines[:-2]]
    assert all(len(r) == 1 + n for r in rows), "a line without n torques"
    status = np.array([int(r[0]) for r in rows])
    tau = floats([b for r in rows for b in r[1:]]).reshape(len(rows), n)
    return status, tau, floats(state_line[1:])


def _step_runs(c: ControllerBuilds) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The recorded trajectory stepped by the host build (as is and with NO_FMA_LIBM) and
    the armhf build under qemu-arm: {run: (statuses, tau, final state)}."""
    traj = c.root / "trajectory.f64"
    _controller_trajectory(c).tofile(traj)
    argv = {}
    for target in ("host", "armhf"):
        c.check(target, f"defaults_{target}", f"driver_{target}")
        objects = [c.output(f"{p}{target}") for p in ("driver_", "", "defaults_")]
        argv[target] = _link(objects, target, c.root / f"cross_controller_{target}")
    results = {}
    for run, target, tunables in (
        ("host", "host", None),
        ("host_no_fma_libm", "host", NO_FMA_LIBM),
        ("armhf", "armhf", None),
    ):
        env = None if tunables is None else {**os.environ, "GLIBC_TUNABLES": tunables}
        proc = _run([*argv[target], str(traj)], env=env)
        assert proc.returncode == 0 and proc.stderr == "", (
            f"{' '.join(argv[target])}: exit {proc.returncode}\n{proc.stderr[-3000:]}"
        )
        results[run] = _controller_outputs(proc.stdout, c.n)
    return results


@needs_qemu
def test_controller_armhf_under_qemu_equals_host(cross_ctrl, tmp_path):
    """The recorded trajectory stepped by the host build and by the armhf build under
    qemu-arm, from init with the default parameters (_step_runs, run by the fixture): the
    same statuses, every tau equal to RTOL of the largest |tau| of the run, the final state
    to RTOL of its largest entry; the bits that differ counted (also against the host with
    NO_FMA_LIBM) and recorded."""
    c = cross_ctrl
    assert c.steps is not None
    results = c.steps.result()
    (s_host, tau_host, x_host), (s_arm, tau_arm, x_arm) = results["host"], results["armhf"]
    assert np.isin(s_host, [0, 1]).all(), np.unique(s_host)  # OK or CLAMPED, every step
    np.testing.assert_array_equal(s_arm, s_host)
    assert np.isfinite(tau_host).all() and np.abs(tau_host).max() > 0
    record = {"tau": _compare(tau_host, tau_arm)}
    record["tau"]["bit_different_host_no_fma_libm"] = _compare(
        results["host_no_fma_libm"][1], tau_arm
    )["bit_different"]
    atol = RTOL * record["tau"]["scale"]
    np.testing.assert_allclose(tau_arm, tau_host, rtol=0, atol=atol, err_msg="tau")
    assert x_host.shape == x_arm.shape == (sum(int(s["size"]) for s in c.manifest["state"]),)
    if x_host.size:
        assert np.isfinite(x_host).all()
        record["state"] = _compare(x_host, x_arm)
        atol = RTOL * record["state"]["scale"]
        np.testing.assert_allclose(x_arm, x_host, rtol=0, atol=atol, err_msg="state")
    doc = {"robot": c.robot, "law": c.law, "prefix": c.prefix, "steps": CONTROLLER_STEPS}
    doc |= {"seed": CONTROLLER_SEED, "clamped_steps": int((s_host == 1).sum())}
    doc |= {"host": platform.machine(), "flags": list(EQ_FLAGS), "outputs": record}
    path = _record(tmp_path, doc)
    tau = record["tau"]
    print(
        f"\n{c.prefix}: armhf (qemu-arm) against {platform.machine()}, {CONTROLLER_STEPS} steps"
        f" ({doc['clamped_steps']} clamped): tau {tau['bit_different']} of {tau['values']}"
        f" differ ({tau['bit_different_host_no_fma_libm']} with {NO_FMA_LIBM}),"
        f" |diff|/scale {tau['max_diff_over_scale']:.1e} ({path})"
    )
