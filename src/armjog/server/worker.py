"""A worker process for the work an input can make slow: parsing and planning programs.

The server parses no program text in its own process. :class:`Worker` keeps one child
process (a fresh interpreter, ``python -m armjog.server.worker``: none of the server's
threads, sockets or main module) and runs one call at a time in it, over a socket pair
(:class:`multiprocessing.connection.Connection`: pickled calls and results). The child
limits its own address space (``RLIMIT_AS``, where the system has it) to what it uses
after start-up plus ``memory_bytes``, and the parent gives each call ``time_limit_s``:
a call past its time is ended by killing the child, a call that runs out of memory
fails with ``MemoryError`` in the child, and either way the input cost that process,
not the server. A child that died is started again on the next call.

Calls are blocking and thread-safe (one at a time): the server makes them from a worker
thread (``asyncio.to_thread``), never from its event loop. What is called must be a
module-level function, its arguments and result picklable.
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import os
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

log = logging.getLogger(__name__)

#: Default time limit of one call, s.
TIME_LIMIT_S = 20.0

#: Default memory a call may use beyond the child's own at start-up, bytes.
MEMORY_BYTES = 512 * 1024 * 1024

#: How long a child may take to start (a fresh interpreter importing numpy), s.
START_TIMEOUT_S = 60.0


class WorkerError(Exception):
    """A call that did not return: ``kind`` is ``"time"`` (past its time limit: the
    child was killed), ``"memory"`` (past its memory limit), ``"crashed"`` (the child
    died) or ``"error"`` (the function raised; the message names the exception)."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


def _vm_bytes() -> int | None:
    """This process's address space now, bytes (Linux), or None."""
    try:
        with open("/proc/self/statm", encoding="ascii") as f:
            pages = int(f.read().split()[0])
    except (OSError, ValueError, IndexError):
        return None
    return pages * os.sysconf("SC_PAGE_SIZE")


def _limit_memory(memory_bytes: int) -> None:
    try:
        import resource
    except ImportError:  # pragma: no cover - not on POSIX: the time limit still holds
        return
    now = _vm_bytes()
    if now is None:  # pragma: no cover - no /proc: only the time limit holds
        return
    _soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    limit = now + memory_bytes
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    with contextlib.suppress(ValueError, OSError):
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))


def _child(conn: Connection, memory_bytes: int, warm_up: str) -> None:
    """The child's main loop: warm up, set the memory limit, then answer calls until
    told to stop."""
    if warm_up:
        module, _, name = warm_up.partition(":")
        getattr(importlib.import_module(module), name)()
    _limit_memory(memory_bytes)
    conn.send(("ready", None))
    while True:
        try:
            request = conn.recv()
        except (EOFError, OSError):
            return
        if request is None:
            return
        fn, args = request
        try:
            reply: tuple[str, Any] = ("ok", fn(*args))
        except MemoryError:
            reply = ("memory", None)
        except RecursionError:
            reply = ("error", "RecursionError: too deeply nested")
        except Exception as exc:  # reported to the caller, which says what failed
            reply = ("error", f"{type(exc).__name__}: {exc}")
        try:
            conn.send(reply)
        except MemoryError:
            conn.send(("memory", None))
        except Exception as exc:  # an unpicklable result
            conn.send(("error", f"the result could not be sent back: {exc}"))


def _name_of(fn: Callable[[], Any] | None) -> str:
    return "" if fn is None else f"{fn.__module__}:{fn.__qualname__}"


class Worker:
    """One child process that runs calls, each within a time and a memory limit.

    Args:
        time_limit_s: Default time limit of one call, s.
        memory_bytes: Memory a call may use beyond the child's own at start-up.
        warm_up: A module-level function the child runs once before measuring its own
            size (to import what the calls need).
    """

    def __init__(
        self,
        *,
        time_limit_s: float = TIME_LIMIT_S,
        memory_bytes: int = MEMORY_BYTES,
        warm_up: Callable[[], Any] | None = None,
    ) -> None:
        self.time_limit_s = time_limit_s
        self.memory_bytes = memory_bytes
        self.warm_up = warm_up
        self._lock = threading.Lock()
        self._process: subprocess.Popen[bytes] | None = None
        self._conn: Connection | None = None
        self._closed = False
        #: Children started so far (a new one after each kill or crash).
        self.starts = 0

    @property
    def closed(self) -> bool:
        """True after :meth:`close`."""
        return self._closed

    @property
    def pid(self) -> int | None:
        """The child's process id, or None when none runs."""
        process = self._process
        return None if process is None or process.poll() is not None else process.pid

    def start(self) -> None:
        """Start the child now (calls start it when needed anyway)."""
        with self._lock:
            self._ensure()

    def _ensure(self) -> Connection:
        if self._closed:
            raise WorkerError("crashed", "the worker is closed (the server is shutting down)")
        if self._conn is not None and self._alive():
            return self._conn
        self._discard()
        mine, theirs = socket.socketpair()
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)  # find armjog as we do
        try:
            process = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "armjog.server.worker",
                    str(theirs.fileno()),
                    str(self.memory_bytes),
                    _name_of(self.warm_up),
                ],
                pass_fds=(theirs.fileno(),),
                stdin=subprocess.DEVNULL,
                env=env,
                close_fds=True,
            )
        except OSError as exc:
            mine.close()
            raise WorkerError("crashed", f"the worker process did not start: {exc}") from None
        finally:
            theirs.close()
        conn = Connection(mine.detach())
        self._process, self._conn = process, conn
        self.starts += 1
        if not conn.poll(START_TIMEOUT_S):
            self._discard()
            raise WorkerError(
                "crashed", f"the worker process did not start in {START_TIMEOUT_S:g} s"
            )
        try:
            conn.recv()
        except (EOFError, OSError):
            self._discard()
            raise WorkerError("crashed", "the worker process ended while starting") from None
        return conn

    def _alive(self) -> bool:
        return self._process is not None and self._process.poll() is None

    def _discard(self) -> None:
        """Kill the child (if any) and forget it."""
        process, conn = self._process, self._conn
        self._process = self._conn = None
        if conn is not None:
            conn.close()
        if process is not None:
            if process.poll() is None:
                process.kill()
            with contextlib.suppress(subprocess.TimeoutExpired):
                process.wait(5.0)

    def call(self, fn: Callable[..., Any], *args: Any, time_limit_s: float | None = None) -> Any:
        """``fn(*args)`` in the child; blocks until it returns.

        Raises:
            WorkerError: past the time or memory limit, the child died, or ``fn`` raised.
        """
        limit = self.time_limit_s if time_limit_s is None else time_limit_s
        with self._lock:
            conn = self._ensure()
            started = time.monotonic()
            try:
                conn.send((fn, args))
                ready = conn.poll(limit)
            except (OSError, ValueError):
                ready = False
            if not ready:
                alive = self._alive()
                self._discard()
                if alive:
                    log.warning("a worker call took over %.3g s: its process was ended", limit)
                    raise WorkerError("time", f"it took longer than {limit:g} s")
                raise WorkerError("crashed", "the worker process ended")
            try:
                kind, value = conn.recv()
            except (EOFError, OSError):
                code = None
                with contextlib.suppress(subprocess.TimeoutExpired, AttributeError):
                    code = self._process.wait(1.0)  # type: ignore[union-attr]
                self._discard()
                raise WorkerError(
                    "crashed", f"the worker process ended (exit code {code})"
                ) from None
            if kind == "ok":
                return value
            if kind == "memory":
                mb = self.memory_bytes / 2**20
                log.warning(
                    "a worker call ran out of memory (%.0f MB) after %.2f s",
                    mb,
                    time.monotonic() - started,
                )
                raise WorkerError("memory", f"it needed more than {mb:.0f} MB")
            raise WorkerError("error", str(value))

    def close(self) -> None:
        """Stop the child (a call in progress fails); later calls fail. Safe to repeat."""
        self._closed = True
        process = self._process
        if process is not None and process.poll() is None:
            process.kill()
        with self._lock:
            self._discard()


def main(argv: list[str]) -> int:
    """``python -m armjog.server.worker FD MEMORY_BYTES [MODULE:WARM_UP]``: the child."""
    fd, memory = int(argv[0]), int(argv[1])
    _child(Connection(fd), memory, argv[2] if len(argv) > 2 else "")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
