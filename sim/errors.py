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

    Attributes:
        run: the run's label, e.g. ``paper-cos/fixed``.
        t: the simulated time of the first bad sample, s.
        hint: what to change.
    """

    exit_code = 3

    def __init__(self, run: str, t: float, hint: str) -> None:
        self.run = run
        self.t = float(t)
        self.hint = hint
        super().__init__(f"{run}: diverged at t = {self.t:.4f} s; {hint}")
