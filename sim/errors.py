"""Errors of the simulator, subclasses of :class:`derive.errors.ArmdynError`.

Each message is one line naming the file (or run) and the element, and saying what to do.
"""

from __future__ import annotations

from ..derive.errors import ArmdynError


class ScenarioError(ArmdynError):
    """A scenario file or name cannot be used.

    Attributes:
        path: the scenario file (or the name asked for).
        element: the offending key, e.g. ``controllers[1].L``.
        hint: what to change.
    """

    def __init__(self, path: object, element: str, hint: str) -> None:
        self.path = str(path)
        self.element = element
        self.hint = hint
        super().__init__(f"{self.path}: {element}: {hint}")


class DivergenceError(ArmdynError):
    """A closed-loop run left the bounded region (or produced non-finite numbers).

    Raised only when asked for (``sim.study.simulate(spec, in_sweep=False)``); studies keep
    diverged runs in their output, and ``--fail-on-diverge`` exits with this code.

    Attributes:
        run: the run's label, e.g. ``paper-cos/fixed``.
        t: the simulated time of the last logged sample, s.
        hint: the diagnosed cause and the setting to change.
        cause: the :class:`sim.diagnose.Diagnosis`, or None.
    """

    exit_code = 3

    def __init__(self, run: str, t: float, hint: str, cause: object = None) -> None:
        self.run = run
        self.t = float(t)
        self.hint = hint
        self.cause = cause
        super().__init__(f"{run}: diverged at t = {self.t:.4f} s; {hint}")


class WorkerError(ArmdynError):
    """A run in a worker process failed: its error's message and exit code, carried back
    (not every ArmdynError subclass survives pickling), or a worker that died.

    Attributes:
        exit_code: the original error's exit code.
    """

    def __init__(self, message: str, exit_code: int = 2) -> None:
        self.exit_code = int(exit_code)
        super().__init__(message)

    def __reduce__(self):
        return (WorkerError, (str(self), self.exit_code))
