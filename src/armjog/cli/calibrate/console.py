"""The terminal of ``armjog calibrate``: line commands, a key that stops a move, and a
live status line.

Input is read from the file descriptor itself (not through Python's buffered
``sys.stdin``), so that a key pressed during a move can be seen at once (``select``)
without losing what was typed before. On a terminal, moves and sweeps put it in cbreak
mode (a key counts without Enter, Ctrl-C still interrupts) and draw a status line that
is rewritten in place. On a pipe (a script) the lines are commands, run one after the
other: only Ctrl-C stops a move, and only the result of each is printed.
"""

from __future__ import annotations

import contextlib
import os
import select
import sys
import time
from collections.abc import Iterator
from typing import TextIO

#: The status line is rewritten at most this often, s.
STATUS_PERIOD_S = 0.1


class Console:
    """Line input, key polling and output.

    Args:
        fd: The input's file descriptor (``sys.stdin.fileno()``).
        out: Where to write.
    """

    def __init__(self, fd: int, out: TextIO) -> None:
        self.fd = fd
        self.out = out
        self.tty = os.isatty(fd)
        self._buf = b""
        self._status = False
        self._status_t = float("-inf")
        self.eof = False

    @classmethod
    def standard(cls) -> Console:
        return cls(sys.stdin.fileno(), sys.stdout)

    # -- output --------------------------------------------------------------------------
    def say(self, text: str) -> None:
        self.end_status()
        self.out.write(text + "\n")
        self.out.flush()

    def status(self, text: str) -> None:
        """A line rewritten in place (terminals only), at most every
        :data:`STATUS_PERIOD_S`."""
        now = time.monotonic()
        if not self.tty or now - self._status_t < STATUS_PERIOD_S:
            return
        self._status_t = now
        self.out.write("\r" + text + "\x1b[K")
        self.out.flush()
        self._status = True

    def end_status(self) -> None:
        if self._status:
            self.out.write("\n")
            self.out.flush()
            self._status = False

    # -- input ---------------------------------------------------------------------------
    def readline(self, prompt: str = "") -> str | None:
        """One line without its end; None at the end of the input."""
        self.end_status()
        if prompt:
            self.out.write(prompt)
            self.out.flush()
        while b"\n" not in self._buf:
            chunk = os.read(self.fd, 1024)
            if not chunk:
                self.eof = True
                if not self._buf:
                    return None
                line, self._buf = self._buf, b""
                return line.decode("utf-8", "replace").rstrip("\r")
            self._buf += chunk
        line, _, self._buf = self._buf.partition(b"\n")
        return line.decode("utf-8", "replace").rstrip("\r")

    def ask(self, prompt: str, default: bool = False) -> bool:
        """A yes/no question; the end of the input is the default."""
        answer = self.readline(prompt)
        if answer is None:
            return default
        answer = answer.strip().lower()
        if not answer:
            return default
        return answer in ("y", "yes")

    def key_pressed(self, *, line_on_pipe: bool = False) -> bool:
        """Whether a key came in on a terminal (what came is discarded). On a pipe the
        lines are the next commands, so none is taken for a key (Ctrl-C still stops),
        unless ``line_on_pipe``: then the next line is (and is used up)."""
        if not self.tty:
            return line_on_pipe and self._line_waiting()
        if self._buf:
            self._buf = b""
            return True
        if self.eof:
            return False
        ready, _, _ = select.select([self.fd], [], [], 0)
        if not ready:
            return False
        chunk = os.read(self.fd, 1024)
        if not chunk:
            self.eof = True
            return False
        return True

    def _line_waiting(self) -> bool:
        """A whole line (or the end of the input) came in: used up, True."""
        if not self.eof and b"\n" not in self._buf:
            ready, _, _ = select.select([self.fd], [], [], 0)
            if ready:
                chunk = os.read(self.fd, 1024)
                self._buf += chunk
                self.eof = not chunk
        if b"\n" in self._buf:
            self._buf = self._buf.partition(b"\n")[2]
            return True
        return self.eof

    @contextlib.contextmanager
    def keys(self) -> Iterator[None]:
        """While inside, a terminal passes each key at once (cbreak: no Enter needed,
        Ctrl-C still interrupts); restored after."""
        if not self.tty:
            yield
            return
        import termios
        import tty

        saved = termios.tcgetattr(self.fd)
        try:
            tty.setcbreak(self.fd, termios.TCSANOW)
            yield
        finally:
            termios.tcsetattr(self.fd, termios.TCSADRAIN, saved)
