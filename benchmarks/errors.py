"""The benchmarks' one error: a one-line message for the user."""

from __future__ import annotations


class HarnessError(RuntimeError):
    """A one-line, user-facing error (missing tool, header, file, or a failed build or run)."""
