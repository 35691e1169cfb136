"""The machine a benchmark ran on, for the first line of its report (imported by the
benchmark scripts, which run from this folder)."""

from __future__ import annotations

import os
import platform
from pathlib import Path


def cpu_name() -> str:
    """The CPU's model name (Linux's /proc/cpuinfo), else what ``platform`` says."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def load_average() -> str:
    """The 1, 5 and 15 minute load averages, or ``?`` where the system has none."""
    if not hasattr(os, "getloadavg"):
        return "?"
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def describe() -> str:
    """CPU, logical CPUs, system and Python: ``AMD EPYC, 2 CPUs, Linux 6.1, Python 3.11.2``."""
    return (
        f"{cpu_name()}, {os.cpu_count()} CPUs, {platform.system()} {platform.release()}, "
        f"Python {platform.python_version()}"
    )
