"""Run scenarios and write their outputs (npz trajectories, metrics.json, figures) atomically.

The whole output folder is assembled in memory and written by
:func:`derive.atomic.write_folder` (a temporary sibling folder, renamed into place), so an
error or an interrupt leaves no half-written output; ``metrics.json`` carries armdyn's
signature and the sha256 of every other file, so that only such a folder is ever replaced.
Files are byte-for-byte reproducible: the C loop is deterministic, npz members carry a
fixed timestamp, and the PNGs carry no date.
"""

from __future__ import annotations

import io
import json
import sys
import time
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from ..derive.atomic import MARKER_KEY, ensure_replaceable, output_marker, write_folder
from ..derive.loader import CompiledModel, load
from .config import STATUS, Result
from .errors import DivergenceError
from .metrics import run_metrics
from .scenario import RunSpec, Scenario, load_scenario, resolve, runs
from .simloop import run_c

DIVERGENCE_HINT = ("lower L (rho_hat grows until the robust gain rho_hat^2/eps is too high "
                   "for the sampled loop), raise eps_min, or shorten dt")


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """An uncompressed .npz archive with fixed member timestamps (reproducible bytes)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as zf:
        for name, arr in arrays.items():
            member = io.BytesIO()
            np.lib.format.write_array(member, np.ascontiguousarray(arr), allow_pickle=False)
            zf.writestr(zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0)),
                        member.getvalue())
    return buf.getvalue()


def simulate(spec: RunSpec, in_sweep: bool) -> tuple[Result, float | None]:
    """Runs one spec in C.

    Returns:
        (logs, None) or, for a sweep run that diverged, (logs up to it, time of divergence).

    Raises:
        DivergenceError: a run outside a sweep diverged.
    """
    res = run_c(spec.config)
    if res.status == 0:
        return res, None
    t = float(res.t[-1])
    if not in_sweep:
        raise DivergenceError(spec.config.label, t, f"{STATUS.get(res.status, 'failed')}; "
                              f"{DIVERGENCE_HINT}")
    return res, t


def run_study(names: list[str], progress: TextIO | None = sys.stderr,
              figures: bool = True, models: Mapping[str, CompiledModel] | None = None,
              ) -> tuple[dict[str, bytes | str], dict[str, Any]]:
    """Runs scenarios and builds the output files in memory.

    Args:
        names: scenario names or .json paths (``paper`` and ``all`` already expanded).
        progress: where sweep progress goes (None: silent).
        figures: also draw the PNG figures.
        models: models to use instead of loading a scenario's ``model`` folder, keyed by
            that folder as the scenario resolved it (e.g. a fresh derivation standing in for
            a stale read-only packaged folder).

    Returns:
        (file name -> content, the metrics document).

    Raises:
        ScenarioError: a scenario is invalid (raised before any run starts).
        DivergenceError: a non-sweep run diverged.
    """
    scenarios = [load_scenario(n) for n in names]
    models = dict(models or {})
    planned: list[tuple[Scenario, list[RunSpec]]] = []
    for sc in scenarios:
        key = sc.settings["model"]
        if key not in models:
            models[key] = load(key)
        planned.append((sc, runs(sc, models[key])))
    files: dict[str, bytes | str] = {}
    entries: list[dict[str, Any]] = []
    for sc, specs in planned:
        results: list[tuple[RunSpec, Result, dict[str, Any]]] = []
        for i, spec in enumerate(specs):
            t0 = time.perf_counter()
            res, div = simulate(spec, sc.sweep is not None)
            entry = run_metrics(spec, res, div)
            results.append((spec, res, entry))
            entries.append(entry)
            files[entry["file"]] = npz_bytes(res.arrays())
            if progress is not None and sc.sweep is not None:
                what = ("reference" if spec.sweep_value is None
                        else f"{spec.sweep_key}={spec.sweep_value:g}")
                state = f"diverged at t = {div:.3f} s" if div is not None else "ok"
                print(f"[{sc.name} {i + 1}/{len(specs)}] {spec.controller} {what}: {state} "
                      f"({time.perf_counter() - t0:.2f} s)", file=progress, flush=True)
        if figures:
            from .plots import scenario_figures

            files.update(scenario_figures(sc, results))
    doc = {"runs": entries}
    files["metrics.json"] = json.dumps(doc, indent=2) + "\n"
    return files, doc


METRICS = "metrics.json"
"""The marker file of a simulation or study folder: the metrics and armdyn's signature."""


def output_files(files: Mapping[str, bytes | str], doc: dict[str, Any],
                 kind: str = "simulation") -> dict[str, bytes | str]:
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


def write_outputs(out: str | Path, files: Mapping[str, bytes | str], doc: dict[str, Any],
                  kind: str = "simulation") -> Path:
    """Writes :func:`output_files` to ``out`` all at once; returns ``out``.

    Raises:
        OutputInTheWayError: ``out`` is not missing and not a folder armdyn wrote with
            only its files (call :func:`ensure_output` before running anything).
    """
    return write_folder(out, output_files(files, doc, kind), marker=METRICS)


def ensure_output(out: str | Path) -> None:
    """Refuses ``out`` before any simulation if armdyn may not replace it (see
    :func:`derive.atomic.ensure_replaceable`)."""
    ensure_replaceable(out, METRICS)


def write_study(names: list[str], out: str | Path, progress: TextIO | None = sys.stderr,
                figures: bool = True) -> tuple[Path, dict[str, Any]]:
    """Runs scenarios (names as for ``--scenario``, expanded by :func:`resolve`) into ``out``.

    ``out`` is checked first (:func:`ensure_output`): nothing runs if it is in the way.

    Returns:
        (the output folder, the metrics document).
    """
    ensure_output(out)
    expanded: list[str] = []
    for n in names:
        expanded.extend(x for x in resolve(n) if x not in expanded)
    files, doc = run_study(expanded, progress, figures)
    return write_outputs(out, files, doc), doc
