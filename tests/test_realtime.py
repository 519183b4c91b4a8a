"""The real-time proof of the generated C (the groundwork of issue 24's item 3).

On UR5 and Panda, derived into a temp folder, ``tests/data/rt_harness.c`` calls each of the
seven dynamics entry points 10^6 times after a warm-up, inside seccomp strict mode (any
system call but read, write, exit and sigreturn kills the process with SIGKILL) and under an
interposed allocator that counts malloc, calloc, realloc, free and the aligned allocations.
The tests assert that the process was not killed, that the count is 0 and that every call
returned 0. Two controls prove the detectors: a harness built with ``-DRT_CANARY_MALLOC``
must count the one malloc and free it makes, one built with ``-DRT_CANARY_SYSCALL`` must be
killed by SIGKILL. The generated C is compiled with ``-std=c99 -O1 -Wall -Wextra -pedantic
-Werror -fstack-usage -fcallgraph-info=su -Wstack-usage=65536``: every entry point's frame
must be static, its worst case over the call graph inside the generated file below
``STACK_LIMIT``, and the stack measured by painting (libm included) too; the numbers are
written to ``realtime.json`` in the test's tmp_path. Statically, the generated object's
undefined symbols must be math functions only (``nm -u``).

The generated controllers (``armdyn controller``, every law of CONTROLLER_LAWS on UR5 and
Panda with the default settings, the session's ``controllers`` fixture) get the same proof
from the same harness built with ``-DRT_CONTROLLER``: ``PRE_init`` once, then 10^6 steps of
``PRE_step`` under strict mode and the counting allocator, on the scenario_run reference
with small errors that change every step; every status 0 or 1, every tau finite, the state
finite and moved; both canaries; init's and step's frames static, their call-graph
bound equal to the manifest's ``"stack"``, the painted stack below the limit; the median ns
per step (timed before strict mode) recorded, not asserted. See ``docs/realtime.md``.
"""

from __future__ import annotations

import concurrent.futures
import json
import math
import os
import platform
import shutil
import struct
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from armdyn.controller import LAW_NAMES
from armdyn.controller.stack import STACK_FLAGS, callgraph, worst_case
from helpers import ARM_FILES, CONTROLLER_LAWS, DYNAMICS_ENTRY_POINTS, run_armdyn

HARNESS = Path(__file__).resolve().parent / "data" / "rt_harness.c"
ENTRY_POINTS = DYNAMICS_ENTRY_POINTS
PUBLIC = (*ENTRY_POINTS, "regressor_batch")  # the stack bound covers the batch entry too
CALLS = 1_000_000  # per entry point under strict mode: Panda's seven take ~4.5 s in all
TIMED = 100_000  # per entry point timed with clock_gettime, before strict mode
CANARY_CALLS = 1_000
STACK_LIMIT = 65536  # bytes, per entry point: the documented bound (docs/realtime.md)
PAINT_BYTES = 16384  # the harness's painted stack (PAINT_BYTES in rt_harness.c)
CFLAGS = (
    "-std=c99",
    "-O1",
    "-Wall",
    "-Wextra",
    "-pedantic",
    "-Werror",
    "-fstack-usage",
    "-fcallgraph-info=su",
    f"-Wstack-usage={STACK_LIMIT}",
)
# What the generated object may call: libm and the string functions, nothing that allocates,
# nothing that makes a system call.
MATH_ONLY = {
    *("sin", "cos", "sincos", "tan", "asin", "acos", "atan", "atan2", "sqrt", "fabs"),
    *("exp", "log", "pow", "hypot", "fmax", "fmin", "floor", "ceil", "copysign", "tanh"),
    *("memcpy", "memset", "memmove"),
    # Hardened toolchains (Ubuntu's default -fstack-protector-strong, _FORTIFY_SOURCE): the
    # checked copies, and the handler reached only from a smashed stack, which aborts anyway.
    *("__memcpy_chk", "__memset_chk", "__memmove_chk", "__stack_chk_fail"),
}
CC = shutil.which("cc")


def _cannot_run() -> str | None:
    """Why this machine cannot run the proof, or None."""
    if sys.platform != "linux" or platform.machine() != "x86_64":
        here = f"{sys.platform} {platform.machine()}"
        return f"seccomp strict mode and the SYS_exit exit are Linux x86-64 only, not {here}"
    if platform.libc_ver()[0] != "glibc":
        return "the allocation counter forwards to glibc's __libc_malloc: glibc only"
    status = Path("/proc/self/status")
    if not status.exists() or "Seccomp:" not in status.read_text():
        return "the kernel has no seccomp (no Seccomp: line in /proc/self/status)"
    if CC is None:
        return "no C compiler: cc is not installed"
    version = subprocess.run([CC, "--version"], capture_output=True, text=True, timeout=30)
    if "Free Software Foundation" not in version.stdout:
        return "the stack bound reads GCC's -fcallgraph-info: cc is not GCC"
    return None


WHY_NOT = _cannot_run()
pytestmark = pytest.mark.skipif(WHY_NOT is not None, reason=str(WHY_NOT))


@dataclass
class Built:
    """A robot derived and its generated C compiled to an object, with GCC's stack files."""

    robot: str
    name: str
    folder: Path
    obj: Path
    su: Path
    ci: Path
    theta: list[float]


@dataclass
class Run:
    """The harness's report: returncode and the lines it wrote, by first word."""

    returncode: int
    stdout: str
    stderr: str

    def lines(self, key: str) -> list[list[str]]:
        return [ln.split()[1:] for ln in self.stdout.splitlines() if ln.split()[:1] == [key]]

    def allocations(self) -> dict[str, int]:
        (fields,) = self.lines("allocations")
        kinds = zip(fields[1::2], map(int, fields[2::2]), strict=True)
        return {"total": int(fields[0]), **dict(kinds)}

    def describe(self) -> str:
        out, err = self.stdout[-3000:], self.stderr[-3000:]
        return f"exit {self.returncode}\nstdout:\n{out}\nstderr:\n{err}"


def _harness(folder: Path, name: str, objects: list[Path], out: Path, *defines: str) -> Path:
    """The harness compiled with the strict flags (for the generated NAME.h in folder) and
    linked with the generated objects."""
    obj = out.with_suffix(".o")
    compile_ = [CC, *CFLAGS, "-I", str(folder), f"-DRT_NAME={name}"]
    compile_ += [f"-DRT_UPPER={name.upper()}", *defines, "-c", str(HARNESS), "-o", str(obj)]
    for cmd in (compile_, [CC, str(obj), *map(str, objects), "-o", str(out), "-lm"]):
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0 and proc.stderr == "", proc.stderr[-5000:]
    return out


def _start(exe: Path, calls: int, timed: int, *args: str) -> subprocess.Popen:
    argv = [str(exe), str(calls), str(timed), *args]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _finish(proc: subprocess.Popen, timeout: float = 120) -> Run:
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        stdout, stderr = proc.communicate()
        pytest.fail(f"the harness did not finish in {timeout} s:\n{stdout[-3000:]}")
    run = Run(proc.returncode, stdout, stderr)
    if run.returncode == 4:
        pytest.skip(f"prctl(PR_SET_SECCOMP, SECCOMP_MODE_STRICT) is refused here: {run.stdout}")
    return run


@pytest.fixture(scope="module")
def proofs(tmp_path_factory, derived_arms) -> dict[str, tuple[Built, Run]]:
    """UR5 and Panda derived, their C compiled with the strict flags, the harness run with
    CALLS calls of each entry point under strict mode; the two robots' compilations and
    runs overlap (2 cores): the file takes ~10 s instead of ~16."""
    started: list[subprocess.Popen] = []
    compiling = {}
    try:
        for robot in sorted(ARM_FILES):
            root = tmp_path_factory.mktemp(f"rt_{robot}")
            manifest = derived_arms[robot]
            folder, name = manifest.folder, manifest.name
            data = json.loads((folder / "manifest.json").read_text())
            source = folder / data["c_files"]["source"]
            obj = root / f"{name}.o"  # GCC writes NAME.su and NAME.ci beside it
            su, ci = obj.with_suffix(".su"), obj.with_suffix(".ci")
            b = Built(robot, name, folder, obj, su, ci, data["theta"])
            cmd = [CC, *CFLAGS, "-c", str(source), "-o", str(obj)]
            started.append(subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True))
            compiling[robot] = (b, started[-1], source)
        running = {}
        for robot, (b, proc, source) in compiling.items():
            _, stderr = proc.communicate(timeout=300)
            assert proc.returncode == 0 and stderr == "", (
                f"the generated {source.name} does not build warning-free with "
                f"{' '.join(CFLAGS)}:\n{stderr[-5000:]}"
            )
            exe = _harness(b.folder, b.name, [b.obj], b.obj.parent / "rt_harness")
            started.append(_start(exe, CALLS, TIMED, *map(repr, b.theta)))
            running[robot] = (b, started[-1])
        return {robot: (b, _finish(proc)) for robot, (b, proc) in running.items()}
    finally:  # a failed or skipped robot leaves no process of the other behind
        for proc in started:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


@pytest.fixture(params=sorted(ARM_FILES))
def built(request, proofs) -> Built:
    """UR5 or Panda, derived and compiled."""
    return proofs[request.param][0]


@pytest.fixture
def proof(built, proofs) -> Run:
    """That robot's harness report."""
    return proofs[built.robot][1]


def test_no_system_call_under_seccomp_strict(proof):
    assert proof.returncode != -9, (
        "killed by SIGKILL: a system call was made under seccomp strict mode\n" + proof.describe()
    )
    assert proof.lines("seccomp"), "strict mode was not entered\n" + proof.describe()
    assert proof.returncode == 0 and proof.lines("ok"), proof.describe()


def test_no_allocation_after_warm_up(proof):
    (warm,) = proof.lines("warm-up")
    assert int(warm[1]) >= 2, "the interposed malloc/free did not count the harness's own"
    counts = proof.allocations()
    assert counts["total"] == 0, f"allocations under strict mode: {counts}\n{proof.describe()}"


def test_every_call_returned_0_and_outputs_vary(proof):
    assert proof.lines("bad-status") == [["0"]], proof.describe()
    sums = {f[0]: struct.unpack(">d", bytes.fromhex(f[3]))[0] for f in proof.lines("calls")}
    assert [f[1] for f in proof.lines("calls")] == [str(CALLS)] * len(ENTRY_POINTS)
    assert list(sums) == list(ENTRY_POINTS)
    assert all(math.isfinite(s) and s != 0.0 for s in sums.values()), sums
    assert len(set(sums.values())) == len(sums), sums


def test_generated_object_calls_nothing_but_libm(built):
    """The static side of the proof: the object's undefined symbols are math functions
    only, so no code path of the generated C can reach an allocator or a system call."""
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("nm (binutils) is not installed")
    proc = subprocess.run([nm, "-u", str(built.obj)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    undefined = {line.split()[-1] for line in proc.stdout.splitlines() if line.strip()}
    assert undefined <= MATH_ONLY, f"the generated C calls {sorted(undefined - MATH_ONLY)}"


def _static_frames(su_file: Path) -> dict[str, tuple[int, str]]:
    """GCC's -fstack-usage file: {function: (frame bytes, qualifier)}."""
    su = {}
    for line in su_file.read_text().splitlines():
        where, size, qualifier = line.split("\t")
        su[where.rsplit(":", 1)[-1]] = (int(size), qualifier)
    return su


def test_stack_is_static_and_bounded(built, proof, tmp_path):
    """Every entry point's frame is static (-fstack-usage), its worst case over the call
    graph and the stack measured by painting are below STACK_LIMIT; recorded as JSON."""
    su = _static_frames(built.su)
    frames, calls = callgraph(built.ci.read_text())
    painted = {f[0]: int(f[1]) for f in proof.lines("stack")}
    times = {f[0]: int(f[1]) / int(f[3]) for f in proof.lines("time")}
    record = {}
    for ep in PUBLIC:
        fn = f"{built.name}_{ep}"
        size, qualifier = su[fn]
        assert qualifier == "static", f"{fn}: stack {qualifier}, not static"
        assert frames[fn] == (size, qualifier)
        bound = worst_case(fn, frames, calls)  # ValueError on a recursion
        external = sorted({g for g in calls.get(fn, ()) if g not in frames})
        record[ep] = {"frame_bytes": size, "qualifier": qualifier, "bound_bytes": bound}
        record[ep]["external_calls"] = external
        if ep in painted:
            record[ep] |= {"painted_bytes": painted[ep], "ns_per_call": round(times[ep], 1)}
            assert 0 < painted[ep] < PAINT_BYTES, f"{fn}: painted stack {painted[ep]}"
        assert bound < STACK_LIMIT and record[ep].get("painted_bytes", 0) < STACK_LIMIT, record
    out = tmp_path / "realtime.json"
    doc = {"robot": built.robot, "name": built.name, "cflags": list(CFLAGS), "calls": CALLS}
    doc |= {"stack_limit_bytes": STACK_LIMIT, "allocations": proof.allocations()["total"]}
    out.write_text(json.dumps({**doc, "entry_points": record}, indent=2) + "\n")
    print(f"\n{built.robot}: {out}")
    for ep, r in record.items():
        print(
            f"  {ep:20s} frame {r['frame_bytes']:5d} B  bound {r['bound_bytes']:5d} B"
            f"  painted {r.get('painted_bytes', '-'):>5} B  {r.get('ns_per_call', '-'):>7} ns"
        )


def test_allocation_canary_is_counted(built, tmp_path):
    """Control: one malloc and one free inside the strict loop are counted, exit 1."""
    exe = _harness(
        built.folder, built.name, [built.obj], tmp_path / "rt_canary_malloc", "-DRT_CANARY_MALLOC"
    )
    run = _finish(_start(exe, CANARY_CALLS, 0, *map(repr, built.theta)))
    assert run.returncode == 1, run.describe()
    counts = run.allocations()
    assert counts["total"] == 2 and counts["malloc"] == 1 and counts["free"] == 1, counts


def test_syscall_canary_is_killed(built, tmp_path):
    """Control: one getpid system call inside the strict loop: SIGKILL, no report."""
    exe = _harness(
        built.folder, built.name, [built.obj], tmp_path / "rt_canary_syscall", "-DRT_CANARY_SYSCALL"
    )
    run = _finish(_start(exe, CANARY_CALLS, 0, *map(repr, built.theta)))
    assert run.returncode == -9, (
        "the syscall under seccomp strict was not killed\n" + run.describe()
    )
    assert run.lines("seccomp") and not run.lines("calls"), run.describe()


# ------------------------------------------------------------ the generated controller step
#
# The same harness built with -DRT_CONTROLLER runs each generated controller (controllers
# fixture: every law of CONTROLLER_LAWS on UR5 and Panda, default settings): PRE_init once,
# then STEPS steps under strict mode on the scenario_run reference with small errors.

CONTROLLER_CASES = [(robot, law) for robot in sorted(ARM_FILES) for law in CONTROLLER_LAWS]
STEPS = 1_000_000  # steps after init under strict mode: Panda's Spong laws take ~5 s each
TIMED_STEPS = 20_000  # timed before strict mode: 20 batches of 1000, the median batch kept
CONTROLLER_ENTRIES = ("init", "step")


@dataclass
class ControllerBuild:
    """One generated controller compiled with the strict flags, its harnesses run."""

    robot: str
    law: str
    folder: Path
    manifest: dict
    root: Path
    runs: dict[str, Run] = field(default_factory=dict)

    @property
    def prefix(self) -> str:
        return str(self.manifest["prefix"])

    @property
    def sources(self) -> list[Path]:
        return [self.folder / f for f in self.manifest["c_files"]]

    @property
    def objects(self) -> list[Path]:
        return [self.root / Path(f).with_suffix(".o").name for f in self.manifest["c_files"]]

    @property
    def obj(self) -> Path:
        """NAME_LAW.o, with GCC's .su and .ci beside it."""
        return self.objects[0]


def _prove_controller(c: ControllerBuild) -> ControllerBuild:
    """The controller's C compiled with CFLAGS, the harness linked with it (the proof and
    the two canaries) and run: one worker of the pool, everything in sequence."""
    assert c.sources[0].name == f"{c.prefix}.c", c.manifest["c_files"]
    for source, obj in zip(c.sources, c.objects, strict=True):
        cmd = [CC, *CFLAGS, "-c", str(source), "-o", str(obj)]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0 and proc.stderr == "", (
            f"the generated {source.name} does not build warning-free with "
            f"{' '.join(CFLAGS)}:\n{proc.stderr[-5000:]}"
        )
    for run, defines, calls, timed in (
        ("proof", (), STEPS, TIMED_STEPS),
        ("canary_malloc", ("-DRT_CANARY_MALLOC",), CANARY_CALLS, 0),
        ("canary_syscall", ("-DRT_CANARY_SYSCALL",), CANARY_CALLS, 0),
    ):
        exe = c.root / f"rt_{run}"
        _harness(c.folder, c.prefix, c.objects, exe, "-DRT_CONTROLLER", *defines)
        c.runs[run] = _finish(_start(exe, calls, timed), timeout=300)
    return c


@pytest.fixture(scope="module")
def controller_proofs(tmp_path_factory, controllers) -> dict:
    """(robot, law) -> the future of its ControllerBuild: the ten built and run on a pool
    of os.cpu_count() threads, the heaviest first (~17 s on 2 cores); a case that fails
    fails its own tests only."""
    builds = {}
    for robot, law in CONTROLLER_CASES:
        folder = controllers[robot, law]
        manifest = json.loads((folder / "controller.json").read_text())
        root = tmp_path_factory.mktemp(f"rt_{robot}_{law}")
        builds[robot, law] = ControllerBuild(robot, law, folder, manifest, root)
    heaviest = sorted(builds.values(), key=lambda b: -b.sources[0].stat().st_size)
    pool = concurrent.futures.ThreadPoolExecutor(os.cpu_count() or 2)
    try:
        futures = {(b.robot, b.law): pool.submit(_prove_controller, b) for b in heaviest}
        concurrent.futures.wait(futures.values())
        yield futures
    finally:
        pool.shutdown(cancel_futures=True)


@pytest.fixture(params=CONTROLLER_CASES, ids=[f"{r}-{law}" for r, law in CONTROLLER_CASES])
def ctrl(request, controller_proofs) -> ControllerBuild:
    """One (robot, law) controller, compiled and proved (its build's failure fails here)."""
    return controller_proofs[request.param].result()


def test_controller_step_makes_no_system_call(ctrl):
    proof = ctrl.runs["proof"]
    assert proof.returncode != -9, (
        "killed by SIGKILL: a system call was made under seccomp strict mode\n" + proof.describe()
    )
    assert proof.lines("seccomp"), "strict mode was not entered\n" + proof.describe()
    assert proof.returncode == 0 and proof.lines("ok"), proof.describe()


def test_controller_step_makes_no_allocation(ctrl):
    proof = ctrl.runs["proof"]
    (warm,) = proof.lines("warm-up")
    assert int(warm[1]) >= 2, "the interposed malloc/free did not count the harness's own"
    counts = proof.allocations()
    assert counts["total"] == 0, f"allocations under strict mode: {counts}\n{proof.describe()}"


def test_controller_steps_succeed_and_advance_the_state(ctrl):
    """Init once, then STEPS steps: every status 0 or 1, every tau finite, the state finite
    and moved by the steps (for the laws with a state), the sum of tau finite."""
    proof = ctrl.runs["proof"]
    assert proof.lines("bad-status") == [["0"]], proof.describe()
    calls = {f[0]: (int(f[1]), _bits(f[3])) for f in proof.lines("calls")}
    assert list(calls) == list(CONTROLLER_ENTRIES), proof.describe()
    assert calls["init"][0] == 1 and calls["step"][0] == STEPS, calls
    assert math.isfinite(calls["step"][1]) and calls["step"][1] != 0.0, calls
    ((steps, _, clamped, _, nonfinite_tau),) = proof.lines("steps")
    assert int(steps) == STEPS and int(nonfinite_tau) == 0, proof.describe()
    assert 0 <= int(clamped) <= STEPS
    ((nstate, _, nonfinite, _, changed, _, max_abs),) = proof.lines("state")
    assert int(nstate) == sum(int(s["size"]) for s in ctrl.manifest["state"]), proof.describe()
    assert int(nonfinite) == 0 and math.isfinite(_bits(max_abs)), proof.describe()
    if int(nstate) > 0:
        assert int(changed) > 0, f"{STEPS} steps left the state as init set it"


def _bits(hex16: str) -> float:
    return struct.unpack(">d", bytes.fromhex(hex16))[0]


def test_controller_objects_call_nothing_but_libm(ctrl):
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("nm (binutils) is not installed")
    for obj in ctrl.objects:
        proc = subprocess.run([nm, "-u", str(obj)], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, proc.stderr
        undefined = {line.split()[-1] for line in proc.stdout.splitlines() if line.strip()}
        assert undefined <= MATH_ONLY, f"{obj.name} calls {sorted(undefined - MATH_ONLY)}"


def test_controller_stack_is_bounded(ctrl, tmp_path):
    """init's and step's frames static; their worst case over the call graph,
    and the stack painted, below STACK_LIMIT; the bound equals the manifest's "stack"
    (controller/stack.py: STACK_FLAGS, a subset of CFLAGS, the rest warnings only)."""
    proof = ctrl.runs["proof"]
    su = _static_frames(ctrl.obj.with_suffix(".su"))
    frames, calls = callgraph(ctrl.obj.with_suffix(".ci").read_text())
    painted = {f[0]: int(f[1]) for f in proof.lines("stack")}
    median_ns = {f[0]: int(f[1]) / 1000 for f in proof.lines("median")}
    assert set(STACK_FLAGS) <= set(CFLAGS) and ctrl.manifest["stack_flags"] == list(STACK_FLAGS)
    record = {}
    for ep in CONTROLLER_ENTRIES:
        fn = f"{ctrl.prefix}_{ep}"
        size, qualifier = su[fn]
        assert frames[fn] == (size, qualifier)
        assert qualifier == "static", f"{fn}: stack {qualifier}, not static"
        bound = worst_case(fn, frames, calls)  # ValueError on a recursion
        record[ep] = {"frame_bytes": size, "qualifier": qualifier, "bound_bytes": bound}
        assert ctrl.manifest["stack"][fn] == record[ep], (
            f"{fn}: controller.json's stack (gcc {' '.join(STACK_FLAGS)}) is not the bound "
            f"{CC} {' '.join(CFLAGS)} gives"
        )
        record[ep]["external_calls"] = sorted({g for g in calls.get(fn, ()) if g not in frames})
        record[ep]["painted_bytes"] = painted[ep]
        assert 0 < painted[ep] < PAINT_BYTES and bound < STACK_LIMIT, (fn, record[ep])
    record["step"]["median_ns_per_step"] = median_ns["step"]
    ((_, _, clamped, _, _),) = proof.lines("steps")
    doc = {"robot": ctrl.robot, "law": ctrl.law, "prefix": ctrl.prefix, "cflags": list(CFLAGS)}
    doc |= {"steps": STEPS, "clamped_steps": int(clamped), "stack_limit_bytes": STACK_LIMIT}
    doc |= {"allocations": proof.allocations()["total"], "entry_points": record}
    out = tmp_path / "realtime.json"
    out.write_text(json.dumps(doc, indent=2) + "\n")
    init, step = record["init"], record["step"]
    print(
        f"\n{ctrl.prefix}: init frame {init['frame_bytes']} bound {init['bound_bytes']} "
        f"painted {init['painted_bytes']} B; step frame {step['frame_bytes']} "
        f"({step['qualifier']}) bound {step['bound_bytes']} painted {step['painted_bytes']} B, "
        f"{step['median_ns_per_step']:.0f} ns (median); {int(clamped):,} of {STEPS:,} steps "
        f"clamped ({out})"
    )


def test_controller_allocation_canary_is_counted(ctrl):
    """Control: one malloc and one free inside the strict step loop are counted, exit 1."""
    run = ctrl.runs["canary_malloc"]
    assert run.returncode == 1, run.describe()
    counts = run.allocations()
    assert counts["total"] == 2 and counts["malloc"] == 1 and counts["free"] == 1, counts


def test_controller_syscall_canary_is_killed(ctrl):
    """Control: one getpid system call inside the strict step loop: SIGKILL, no report."""
    run = ctrl.runs["canary_syscall"]
    assert run.returncode == -9, (
        "the syscall under seccomp strict was not killed\n" + run.describe()
    )
    steps_done = [f for f in run.lines("calls") if f[0] == "step"]
    assert run.lines("seccomp") and not steps_done, run.describe()


def test_every_law_is_proved():
    """A law added to armdyn.controller is added here too (CONTROLLER_LAWS)."""
    assert sorted(CONTROLLER_LAWS) == sorted(LAW_NAMES)


def test_controllers_fixture_writes_what_the_command_writes(controllers, derived_arms, tmp_path):
    """The controllers fixture skips the command's last step, its compile-and-load check:
    the folder is otherwise ``armdyn controller``'s, file for file (the --out path aside)."""
    robot, law = "ur5", "pd-gravity"  # the cheapest to generate
    ours, theirs = controllers[robot, law], tmp_path / "cli"
    proc = run_armdyn(
        "controller", str(derived_arms[robot].folder), "--law", law, "--out", str(theirs)
    )
    assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in ours.iterdir())
    assert names == sorted(p.name for p in theirs.iterdir())
    for name in names:
        mine = (ours / name).read_text().replace(str(ours), str(theirs))
        cli = (theirs / name).read_text()
        if name == "controller.json":
            mine_doc, cli_doc = json.loads(mine), json.loads(cli)
            del mine_doc["armdyn_output"], cli_doc["armdyn_output"]  # hashes of the banners
            assert mine_doc == cli_doc
        else:
            assert mine == cli, name
