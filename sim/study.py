"""Run scenarios and write their outputs (npz trajectories, metrics.json, figures) atomically.

The whole output folder is assembled in memory and written by
:func:`armdyn.atomic_write.write_folder` (a temporary sibling folder, renamed into place), so an
error or an interrupt leaves no half-written output; ``metrics.json`` carries armdyn's
signature and the sha256 of every other file, so that only such a folder is ever replaced.
Files are byte-for-byte reproducible: the C loop is deterministic, npz members carry a
fixed timestamp, and the PNGs carry no date; running on several cores
(:func:`sim.pool.run_many`) gives the same bytes.

The .npz files keep at most :data:`sim.config.SAVE_SAMPLES` samples of a run, the first and
the last among them, as float32 (``t`` as float64); ``full_resolution`` keeps every sample
in float64. Each metrics entry says what its .npz holds (``save_every``, ``save_samples``,
``save_dtype``). The metrics and the figures come from the runs in memory, every sample.

A run that diverges is kept: its .npz up to the divergence, its metrics entry with
``status``, the time and the diagnosed ``cause`` (:mod:`sim.diagnose`), and its curves in
the figures. The exit-code rule (:func:`exit_code`, docs/controller.md, "Divergence"): 0
when the output was written, whatever diverged; :data:`EXIT_DIVERGED` only when
``--fail-on-diverge`` was asked and a run diverged (the output is written all the same).
"""

from __future__ import annotations

import io
import json
import sys
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from ..atomic_write import write_folder
from ..derive.loader import CompiledModel, load
from ..outputs import MARKER_KEY, ensure_replaceable, output_marker
from .config import Result
from .diagnose import Diagnosis
from .errors import DivergenceError
from .metrics import MetricsDocument, RunMetrics, run_record
from .pool import Outcome, run_many, run_one
from .scenario import RunSpec, Scenario, load_scenario, resolve, runs

EXIT_DIVERGED = DivergenceError.exit_code
"""Exit code of a command asked to ``--fail-on-diverge`` when a run diverged (3)."""


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """An uncompressed .npz archive with fixed member timestamps (reproducible bytes)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as zf:
        for name, arr in arrays.items():
            member = io.BytesIO()
            np.lib.format.write_array(member, np.ascontiguousarray(arr), allow_pickle=False)
            zf.writestr(
                zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0)), member.getvalue()
            )
    return buf.getvalue()


def simulate(spec: RunSpec, in_sweep: bool) -> tuple[Result, Diagnosis | None]:
    """Runs one spec in C (for library callers; :func:`run_study` keeps every run).

    Args:
        spec: the run.
        in_sweep: True returns a diverged run with its diagnosis; False raises instead.

    Returns:
        (logs, None), or (logs up to the divergence, its diagnosis).

    Raises:
        DivergenceError: the run diverged and ``in_sweep`` is False; its message is the
            diagnosis (cause, time, the setting to change).
    """
    res, cause, _ = run_one(spec)
    if cause is not None and not in_sweep:
        raise DivergenceError(spec.config.label, cause.t, cause.message, cause)
    return res, cause


def _progress(sc: Scenario, spec: RunSpec, i: int, n: int, outcome: Outcome) -> str:
    what = "reference" if spec.sweep_value is None else f"{spec.sweep_key}={spec.sweep_value:g}"
    _, cause, wall = outcome
    state = "ok" if cause is None else f"diverged at t = {cause.t:.3f} s ({cause.cause})"
    return f"[{sc.name} {i + 1}/{n}] {spec.controller} {what}: {state} ({wall:.2f} s)"


def run_study(
    names: list[str],
    progress: TextIO | None = sys.stderr,
    figures: bool = True,
    models: Mapping[str, CompiledModel] | None = None,
    jobs: int | None = 1,
    model: str | None = None,
    full_resolution: bool = False,
) -> tuple[dict[str, bytes | str], dict[str, Any]]:
    """Runs scenarios and builds the output files in memory; diverged runs are kept.

    Args:
        names: scenario names or .json paths (``paper`` and ``all`` already expanded).
        progress: where sweep progress goes (None: silent).
        figures: also draw the PNG figures.
        models: models to use instead of loading a scenario's ``model`` folder, keyed by
            that folder as the scenario resolved it (e.g. a fresh derivation standing in for
            a stale read-only packaged folder).
        jobs: worker processes for the runs (:func:`sim.pool.run_many`; 1: in process,
            None: auto). The files do not depend on it.
        model: replaces every scenario's ``model`` (``--model``: a generated folder or a
            URDF, see :func:`sim.scenario.load_scenario`).
        full_resolution: the .npz files keep every sample in float64 (``--full-resolution``)
            instead of at most :data:`sim.config.SAVE_SAMPLES` in float32.

    Returns:
        (file name -> content, the metrics document ``{"runs": [...]}``, one entry per run
        with its ``status`` and, if it diverged, its time and ``cause``).

    Raises:
        ScenarioError: a scenario is invalid (raised before any run starts).
    """
    scenarios = [load_scenario(n, model=model) for n in names]
    models = dict(models or {})
    planned: list[tuple[Scenario, list[RunSpec]]] = []
    for sc in scenarios:
        key = sc.parsed.model
        if key not in models:
            models[key] = load(key)
        planned.append((sc, runs(sc, models[key])))
    flat = [(sc, i, len(specs), spec) for sc, specs in planned for i, spec in enumerate(specs)]

    def report(k: int, outcome: Outcome) -> None:
        sc, i, n, spec = flat[k]
        if progress is not None and sc.sweep is not None:
            print(_progress(sc, spec, i, n, outcome), file=progress, flush=True)

    outcomes = iter(run_many([f[3] for f in flat], jobs, report))
    files: dict[str, bytes | str] = {}
    records: list[RunMetrics] = []
    for sc, specs in planned:
        results: list[tuple[RunSpec, Result, dict[str, Any]]] = []
        for spec in specs:
            res, cause, _ = next(outcomes)
            record = run_record(spec, res, cause, sc.parsed.save_every, full_resolution)
            results.append((spec, res, record.to_dict()))
            records.append(record)
            files[record.file] = npz_bytes(res.arrays(record.save_every, record.save_dtype))
        if figures:
            from .plots import scenario_figures

            files.update(scenario_figures(sc, results))
    doc = MetricsDocument(tuple(records)).to_dict()
    files["metrics.json"] = json.dumps(doc, indent=2) + "\n"
    return files, doc


def diverged(doc: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The metrics entries of the runs that diverged."""
    return [e for e in doc["runs"] if e.get("status") == "diverged"]


def divergence_lines(doc: Mapping[str, Any]) -> list[str]:
    """One line per diverged run: its file stem, the time and the diagnosed cause."""
    return [
        f"  {e['file'][:-4]}: {e['cause']['cause']}: {e['cause']['message']}" for e in diverged(doc)
    ]


def exit_code(doc: Mapping[str, Any], fail_on_diverge: bool = False) -> int:
    """The exit code of a command that wrote ``doc``'s output: 0, or :data:`EXIT_DIVERGED`
    when ``fail_on_diverge`` and a run diverged. One rule for single runs and sweeps."""
    return EXIT_DIVERGED if fail_on_diverge and diverged(doc) else 0


METRICS = "metrics.json"
"""The marker file of a simulation or study folder: the metrics and armdyn's signature."""


def output_files(
    files: Mapping[str, bytes | str], doc: dict[str, Any], kind: str = "simulation"
) -> dict[str, bytes | str]:
    """The files of an output folder: ``files`` and ``metrics.json`` signed over them.

    Args:
        files: file name -> content (a ``metrics.json`` among them is replaced), e.g. from
            :func:`run_study` plus a report.
        doc: the metrics document (``{"runs": [...]}``).
        kind: ``simulation`` or ``study`` (recorded in the signature block).

    Returns:
        file name -> content, ``metrics.json`` holding ``armdyn_output`` (armdyn's signature
        and the sha256 of every other file) and then ``doc``.
    """
    out = {k: v for k, v in files.items() if k != METRICS}
    signed = {MARKER_KEY: output_marker(kind, out), **doc}
    out[METRICS] = json.dumps(signed, indent=2) + "\n"
    return out


def write_outputs(
    out: str | Path,
    files: Mapping[str, bytes | str],
    doc: dict[str, Any],
    kind: str = "simulation",
    force: bool = False,
) -> Path:
    """Writes :func:`output_files` to ``out`` all at once; returns ``out``.

    Raises:
        OutputInTheWayError: ``out`` is not missing and not a folder armdyn wrote with
            only its files (call :func:`ensure_output` before running anything).
    """
    return write_folder(out, output_files(files, doc, kind), marker=METRICS, force=force)


def ensure_output(out: str | Path, force: bool = False) -> None:
    """Refuses ``out`` before any simulation if armdyn may not replace it (see
    :func:`armdyn.outputs.ensure_replaceable`; ``force``: even with files changed since
    armdyn wrote them)."""
    ensure_replaceable(out, METRICS, force=force)


def write_study(
    names: list[str | None],
    out: str | Path,
    progress: TextIO | None = sys.stderr,
    figures: bool = True,
    jobs: int | None = 1,
    model: str | None = None,
    force: bool = False,
    full_resolution: bool = False,
) -> tuple[Path, dict[str, Any]]:
    """Runs scenarios (names as for ``--scenario``, expanded by :func:`resolve`) into ``out``.

    ``out`` is checked first (:func:`ensure_output`): nothing runs if it is in the way.
    Diverged runs are written like the others (see :func:`run_study`); ``jobs``, ``model``
    and ``full_resolution`` as there.

    Returns:
        (the output folder, the metrics document).
    """
    ensure_output(out, force)
    expanded: list[str] = []
    for n in names:
        expanded.extend(x for x in resolve(n, model) if x not in expanded)
    files, doc = run_study(
        expanded, progress, figures, jobs=jobs, model=model, full_resolution=full_resolution
    )
    return write_outputs(out, files, doc, force=force), doc
