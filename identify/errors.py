"""Errors of the identification layer: one line naming the file or option and the fix."""

from __future__ import annotations

from ..derive.errors import ArmdynError


class LogError(ArmdynError):
    """A motion log that cannot be read or used (missing columns, bad values, too short).

    Attributes:
        path: the log file.
    """

    def __init__(self, path: object, problem: str, hint: str) -> None:
        self.path = path
        super().__init__(f"{path}: {problem}; {hint}")


class ModelError(ArmdynError):
    """A generated model that identification cannot use as it is (e.g. base parameters).

    Attributes:
        path: the generated folder.
    """

    def __init__(self, path: object, problem: str, hint: str) -> None:
        self.path = path
        super().__init__(f"{path}: {problem}; {hint}")
