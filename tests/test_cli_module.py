"""``python -m armjog`` is the same command line as the ``armjog`` script."""

from __future__ import annotations

import subprocess
import sys


def test_python_dash_m_runs_the_command_line() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "armjog", "map", "--help"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("usage: armjog map")


def test_python_dash_m_passes_the_exit_status() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "armjog", "check-config", "no-such-arm.toml"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert out.returncode == 1  # check-config: problems found
    assert "no-such-arm.toml" in out.stdout
