"""Motion logs: time, joint positions and torques (velocities, accelerations optional).

Two formats, with columns named after the model's joints (``model.joint_names``):

- CSV with a header row: ``t`` (s), then ``q_<joint>`` (rad or m) and ``tau_<joint>``
  (N m or N) for every joint, optionally ``dq_<joint>`` and ``ddq_<joint>`` for every
  joint. Column order is free; other columns are ignored (a misspelled joint shows as a
  missing column). Fields are separated by commas, semicolons or tabs (the header's
  separator is used); numbers use a decimal point.
- ``.npz`` with arrays ``t`` (N,), ``q`` and ``tau`` (N, n), optionally ``dq`` and ``ddq``
  (N, n), columns in the model's joint order; an optional ``joint_names`` (n,) array must
  equal the model's.

Without q̇ and q̈ they are estimated (:func:`samples`): q and τ are low-pass filtered
forwards and backwards (``filtering.py``) and q differentiated; the filter's start-up
distorts both ends, so ``ceil(TRIM_CYCLES fs / cutoff)`` samples (0.4 s at 10 Hz) are
dropped at each end: measured on a noise-free sinusoid at 1 kHz, the q̈ error is 3 % of
its amplitude at 2 / cutoff from an end and 0.006 % at 4 / cutoff (tests/test_filtering.py).

Errors name a sample one way: by its line in a CSV file (counted from 1, the header
included, as an editor shows it) and its sample index (from 0, as in the arrays); in an
``.npz`` by its sample index.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..derive.arrays import FloatArray, IndexArray
from . import filtering
from .errors import LogError

TRIM_CYCLES = 4.0
"""Samples dropped at each end after filtering, in periods of the cutoff frequency."""
KINDS = ("q", "tau", "dq", "ddq")
"""Per-joint signals of a log (the column prefixes ``q_``, ``tau_``, ``dq_``, ``ddq_``)."""


@dataclass(frozen=True)
class MotionLog:
    """A log as read: N samples of n joints.

    Attributes:
        path: the file.
        t: (N,) strictly increasing times (s).
        q, tau: (N, n) positions (rad or m) and torques (N m or N; None for a trajectory).
        dq, ddq: (N, n) velocities and accelerations, or None when the log has none.
        lines: (N,) each sample's line in a CSV file, or None for an ``.npz``.
    """

    path: str
    t: FloatArray
    q: FloatArray
    tau: FloatArray | None
    dq: FloatArray | None = None
    ddq: FloatArray | None = None
    lines: IndexArray | None = None

    def where(self, k: int) -> str:
        """Sample ``k`` as errors name it: ``line 12 (sample 10)`` or ``sample 10``."""
        return where(self.lines, k)


def where(lines: IndexArray | None, k: int) -> str:
    """Sample ``k`` of a log with CSV ``lines`` (None for an ``.npz``), as errors name it."""
    return f"sample {k}" if lines is None else f"line {int(lines[k])} (sample {k})"


def _num(x: float) -> str:
    """A number as a user wrote it: shortest round-trip decimal, never a numpy repr."""
    return repr(float(x))


@dataclass(frozen=True)
class Samples:
    """What the estimators use: (N, n) q, q̇, q̈, τ at (N,) times t.

    Attributes:
        filtered: whether q̇, q̈ were estimated (and q, τ filtered) or read from the log.
        cutoff_hz: the filter's cutoff (None when not filtered).
        trimmed: samples dropped at each end.
    """

    t: FloatArray
    q: FloatArray
    dq: FloatArray
    ddq: FloatArray
    tau: FloatArray
    filtered: bool
    cutoff_hz: float | None
    trimmed: int


def read_log(
    path: str | Path, joint_names: list[str] | tuple[str, ...], torques: bool = True
) -> MotionLog:
    """Read a CSV or ``.npz`` log of the joints ``joint_names`` (the model's order).

    ``torques=False`` reads a trajectory without τ (``armdyn excite``'s trajectory.csv);
    its ``tau`` is then None.

    Raises:
        LogError: the file cannot be read, a column or array is missing or has the wrong
            shape, a value is not finite, or time does not increase (one line naming the
            file, the column and the row).
    """
    path = Path(path)
    if not path.is_file():
        raise LogError(path, "no such file", "give a CSV or .npz motion log")
    reader = _read_npz if path.suffix == ".npz" else _read_csv
    arrays = reader(path, joint_names, ("q", "tau") if torques else ("q",))
    if ("dq" in arrays) != ("ddq" in arrays):
        have, lack = ("dq", "ddq") if "dq" in arrays else ("ddq", "dq")
        raise LogError(
            path,
            f"has {have} but no {lack}",
            f"give both {have} and {lack} or neither (then both are estimated by filtering)",
        )
    t = arrays["t"]
    lines = arrays.get("lines")
    if len(t) < 2:
        raise LogError(path, f"has {len(t)} sample(s)", "log at least a few periods of motion")
    step = np.diff(t)
    if not np.all(step > 0):
        k = int(np.argmax(~(step > 0))) + 1
        raise LogError(
            path,
            f"column 't', {where(lines, k)}: time does not increase "
            f"({_num(t[k - 1])} then {_num(t[k])})",
            "sort the log by time and drop repeated samples",
        )
    return MotionLog(
        str(path), t, arrays["q"], arrays.get("tau"), arrays.get("dq"), arrays.get("ddq"), lines
    )


def samples(
    log: MotionLog,
    cutoff_hz: float = filtering.DEFAULT_CUTOFF_HZ,
    order: int = filtering.DEFAULT_ORDER,
) -> Samples:
    """The log's samples for identification; q̇, q̈ estimated if the log has none.

    Raises:
        LogError: q̇, q̈ must be estimated but the times are not uniform, the cutoff is not
            below the Nyquist frequency, or too few samples remain after trimming.
    """
    if log.tau is None:
        raise LogError(
            log.path, "has no tau_ columns", "add the measured torques tau_<joint> of every joint"
        )
    if log.dq is not None and log.ddq is not None:
        return Samples(log.t, log.q, log.dq, log.ddq, log.tau, False, None, 0)
    dt = np.diff(log.t)
    step = float(np.median(dt))
    if np.max(np.abs(dt - step)) > 1e-6 * step + 1e-12:
        raise LogError(
            log.path,
            "column 't': the steps are not uniform, so q̇ and q̈ cannot be estimated by filtering",
            "resample the log to a uniform rate or log dq_ and ddq_ columns",
        )
    if not 0 < cutoff_hz < 0.5 / step:
        raise LogError(
            log.path,
            f"the cutoff {cutoff_hz:g} Hz is not below the log's "
            f"Nyquist frequency {0.5 / step:g} Hz",
            "give a lower --cutoff",
        )
    trim = math.ceil(TRIM_CYCLES / (step * cutoff_hz))
    if len(log.t) <= 2 * trim + 2 * order + 1:
        raise LogError(
            log.path,
            f"has {len(log.t)} samples; filtering drops {trim} at each end",
            "log a longer motion or raise --cutoff",
        )
    q, dq, ddq = filtering.derivatives(log.t, log.q, cutoff_hz, order)
    tau = filtering.lowpass(log.t, log.tau, cutoff_hz, order)
    keep = slice(trim, len(log.t) - trim)
    return Samples(log.t[keep], q[keep], dq[keep], ddq[keep], tau[keep], True, cutoff_hz, trim)


def csv_text(joint_names: Sequence[str], t: FloatArray, **signals: FloatArray) -> str:
    """CSV text of a log in the format :func:`read_log` reads.

    Args:
        joint_names: (n,) the model's joints.
        t: (N,) times (s).
        signals: some of :data:`KINDS` -> (N, n) arrays; written with ``repr`` (exact).
    """
    kinds = [k for k in KINDS if k in signals]
    header = ["t", *(f"{k}_{j}" for k in kinds for j in joint_names)]
    cols = [
        np.asarray(t, dtype=float)[:, None],
        *(np.asarray(signals[k], dtype=float) for k in kinds),
    ]
    table = np.hstack(cols)
    lines = [",".join(header)] + [",".join(repr(float(x)) for x in row) for row in table]
    return "\n".join(lines) + "\n"


_SEPARATORS = (",", ";", "\t")


def _read_csv(
    path: Path, joint_names: Sequence[str], required: tuple[str, ...]
) -> dict[str, NDArray[Any]]:
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            first = fh.readline()
            sep = max(_SEPARATORS, key=first.count)
            fh.seek(0)
            reader = csv.reader(fh, delimiter=sep)
            rows: list[list[str]] = []
            lines: list[int] = []
            for row in reader:
                rows.append(row)
                lines.append(reader.line_num)
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise LogError(
            path, f"cannot be read as CSV ({err})", "give a UTF-8 CSV file with a header row"
        ) from err
    if not rows:
        raise LogError(path, "is empty", "write a header row t,q_<joint>,...,tau_<joint>,...")
    header = [h.strip() for h in rows[0]]
    index = {name: i for i, name in enumerate(header)}
    wanted = ["t", *(f"{k}_{j}" for k in required for j in joint_names)]
    missing = [c for c in wanted if c not in index]
    if missing and len(header) == 1:
        raise LogError(
            path,
            f"line 1: the header {_shown(header[0])} is one column",
            "separate the columns by commas, semicolons or tabs (t,q_<joint>,...,tau_<joint>,...)",
        )
    if missing:
        raise LogError(
            path,
            f"has no column {missing[0]!r}"
            + (f" (and {len(missing) - 1} more missing)" if len(missing) > 1 else ""),
            f"name the columns t, q_<joint>, tau_<joint> after the model's joints "
            f"({', '.join(joint_names)})",
        )
    optional = [
        k for k in KINDS if k not in required and any(f"{k}_{j}" in index for j in joint_names)
    ]
    for k in optional:
        absent = [f"{k}_{j}" for j in joint_names if f"{k}_{j}" not in index]
        if absent:
            raise LogError(
                path,
                f"has some {k}_ columns but not {absent[0]!r}",
                f"give {k}_<joint> for every joint or for none",
            )
    keep = [r for r in range(1, len(rows)) if any(cell.strip() for cell in rows[r])]
    body = [rows[r] for r in keep]
    out: dict[str, NDArray[Any]] = {"lines": np.array([lines[r] for r in keep], dtype=int)}
    for name in wanted + [f"{k}_{j}" for k in optional for j in joint_names]:
        col = index[name]
        values = np.empty(len(body))
        for r, row in enumerate(body):
            cell = row[col].strip() if col < len(row) else ""
            try:
                values[r] = float(cell)
            except ValueError:
                values[r] = np.nan
            if not np.isfinite(values[r]):
                comma = sep != "," and "," in cell and _is_number(cell.replace(",", "."))
                raise LogError(
                    path,
                    f"column {name!r}, {where(out['lines'], r)}: "
                    f"{_shown(cell)} is not a finite number",
                    "write numbers with a decimal point (0.5, not 0,5)"
                    if comma
                    else "fix or drop that sample",
                )
        out[name] = values
    result = {"t": out["t"], "lines": out["lines"]}
    for k in (*required, *optional):
        result[k] = np.column_stack([out[f"{k}_{j}"] for j in joint_names])
    return result


def _shown(cell: str) -> str:
    return repr(cell if len(cell) <= 40 else cell[:40] + "...")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _read_npz(
    path: Path, joint_names: Sequence[str], required: tuple[str, ...]
) -> dict[str, NDArray[Any]]:
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k]) for k in data.files}
    except (OSError, ValueError, EOFError) as err:
        raise LogError(
            path, f"cannot be read as .npz ({err})", "save it with numpy.savez (arrays t, q, tau)"
        ) from err
    n = len(joint_names)
    for k in ("t", *required):
        if k not in arrays:
            raise LogError(
                path,
                f"has no array {k!r}",
                "save arrays t (N,), q and tau (N, n) and optionally dq, ddq",
            )
    if "joint_names" in arrays and [str(x) for x in arrays["joint_names"]] != list(joint_names):
        raise LogError(
            path,
            f"array 'joint_names' is {list(map(str, arrays['joint_names']))}",
            f"give the model's joints in its order ({', '.join(joint_names)})",
        )
    N = arrays["t"].shape[0] if arrays["t"].ndim == 1 else -1
    if N < 0:
        raise LogError(path, f"array 't' has shape {arrays['t'].shape}", "give t as (N,)")
    out = {}
    for k in ("t", *KINDS):
        if k not in arrays:
            continue
        a = arrays[k]
        shape = (N,) if k == "t" else (N, n)
        if a.shape != shape or not np.issubdtype(a.dtype, np.number):
            raise LogError(
                path,
                f"array {k!r} has shape {a.shape} ({a.dtype})",
                f"give {k} as numbers of shape {shape} (N samples, the model's {n} joints)",
            )
        a = a.astype(float)
        bad = np.argwhere(~np.isfinite(a))
        if bad.size:
            where = ", ".join(str(int(i)) for i in bad[0])
            raise LogError(path, f"array {k!r}[{where}] is not finite", "fix or drop that sample")
        out[k] = a
    return out
