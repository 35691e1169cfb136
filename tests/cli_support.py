"""Running an ``armjog`` command in a subprocess for the CLI tests, its output collected
line by line as it comes (so a test can wait for the URL it prints, then talk to it)."""

from __future__ import annotations

import os
import queue
import re
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from browser_support import TIMEOUT_S

ROOT = Path(__file__).resolve().parents[1]


def armjog_command() -> list[str]:
    """The installed console script if it is next to this Python, else the same main."""
    script = Path(sys.executable).with_name("armjog")
    if script.exists():
        return [str(script)]
    found = shutil.which("armjog")
    return [found] if found else [sys.executable, "-m", "armjog.cli.main"]


class Running:
    """An armjog process whose output lines are collected as they come."""

    def __init__(self, args: list[str], env: dict[str, str] | None = None) -> None:
        inherited = {k: v for k, v in os.environ.items() if k != "ARMJOG_TOKEN"}
        full_env = {**inherited, "PYTHONUNBUFFERED": "1", **(env or {})}
        self.process = subprocess.Popen(
            [*armjog_command(), *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=full_env,
            cwd=ROOT,
        )
        self.lines: list[str] = []
        self._queue: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self._queue.put(line)
        self._queue.put(None)

    def wait_for(self, pattern: str, timeout_s: float = TIMEOUT_S) -> re.Match[str]:
        deadline = time.monotonic() + timeout_s
        regex = re.compile(pattern)
        for line in self.lines:
            if m := regex.search(line):
                return m
        while True:
            try:
                line = self._queue.get(timeout=max(0.01, deadline - time.monotonic()))
            except queue.Empty:
                line = ""
            if line is None:
                raise AssertionError(f"armjog exited before printing {pattern!r}:\n{self.output}")
            if line:
                self.lines.append(line)
                if m := regex.search(line):
                    return m
            if time.monotonic() > deadline:
                raise AssertionError(f"no {pattern!r} within {timeout_s} s:\n{self.output}")

    def finish(self, timeout_s: float = TIMEOUT_S) -> int:
        rc = self.process.wait(timeout_s)
        while (line := self._queue.get(timeout=TIMEOUT_S)) is not None:
            self.lines.append(line)
        return rc

    @property
    def output(self) -> str:
        return "".join(self.lines)

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(TIMEOUT_S)


@contextmanager
def armjog(*args: str, env: dict[str, str] | None = None) -> Iterator[Running]:
    running = Running(list(args), env)
    try:
        yield running
    finally:
        running.kill()


def forbid_start(monkeypatch: Any, checked: str) -> None:
    """Make ``armjog sim``/``serve`` fail the test if they bind a socket or open a
    backend: what is checked (``checked``, e.g. "the log") must be refused first."""
    from armjog.cli import sim_cmd
    from armjog.server import runner

    def started(*args: object, **kwargs: object) -> None:
        raise AssertionError(f"something started before {checked} had been checked")

    monkeypatch.setattr(runner, "bind", started)
    monkeypatch.setattr(sim_cmd, "open_backend", started)
