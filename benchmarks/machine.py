"""One line naming the machine a benchmark ran on: CPU, cores, compilers, date."""

from __future__ import annotations

import datetime
import os
import platform
import subprocess


def _first_line(cmd: list[str]) -> str:
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return (out.strip().splitlines() or ["unknown"])[0]


def cpu_model() -> str:
    """``lscpu``'s model name, else the platform's processor or machine."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        out = ""
    for line in out.splitlines():
        if line.startswith("Model name:"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def compiler_version(name: str) -> str:
    """The first line of ``NAME --version`` (e.g. ``gcc (Debian 12.2.0-14) 12.2.0``)."""
    return _first_line([name, "--version"])


def machine_line() -> str:
    """E.g. ``2026-12-16, Intel(R) Xeon(R) Processor, 2 cores, gcc (Debian 12.2.0-14) 12.2.0``."""
    cc = os.environ.get("CC", "cc")
    cxx = os.environ.get("CXX", "c++")
    return (
        f"{datetime.date.today()}, {cpu_model()}, {os.cpu_count()} cores, "
        f"{cc}: {compiler_version(cc)}, {cxx}: {compiler_version(cxx)}, "
        f"Python {platform.python_version()}"
    )
