"""The generated controller step against the same law written with Pinocchio's C++.

Usage (prerequisites in benchmarks/README.md):

    python benchmarks/bench_controller.py [--robots ur5 panda] [--repeat 2] [--callgrind]
        [--tail-calls 1000000] [--tail-loads none,other-core,same-core,same-core-fifo]
        [--no-tail] [--json FILE]

For each robot (example-robot-data's UR5 and Panda, standard parameters, derived into a
temporary folder), ``armdyn controller FOLDER --law LAW`` writes every law (the robot-aware
``any-arm`` settings, and for every law with a K_D the paper's structure: a scenario
extending ``any-arm`` with a constant, diagonal K_D and no layer guard, :data:`PAPER`); each
controller's ``PRE.c`` and ``PRE_defaults.c`` are compiled twice through armdyn's compile
cache, as a user's build would (``cc -std=c99 -O2 -fPIC -shared``: :data:`USER_FLAGS`) and as
the Python loader does (``controller.loader.FLAGS``, ``-O1``), and so is the model's library
(``loader.compile_library`` with ``-O2`` appended, and as it is). Then, in one process
(``controller_bench.cpp``, the kernels in alternating blocks of ``bench_timing.h``, on the
16 seeded input sets of ``bench_kernels.h``), ``--repeat`` runs:

- the computed-torque step ``PRE_step`` against ``pinocchio_ct``: τ = rnea(q, q̇, q̈_d − 2 Λ ė −
  Λ² e), clamped to the same limits, Λ and the limits the controller's defaults;
- one simulation period, the step then the plant's q̈ by ``NAME_forward_dynamics``, against
  ``pinocchio_ct`` then ``aba``;
- every law's step, as a multiple of ``NAME_torque`` (and of ``rnea``) in the same run;

and, before timing, a check that the generated τ and q̈ equal Pinocchio's on every input set.
The reference of set s is q_d = q − E r, q̇_d = q̇ − D v, q̈_d = a with E = 1/max(Λ)² and
D = 1/max(Λ) (so Λ² e and 2 Λ ė are at most 1 and 2 rad/s²: a loop that tracks, torques
inside the limits). A ratio is the fastest block of one kernel over the fastest block of
the other, per run (``timing.HEADLINE``).

Tail latency (``--tail-calls`` steps of each law at -O2 and of the references, each call
timed by itself with ``clock_gettime(CLOCK_MONOTONIC)``, the vDSO on the TSC here; kernel
after kernel, each after 10⁴ warm-up calls), the driver pinned to one CPU
(``sched_setaffinity``), under each ``--tail-loads``: ``none`` (no load of ours),
``other-core`` (a load process pinned to the other CPU), ``same-core`` (pinned to the
driver's CPU, both ``SCHED_OTHER``: the kernel time-slices them), ``same-core-fifo`` (the
same, the driver ``SCHED_FIFO`` priority 50, as a real-time control thread would run). The
load is :data:`LOAD`, a Python loop streaming over 64 MiB (the L3 is 32 MiB), started and
stopped here. After every 100 ms of calls the driver sleeps 10 ms, untimed (a control loop
sleeps between periods; a ``SCHED_FIFO`` spinner is throttled 50 ms a second). The guest's
interrupts on the driver's CPU are counted around each run (``/proc/interrupts``). Ratios
only: the times are of this machine (docs/performance.md, "Generated controllers against
Pinocchio").
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from armdyn.controller.loader import FLAGS as LOADER_FLAGS  # noqa: E402
from armdyn.derive.cache import compile_cached  # noqa: E402
from armdyn.derive.errors import ArmdynError  # noqa: E402
from benchmarks.build import BENCH_DIR, _build, cxx_compiler  # noqa: E402
from benchmarks.callgrind import instructions_per_call  # noqa: E402
from benchmarks.cxx_config import APT_HINT, pinocchio_cxx_config, version_header  # noqa: E402
from benchmarks.errors import HarnessError  # noqa: E402
from benchmarks.generated import GeneratedCode, load_generated, shipped_library  # noqa: E402
from benchmarks.kernels import Kernel, entry_point_kernel  # noqa: E402
from benchmarks.machine import machine_line  # noqa: E402
from benchmarks.timing import (  # noqa: E402
    DEFAULT_BLOCK_MS,
    DEFAULT_BLOCKS,
    HEADLINE,
    kernel_stats,
    run_driver,
    time_runs,
    timing_options,
)

ROBOTS = {"ur5": "ur5_robot.urdf", "panda": "panda.urdf"}
DRIVER = BENCH_DIR / "controller_bench.cpp"
DRIVER_OPT = ("-O3", "-DNDEBUG")
USER_FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared")
"""What a user's build of the generated controller likely is (``cc -O2``)."""
LEVELS: dict[str, tuple[str, ...]] = {"o2": USER_FLAGS, "o1": tuple(LOADER_FLAGS)}
"""The controller libraries' flags: a user's ``-O2`` and the Python loader's ``-O1``."""
MODEL_FLAGS: dict[str, tuple[str, ...]] = {"o2": ("-O2",), "o1": ()}
"""Appended to the model library's loader flags (``-O1``) for each level."""
PAPER = {"extends": "any-arm", "kd_form": "effective-inertia", "layer_guard": False}
"""The paper's structure: a constant (diagonal) K_D and no layer guard, the rest any-arm."""
LOAD = (
    "b = bytearray(64 << 20)\nz = bytes(len(range(0, len(b), 64)))\nwhile True:\n    b[::64] = z\n"
)
"""The load process: one byte written per 64-byte line over 64 MiB, forever."""
TAIL_LOADS = ("none", "other-core", "same-core", "same-core-fifo")
FIFO_PRIORITY = 50


@dataclass(frozen=True)
class Law:
    """One generated controller: its kernel label, the law and the settings' structure."""

    label: str
    law: str
    structure: str  # "any-arm" (the defaults) or "paper" (PAPER)


LAWS = (
    Law("ct", "computed-torque", "any-arm"),
    Law("fixed", "fixed", "any-arm"),
    Law("fixed_paper", "fixed", "paper"),
    Law("fuzzy", "fuzzy", "any-arm"),
    Law("fuzzy_paper", "fuzzy", "paper"),
    Law("slotine", "slotine-li", "any-arm"),
    Law("slotine_paper", "slotine-li", "paper"),
    Law("pdg", "pd-gravity", "any-arm"),
    Law("pdg_paper", "pd-gravity", "paper"),
)
"""Computed torque has no K_D: its one structure."""


def _structure(recorded: dict[str, Any], law: Law) -> str:
    """A controller's structure as its manifest records it."""
    if law.law == "computed-torque":
        return "-"
    kd = "Kd + kd_mass M0(q)" if recorded["kd_form"] == "mass" else "constant"
    guard = ", layer guard" if recorded["layer_guard"] else ""
    return f"{law.structure}: K_D {kd}{guard}"


@dataclass(frozen=True)
class Controller:
    """A generated controller folder: its prefix, C files and default parameters."""

    law: Law
    folder: Path
    prefix: str
    c_files: tuple[str, ...]
    defaults: dict[str, Any]
    structure: dict[str, Any]


def generate(folder: Path, out: Path, laws: Sequence[Law] = LAWS) -> dict[str, Controller]:
    """``armdyn controller FOLDER --law LAW`` for every law (two at a time, new processes)."""
    paper = out / "paper-structure.json"
    paper.write_text(json.dumps(PAPER) + "\n")

    def one(law: Law) -> Controller:
        dest = out / law.label
        cmd = [sys.executable, "-m", "armdyn.cli", "controller", str(folder)]
        cmd += ["--law", law.law, "--out", str(dest)]
        if law.structure == "paper":
            cmd += ["--scenario", str(paper)]
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            last = (proc.stderr.strip().splitlines() or [f"exit {proc.returncode}"])[-1]
            raise HarnessError(f"armdyn controller --law {law.law} failed: {last}")
        doc = json.loads((dest / "controller.json").read_text())
        return Controller(
            law,
            dest,
            doc["prefix"],
            tuple(doc["c_files"]),
            doc["defaults"],
            doc["structure"],
        )

    with ThreadPoolExecutor(max_workers=max(1, min(2, os.cpu_count() or 1))) as pool:
        return {c.law.label: c for c in pool.map(one, laws)}


def controller_library(c: Controller, flags: Sequence[str]) -> Path:
    """``PRE.c`` and ``PRE_defaults.c`` as one shared library (armdyn's compile cache); with
    the loader's flags, the entry ``controller.load`` opens."""
    try:
        return compile_cached(
            [c.folder / s for s in c.c_files],
            [c.folder / f"{c.prefix}.h"],
            c.folder,
            f"lib{c.prefix}.so",
            tuple(flags),
            c.folder,
            "the generated controller does not compile",
        )
    except ArmdynError as exc:
        raise HarnessError(f"compiling {c.folder}: {exc}") from exc


def driver(opt: Sequence[str] = DRIVER_OPT) -> Path:
    """``controller_bench.cpp`` against the pin wheel, as ``build.pinocchio_driver`` builds
    ``pinocchio_bench.cpp`` (cached; the first build takes about a minute and a half)."""
    cfg = pinocchio_cxx_config()
    flags = (*opt, *cfg.flags(), "-Wl,--no-as-needed", *cfg.link_flags(), "-ldl")
    return _build(
        [DRIVER],
        "controller_bench",
        flags,
        cxx_compiler(),
        f"install g++ or set $CXX; for Eigen and urdfdom: `{APT_HINT}`",
        extra_headers=[version_header(cfg)],
    )


def _csv(values: Sequence[Any]) -> str:
    return ",".join(repr(float(v)) for v in values)


def _library_argv(k: Kernel) -> list[str]:
    """A library kernel as the drivers' options (``kernels.plan_argv``'s form)."""
    return [
        "--library",
        str(k.library),
        "--kernel",
        k.label,
        k.symbol,
        ",".join(k.inputs),
        ",".join(str(n) for n in k.outputs),
    ]


@dataclass(frozen=True)
class Plan:
    """A robot's driver command: the sizes, the references' settings and every kernel, in
    the order they alternate (``labels``)."""

    base: tuple[str, ...]
    kernels: tuple[tuple[str, tuple[str, ...]], ...]  # (label, its options)

    @property
    def labels(self) -> list[str]:
        return [label for label, _ in self.kernels]

    def command(self, labels: Sequence[str] | None = None) -> list[str]:
        chosen = self.labels if labels is None else list(labels)
        opts = dict(self.kernels)
        return [*self.base, *(a for label in chosen for a in opts[label])]


def plan(
    exe: Path,
    urdf: Path,
    gen: GeneratedCode,
    ctrls: dict[str, Controller],
    levels: Sequence[str] = ("o2", "o1"),
) -> Plan:
    """Every kernel of one robot: Pinocchio's four, then per level (a user's -O2, the loader's
    -O1) NAME_torque, NAME_forward_dynamics, the computed-torque period and every law's step."""
    ct = ctrls["ct"].defaults
    lam = [float(x) for x in ct["Lam"]]
    tau_max = [float(x) for x in ct["tau_max"]]  # "inf" where the URDF gives no effort
    big = max(abs(x) for x in lam) or 1.0
    base = (
        str(exe),
        str(urdf),
        "--nv",
        str(gen.nv),
        "--nq",
        str(gen.nq),
        "--np",
        str(gen.n_params),
        "--theta",
        _csv(gen.theta),
        "--lam",
        _csv(lam),
        "--tau-max",
        _csv(tau_max),
        "--error-scale",
        repr(1.0 / big**2),
        "--rate-scale",
        repr(1.0 / big),
    )
    kernels: list[tuple[str, tuple[str, ...]]] = [
        (label, ("--pinocchio", label))
        for label in ("pinocchio_rnea", "pinocchio_aba", "pinocchio_ct", "pinocchio_ct_period")
    ]
    for level in levels:
        model_lib = shipped_library(gen, MODEL_FLAGS[level])
        for key in ("torque", "forward_dynamics"):
            k = entry_point_kernel(gen, key, model_lib)
            k = Kernel(f"{key}_{level}", k.name, k.shape, k.library, k.symbol, k.inputs, k.outputs)
            kernels.append((k.label, tuple(_library_argv(k))))
        for c in ctrls.values():
            lib = str(controller_library(c, LEVELS[level]))
            label = f"{c.law.label}_{level}"
            kernels.append((label, ("--controller", label, lib, c.prefix)))
            if c.law.label == "ct":
                fd = (str(model_lib), f"{gen.name}_forward_dynamics")
                period = f"ct_period_{level}"
                kernels.append((period, ("--period", period, lib, c.prefix, *fd)))
    return Plan(base, tuple(kernels))


CHECKS = (("ct", "pinocchio_ct"), ("ct_period", "pinocchio_ct_period"))


def check(p: Plan, levels: Sequence[str]) -> list[dict[str, Any]]:
    """The generated computed-torque τ and period q̈ against Pinocchio's, on every input set;
    raises when they differ by more than 1e-9 of the largest entry."""
    argv = [a for lvl in levels for x, y in CHECKS for a in ("--check", f"{x}_{lvl}", y)]
    res = run_driver([*p.command(), *argv], "controller_bench --check")
    for c in res["checks"]:
        if not c["max_abs"] <= 1e-9 * max(1.0, c["max_abs_b"]):
            raise HarnessError(f"{c['a']} differs from {c['b']} by {c['max_abs']:.3g}")
    return res["checks"]


def _stats(runs: Sequence[dict[str, Any]], labels: Sequence[str]) -> dict[str, Any]:
    return {label: kernel_stats(runs, label) for label in labels}


def blocks(p: Plan, repeat: int, n_blocks: int, block_ms: float, seed: int) -> dict[str, Any]:
    """``repeat`` runs of every kernel in alternating blocks; the statistics of each run and
    of all of them."""
    runs = time_runs(
        [*p.command(), *timing_options(n_blocks, block_ms, seed)], repeat, "controller_bench"
    )
    return {
        "per_run": [_stats([r], p.labels) for r in runs],
        "pooled": _stats(runs, p.labels),
        "runs": runs,
    }


@contextlib.contextmanager
def load_process(cpu: int | None) -> Iterator[subprocess.Popen[bytes] | None]:
    """:data:`LOAD` in a new Python process pinned to ``cpu`` (None: no load), running
    inside the block, stopped (by its pid) after it."""
    if cpu is None:
        yield None
        return
    proc = subprocess.Popen(
        [sys.executable, "-c", LOAD],
        preexec_fn=lambda: os.sched_setaffinity(0, {cpu}),  # noqa: PLW1509
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        time.sleep(0.5)  # its buffer allocated and streaming
        if proc.poll() is not None:
            raise HarnessError(f"the load process exited with {proc.returncode}")
        yield proc
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def tail_cpus() -> tuple[int, int | None]:
    """The driver's CPU (the last this process may use) and another one, if any."""
    cpus = sorted(os.sched_getaffinity(0))
    return cpus[-1], (cpus[0] if len(cpus) > 1 else None)


def tail(p: Plan, labels: Sequence[str], calls: int, load: str, seed: int) -> dict[str, Any]:
    """One tail run of ``labels`` under ``load`` (:data:`TAIL_LOADS`)."""
    cpu, other = tail_cpus()
    if load == "other-core" and other is None:
        raise HarnessError("other-core needs two CPUs")
    where = {"none": None, "other-core": other, "same-core": cpu, "same-core-fifo": cpu}[load]
    argv = [*p.command(labels), "--tail", str(calls), "--cpu", str(cpu), "--seed", str(seed)]
    if load == "same-core-fifo":
        argv += ["--fifo", str(FIFO_PRIORITY)]
    with load_process(where):
        before, t0 = interrupts(cpu), time.monotonic()
        res = run_driver(argv, f"controller_bench --tail ({load})")
        seconds, after = time.monotonic() - t0, interrupts(cpu)
    res["load"] = load
    res["load_cpu"] = where
    res["seconds"] = seconds
    res["interrupts"] = {k: n - before[k] for k, n in after.items() if n > before.get(k, n)}
    return res


def interrupts(cpu: int) -> dict[str, int]:
    """The guest's interrupt counters of ``cpu`` (``/proc/interrupts``; empty elsewhere)."""
    try:
        lines = Path("/proc/interrupts").read_text().splitlines()
    except OSError:
        return {}
    out = {}
    for line in lines[1:]:
        parts = line.split()
        if len(parts) > cpu + 1 and all(x.isdigit() for x in parts[1 : cpu + 2]):
            out[parts[0].rstrip(":")] = int(parts[cpu + 1])
    return out


def tail_labels(labels: Sequence[str]) -> list[str]:
    """Every law at -O2, the period, and the references (NAME_torque, rnea, Pinocchio's CT)."""
    laws = [f"{law.label}_o2" for law in LAWS if f"{law.label}_o2" in labels]
    refs = ["ct_period_o2", "torque_o2", "pinocchio_rnea", "pinocchio_ct"]
    return laws + [r for r in refs if r in labels]


def _ratio(stats: dict[str, Any], a: str, b: str, key: str = HEADLINE) -> float:
    return stats[a][key] / stats[b][key]


def _runs_text(r: dict[str, Any], a: str, b: str) -> str:
    return " / ".join(f"{_ratio(s, a, b):.3f}×" for s in r["per_run"])


BARS = {
    "ct": ("ct", "pinocchio_ct", 0.4),
    "period": ("ct_period", "pinocchio_ct_period", 0.25),
}


def tables(results: dict[str, Any], repeat: int, levels: Sequence[str]) -> str:
    """The markdown tables of a run (docs/performance.md, "Generated controllers")."""
    lines = [
        f"Measured {machine_line()}. Driver `controller_bench` (`c++ -O3 -DNDEBUG`, Pinocchio "
        "from its wheel); generated C as a user's `cc -std=c99 -O2 -fPIC -shared` (-O2) and as "
        "the Python loader's `-O1`, called through pointers; one process per robot, every "
        f"kernel in alternating blocks, {repeat} runs; ns: the fastest block of all runs; "
        "ratios: the fastest block over the fastest block, each run.",
        "",
        "| robot | armdyn | Pinocchio | flags | armdyn ns | Pinocchio ns | ratio per run | bar |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for robot, r in results.items():
        b = r["blocks"]
        for key, (mine, pin, bar) in BARS.items():
            for level in levels:
                a = f"{mine}_{level}"
                best = _ratio(b["pooled"], a, pin)
                verdict = (
                    f"≤ {bar}× ({'met' if best <= bar else 'missed'})" if level == "o2" else "-"
                )
                what = "CT step" if key == "ct" else "CT step + NAME_forward_dynamics"
                peer = "rnea CT law" if key == "ct" else "rnea CT law + aba"
                lines.append(
                    f"| {robot} | {what} | {peer} | -O{level[1:]} | "
                    f"{b['pooled'][a][HEADLINE]:.0f} | {b['pooled'][pin][HEADLINE]:.0f} | "
                    f"{_runs_text(b, a, pin)} | {verdict} |"
                )
        for key, pin in (("torque", "pinocchio_rnea"), ("forward_dynamics", "pinocchio_aba")):
            a = f"{key}_o2"
            lines.append(
                f"| {robot} | NAME_{key} | {pin.removeprefix('pinocchio_')} | -O2 | "
                f"{b['pooled'][a][HEADLINE]:.0f} | {b['pooled'][pin][HEADLINE]:.0f} | "
                f"{_runs_text(b, a, pin)} | - |"
            )
    lines += [
        "",
        "| robot | law | structure | ns -O2 | × NAME_torque per run | × rnea | ns -O1 | "
        "-O1 / -O2 | instr -O2 |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for robot, r in results.items():
        pooled = r["blocks"]["pooled"]
        instr = r.get("instructions") or {}
        for law in LAWS:
            a = f"{law.label}_o2"
            if a not in pooled:
                continue
            structure = _structure(r["structures"][law.label], law)
            o1 = f"{law.label}_o1"
            n_instr = instr.get(a)
            lines.append(
                f"| {robot} | {law.law} | {structure} | {pooled[a][HEADLINE]:.0f} | "
                f"{_runs_text(r['blocks'], a, 'torque_o2')} | "
                f"{_ratio(pooled, a, 'pinocchio_rnea'):.2f}× | "
                + (
                    f"{pooled[o1][HEADLINE]:.0f} | {_ratio(pooled, o1, a):.2f}× | "
                    if o1 in pooled
                    else "- | - | "
                )
                + (f"{n_instr:,.0f} |" if n_instr else "- |")
            )
        if instr.get("torque_o2"):
            lines.append(
                f"| {robot} | (NAME_torque) | - | {pooled['torque_o2'][HEADLINE]:.0f} | 1 | "
                f"{_ratio(pooled, 'torque_o2', 'pinocchio_rnea'):.2f}× | - | - | "
                f"{instr['torque_o2']:,.0f} |"
            )
    if any(r.get("tail") for r in results.values()):
        lines += ["", *tail_table(results)]
    return "\n".join(lines)


def tail_table(results: dict[str, Any]) -> list[str]:
    """Per robot, load and kernel the tail statistics of each run (``a / b``)."""
    lines = [
        "Tail: each call timed by itself (`clock_gettime(CLOCK_MONOTONIC)`, vDSO on the TSC; "
        "`floor`: an empty timed region), ns; the driver pinned to one CPU; each run's number, "
        "`/`-separated. `slow/s`: calls slower than 3× p50 per second of calls; `irq/s`: the "
        "guest's interrupts on the driver's CPU per second of the run (`/proc/interrupts`).",
        "",
        "| robot | load | kernel | p50 | p99.9 | p99.99 | max | p99.99/p50 | max/p50 | slow/s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for robot, r in results.items():
        by_load: dict[str, list[dict[str, Any]]] = {}
        for t in r.get("tail", []):
            by_load.setdefault(t["load"], []).append(t)
        for load, runs in by_load.items():
            irq = " / ".join(
                f"{sum(t['interrupts'].values()) / t['seconds']:.0f}" if t.get("seconds") else "?"
                for t in runs
            )
            policy = runs[0]["policy"]
            lines.append(f"| {robot} | {load} ({policy}, irq/s {irq}) | | | | | | | | |")
            for label in ["floor", *runs[0]["kernels"]]:
                ks = [t["clock_floor"] if label == "floor" else t["kernels"][label] for t in runs]
                cells = [" / ".join(_cell(k, what) for k in ks) for what in _TAIL_CELLS]
                lines.append(f"| {robot} | {load} | {label} | {' | '.join(cells)} |")
    return lines


_TAIL_CELLS = ("p50", "p99_9", "p99_99", "max", "p99_99/p50", "max/p50", "slow/s")


def _cell(k: dict[str, Any], what: str) -> str:
    """One statistic of a kernel's tail run, as the tail table prints it."""
    if what == "slow/s":
        return f"{_spike_rate(k):.0f}"
    if "/" in what:
        a, b = what.split("/")
        return f"{k[a] / k[b]:.1f}" if a == "p99_99" else f"{k[a] / k[b]:.0f}"
    return str(k[what])


def _spike_rate(k: dict[str, Any]) -> float:
    """Calls slower than 3× the median, per second of calls: an interrupt or a preemption
    hits a call at a rate per unit of time, whatever the call."""
    return k["over_3x_p50"] / (k["calls"] * k["mean"] * 1e-9)


def _load_average() -> str:
    try:
        return f"{os.getloadavg()[0]:.1f}"
    except OSError:
        return "?"


def run_robot(
    robot: str, tmp: Path, args: argparse.Namespace, exe: Path, levels: Sequence[str]
) -> dict[str, Any]:
    """Derive, generate, build, check and time one robot."""
    from armdyn.derive.pipeline import derive
    from armdyn.sim.models import example_robot_urdf

    urdf = example_robot_urdf(ROBOTS[robot])
    if urdf is None:
        raise HarnessError(f"example-robot-data has no {ROBOTS[robot]}")
    folder = derive(urdf, out=tmp / robot / "gen").folder
    gen = load_generated(folder)
    ctrls = generate(folder, tmp / robot)
    p = plan(exe, urdf, gen, ctrls, levels)
    out: dict[str, Any] = {
        "urdf": str(urdf),
        "nv": gen.nv,
        "n_params": gen.n_params,
        "structures": {c.law.label: c.structure for c in ctrls.values()},
        "command": p.command(),
        "load_average": [_load_average()],
    }
    out["checks"] = check(p, levels)
    print(f"{robot}: checks passed; timing {len(p.labels)} kernels", file=sys.stderr)
    out["blocks"] = blocks(p, args.repeat, args.blocks, args.block_ms, args.seed)
    if args.callgrind:
        counts = instructions_per_call([*p.command(), "--seed", str(args.seed)], p.labels)
        out["instructions"] = {k: v["instructions_per_call"] for k, v in counts.items()}
    out["tail"] = []
    if not args.no_tail:
        labels = tail_labels(p.labels)
        for _ in range(args.tail_repeat):
            for load in args.tail_loads.split(","):
                print(f"{robot}: tail, load {load}", file=sys.stderr)
                out["tail"].append(tail(p, labels, args.tail_calls, load, args.seed))
    out["load_average"].append(_load_average())
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=list(ROBOTS), choices=sorted(ROBOTS))
    parser.add_argument("--repeat", type=int, default=2, help="block-timing runs (default 2)")
    parser.add_argument("--blocks", type=int, default=DEFAULT_BLOCKS)
    parser.add_argument("--block-ms", type=float, default=DEFAULT_BLOCK_MS)
    parser.add_argument("--seed", type=int, default=42)
    parser.add_argument("--levels", default="o2,o1", help="library flags: o2 (a user's), o1")
    parser.add_argument("--callgrind", action="store_true", help="also count instructions")
    parser.add_argument("--no-tail", action="store_true")
    parser.add_argument("--tail-calls", type=int, default=1_000_000)
    parser.add_argument("--tail-repeat", type=int, default=2, help="tail runs per load")
    parser.add_argument("--tail-loads", default=",".join(TAIL_LOADS))
    parser.add_argument("--json", type=Path, help="also write the results to this file")
    args = parser.parse_args(argv)
    levels = args.levels.split(",")
    if "o2" not in levels or not set(levels) <= set(LEVELS):
        parser.error("--levels: o2, optionally with o1")
    bad = set(args.tail_loads.split(",")) - set(TAIL_LOADS)
    if bad:
        parser.error(f"--tail-loads: {sorted(bad)[0]} is not one of {', '.join(TAIL_LOADS)}")
    try:
        exe = driver()
        results = {}
        with tempfile.TemporaryDirectory(prefix="armdyn-bench-controller-") as tmp:
            for robot in args.robots:
                results[robot] = run_robot(robot, Path(tmp), args, exe, levels)
    except HarnessError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    if args.json:
        meta = {"date": str(datetime.date.today()), "machine": machine_line()}
        args.json.write_text(json.dumps({"meta": meta, **results}, indent=1) + "\n")
    print(tables(results, args.repeat, levels))
    for robot, r in results.items():
        avg = statistics.fmean(float(x) for x in r["load_average"] if x != "?") if r else 0
        print(f"{robot}: load average (1 min) {' -> '.join(r['load_average'])} ({avg:.1f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
