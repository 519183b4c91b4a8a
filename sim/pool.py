"""Run many :class:`sim.scenario.RunSpec` on the local cores: a process pool, or in process.

Runs are deterministic, so the pool changes only the wall time: the outcomes come back in
the order of the specs and the files built from them are the bytes of a serial run. A
:class:`derive.loader.CompiledModel` holds ctypes handles and cannot be pickled, so a worker
gets the spec without its model and the model's folder, and loads the model itself (once
per worker; the compile cache makes that cheap). Why a pool and not a distributed engine:
docs/sweeps.md.
"""

from __future__ import annotations

import dataclasses
import functools
import multiprocessing
import os
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from ..derive.errors import ArmdynError
from ..derive.loader import load
from .config import Result
from .diagnose import Diagnosis, diagnose
from .errors import WorkerError
from .scenario import RunSpec
from .simloop import run_c

Outcome = tuple[Result, "Diagnosis | None", float]
"""(logs, the diagnosis of a diverged run or None, wall time of the run in s)."""
POOL_WORTH = 2.0
"""Serial work (s) below which ``jobs=None`` (auto) runs in process: a pool of spawned
workers takes about 1 s to start (docs/sweeps.md), so it only pays beyond this."""


def local_cores() -> int:
    """Cores this process may run on (its affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on every OS
        return max(1, os.cpu_count() or 1)


def run_one(spec: RunSpec) -> Outcome:
    """Runs one spec in C and diagnoses it if it diverged."""
    t0 = time.perf_counter()
    res = run_c(spec.config)
    cause = None if res.status == 0 else diagnose(spec.config, res)
    return res, cause, time.perf_counter() - t0


@functools.lru_cache(maxsize=8)
def _model(folder: str):
    return load(folder)


def _work(task: tuple[str, RunSpec]) -> Outcome | WorkerError:
    """A worker's job: load the model (cached per worker), run, diagnose. An ArmdynError is
    returned, not raised (its subclasses do not all survive pickling)."""
    folder, bare = task
    try:
        config = dataclasses.replace(bare.config, model=_model(folder))
        return run_one(dataclasses.replace(bare, config=config))
    except ArmdynError as err:
        return WorkerError(str(err), err.exit_code)


def _strip(spec: RunSpec) -> tuple[str, RunSpec]:
    cfg = spec.config
    bare = dataclasses.replace(cfg, model=None)  # type: ignore[arg-type]  # _work loads it
    return str(cfg.model.folder), dataclasses.replace(spec, config=bare)


def run_many(
    specs: Sequence[RunSpec],
    jobs: int | None = 1,
    each: Callable[[int, Outcome], None] | None = None,
) -> list[Outcome]:
    """Runs specs, on ``jobs`` processes.

    Args:
        specs: the runs.
        jobs: worker processes (at most one per spec is started; 1 or a single spec: all
            in this process), or None (auto): the first run in process, and the others on
            :func:`local_cores` workers only if they would take more than
            :data:`POOL_WORTH` seconds in process, judged by the first run's time.
        each: called with (index, outcome) as each run finishes, in the order of ``specs``
            (e.g. to print progress).

    Returns:
        The outcomes, in the order of ``specs``; they do not depend on ``jobs``.

    Raises:
        ArmdynError: a run's configuration was refused (the first such error, by spec order).
        WorkerError: a worker process died (e.g. out of memory).
    """
    outcomes: list[Outcome] = []

    def keep(outcome: Outcome | WorkerError) -> None:
        if isinstance(outcome, WorkerError):
            raise outcome
        outcomes.append(outcome)
        if each is not None:
            each(len(outcomes) - 1, outcome)

    rest: Sequence[RunSpec] = specs
    if jobs is None and specs:
        keep(run_one(specs[0]))
        rest = specs[1:]
        jobs = local_cores() if outcomes[0][2] * len(rest) > POOL_WORTH else 1
    for outcome in _outcomes(rest, 1 if jobs is None else jobs):
        keep(outcome)
    return outcomes


def _outcomes(specs: Sequence[RunSpec], jobs: int) -> Iterator[Outcome | WorkerError]:
    jobs = max(1, min(int(jobs), len(specs)))
    if jobs == 1:
        yield from map(run_one, specs)
        return
    # spawn: a fresh interpreter per worker (forking a process that holds BLAS threads and
    # loaded libraries is not safe); its start-up cost is measured in docs/sweeps.md
    ctx = multiprocessing.get_context("spawn")
    chunk = max(1, len(specs) // (4 * jobs))
    try:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            yield from pool.map(_work, map(_strip, specs), chunksize=chunk)
    except BrokenProcessPool as err:
        raise WorkerError(
            "a simulation worker process died (out of memory or killed); "
            "run again with --jobs 1 to see the run that fails",
            2,
        ) from err
