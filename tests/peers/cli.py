"""``armjog drive`` in a subprocess against a peer of this process: the real command line
(through :mod:`peers.patient_cli`, whose SDKs wait as long for a status packet as
in-process tests), its commands scripted, its telemetry log read back."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

PATIENT_CLI = str(Path(__file__).resolve().parent / "patient_cli.py")


def start_drive(
    arm: Path,
    commands: Iterable[Mapping[str, Any]],
    log: Path,
    env: Mapping[str, str] | None = None,
) -> subprocess.Popen[str]:
    """Start ``armjog drive --config ARM --commands FILE --log LOG`` (stderr piped), with
    ``env`` added to the environment."""
    script = arm.with_name("commands.jsonl")
    script.write_text("".join(json.dumps(c) + "\n" for c in commands), encoding="utf-8")
    args = ["drive", "--config", str(arm), "--commands", str(script), "--log", str(log)]
    return subprocess.Popen(
        [sys.executable, PATIENT_CLI, *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, **(env or {})},
    )


def finish(process: subprocess.Popen[str], log: Path, timeout_s: float = 60.0) -> tuple[str, list]:
    """Wait for the drive to end (exit 0 expected); its stderr and telemetry lines."""
    _, stderr = process.communicate(timeout=timeout_s)
    assert process.returncode == 0, stderr
    lines = [json.loads(line) for line in log.read_text(encoding="utf-8").splitlines()]
    return stderr, lines
