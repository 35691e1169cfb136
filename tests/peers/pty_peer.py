"""The far end of a pseudo-terminal, served by a thread: a stand-in for a USB serial
device. The backend under test opens :attr:`PtyPeer.path` with pyserial as it would
``/dev/ttyUSB0``."""

from __future__ import annotations

import contextlib
import os
import select
import threading
import time
import tty
from collections.abc import Callable


class PtyPeer:
    """A pty pair whose master end is read by a thread and answered by :meth:`handle`.

    Modes, for fault tests: :attr:`silent` (read and drop everything, like a board that
    hung), :meth:`unplug` (close the master: the port's reads and writes fail, like a
    pulled USB cable).
    """

    def __init__(self) -> None:
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no newline translation, before anyone opens it
        self.path = os.ttyname(self._slave)
        self.silent = False
        self.received = bytearray()
        self.lock = threading.Lock()
        self._stop = threading.Event()
        self._closed = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def handle(self, data: bytes) -> bytes:
        """Bytes the device answers to ``data`` (called on the peer's thread)."""
        raise NotImplementedError

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([self.master], [], [], 0.02)
                if not ready:
                    continue
                data = os.read(self.master, 4096)
            except OSError:
                return
            if not data:
                continue
            if self.silent:
                continue
            with self.lock:
                self.received += data
                reply = self.handle(data)
            if reply:
                with contextlib.suppress(OSError):
                    os.write(self.master, reply)

    @property
    def thread_ids(self) -> tuple[int, ...]:
        """Native id of the thread that answers (see :mod:`peers.machine`)."""
        tid = self._thread.native_id
        return () if tid is None else (tid,)

    def send(self, data: bytes) -> None:
        """Bytes the device sends on its own (a boot message)."""
        os.write(self.master, data)

    def wait_for(self, predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Poll ``predicate`` (under the lock) until true or ``timeout`` s pass (generous:
        it returns as soon as it holds, and a loaded machine may keep the peer's thread
        waiting for a CPU)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if predicate():
                    return True
            time.sleep(0.002)
        with self.lock:
            return predicate()

    def unplug(self) -> None:
        """Close both ends we hold: the port sees a hang-up."""
        self.close()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        self._thread.join(timeout=2)
        for fd in (self.master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)

    def __enter__(self) -> PtyPeer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
