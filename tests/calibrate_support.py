"""``armjog calibrate`` in a subprocess on a pseudo-terminal, as a person at a terminal
runs it: the real entry point (the SDKs as patient as in-process tests, see
peers/patient_cli.py), its stdin, stdout and stderr on the pty's far end, so it sees a
terminal (a key stops a move without Enter; the live status line is drawn)."""

from __future__ import annotations

import codecs
import contextlib
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

#: The real command line, with the SDKs as patient as in-process tests.
PATIENT_CLI = str(Path(__file__).resolve().parent / "peers" / "patient_cli.py")

_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


class PtyCli:
    """``armjog calibrate ARGS`` on a pty; :meth:`expect` waits for text in its output
    (terminal escapes removed), :meth:`send` types a line, :meth:`key` one key."""

    def __init__(self, *args: str) -> None:
        self.master, slave = os.openpty()
        self.proc = subprocess.Popen(
            [sys.executable, PATIENT_CLI, "calibrate", *args],
            stdin=slave,
            stdout=slave,
            stderr=slave,
            close_fds=True,
        )
        os.close(slave)
        self._clean = ""
        self._seen = 0
        self._lock = threading.Lock()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        carry = ""
        decoder = codecs.getincrementaldecoder("utf-8")(errors="replace")
        while True:
            try:
                chunk = os.read(self.master, 4096)
            except OSError:  # the child closed its end
                chunk = b""
            if not chunk:
                with self._lock:
                    self._clean += carry
                return
            text = carry + decoder.decode(chunk)
            cut = len(text)  # keep an escape or a CR the next chunk may complete
            esc = text.rfind("\x1b")
            if esc >= 0 and not _ANSI.match(text, esc):
                cut = esc
            if text[:cut].endswith("\r"):
                cut -= 1
            carry = text[cut:]
            clean = _ANSI.sub("", text[:cut]).replace("\r\n", "\n")
            with self._lock:
                self._clean += clean

    @property
    def out(self) -> str:
        """Everything printed so far, terminal escapes removed, lines ended by \\n."""
        with self._lock:
            return self._clean

    def expect(self, text: str, timeout: float = 20.0) -> str:
        """Wait for ``text`` after what earlier calls matched; return what came before."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            out = self.out
            i = out.find(text, self._seen)
            if i >= 0:
                chunk = out[self._seen : i + len(text)]
                self._seen = i + len(text)
                return chunk
            if self.proc.poll() is not None:
                time.sleep(0.1)
                out = self.out
                if out.find(text, self._seen) < 0:
                    break
            time.sleep(0.005)
        raise AssertionError(f"no {text!r} in the output after what was matched:\n{self.out}")

    def send(self, line: str) -> None:
        os.write(self.master, (line + "\n").encode())

    def key(self, ch: str = "x") -> None:
        os.write(self.master, ch.encode())

    def finish(self, timeout: float = 30.0) -> int:
        try:
            code = self.proc.wait(timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait(5)
        self._reader.join(timeout=2)
        os.close(self.master)
        return code

    def __enter__(self) -> PtyCli:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(5)
        with contextlib.suppress(OSError):  # closed by finish()
            os.close(self.master)
