"""Bounds on connections, before a request reaches the app: uvicorn's HTTP protocol
(httptools) with a cap on the request head, a deadline for it, and limits per client
address.

- **The request head** (request line and headers) may be at most
  :data:`MAX_HEAD_BYTES`; a larger one is answered 431 and the connection closed, before
  the parser has seen more than the cap.
- **A deadline for the head**: a connection that has not sent a whole head within
  :data:`HEAD_TIMEOUT_S` of opening (or of its previous response) is closed, so silent
  or trickling sockets do not stay.
- **Limits**: at most :data:`MAX_PER_ADDRESS` connections from one address and
  :data:`MAX_CONNECTIONS` in all (HTTP and WebSocket). A new connection over either
  limit first closes the oldest connection that is waiting for a head (silent, or idle
  between requests): the address's own, then anyone's. Only when every connection is
  busy is the new one refused (503). So sockets that send nothing cannot lock others
  out.
- **WebSocket frames are parsed a piece at a time**: what the socket delivers at once
  (up to some 256 KiB, thousands of small frames) is fed to the frame parser in
  :data:`WS_FEED_BYTES` pieces, one per turn of the event loop, with reading paused
  meanwhile, so a flood of frames cannot hold up the state stream for long.
"""

from __future__ import annotations

import asyncio
import time
from typing import Any

from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol
from uvicorn.protocols.websockets.websockets_sansio_impl import WebSocketsSansIOProtocol

#: Largest request head (request line and headers), bytes.
MAX_HEAD_BYTES = 32 * 1024

#: A connection must send a whole request head within this long, s.
HEAD_TIMEOUT_S = 5.0

#: Most open connections, HTTP and WebSocket.
MAX_CONNECTIONS = 64

#: Most open connections from one client address.
MAX_PER_ADDRESS = 32

#: WebSocket bytes parsed per turn of the event loop.
WS_FEED_BYTES = 4096

_REASONS = {
    408: b"Request Timeout",
    431: b"Request Header Fields Too Large",
    503: b"Service Unavailable",
}


def _address(connection: Any) -> str | None:
    client = getattr(connection, "client", None)
    return client[0] if client else None


class GuardedHttpProtocol(HttpToolsProtocol):
    """uvicorn's httptools protocol with the head cap, the head deadline and the
    connection limits (see the module's docstring). Pass it as ``http=`` to
    ``uvicorn.Config``."""

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._head_bytes = 0
        self._waiting_since = time.monotonic()
        self._in_head = True
        self._head_timer: asyncio.TimerHandle | None = self.loop.call_later(
            HEAD_TIMEOUT_S, self._head_timeout
        )
        refusal = self._admit()
        if refusal is not None:
            self._refuse(503, refusal)

    # ------------------------------------------------------------------ limits
    def _admit(self) -> str | None:
        """Make room for this connection, or say why there is none."""
        address = _address(self)
        others = [c for c in self.connections if c is not self]
        same = [c for c in others if _address(c) == address]
        if len(same) >= MAX_PER_ADDRESS:
            victim = _oldest_waiting(same)
            if victim is None:
                return (
                    f"{len(same)} connections from {address} are busy already; "
                    f"the limit is {MAX_PER_ADDRESS} per address"
                )
            victim._close_waiting()
            others.remove(victim)
        if len(others) >= MAX_CONNECTIONS:
            victim = _oldest_waiting(others)
            if victim is None:
                return f"{len(others)} connections are busy already; the limit is {MAX_CONNECTIONS}"
            victim._close_waiting()
        return None

    @property
    def waiting(self) -> bool:
        """True while no request is in progress: waiting for (the rest of) a head."""
        return self._in_head and not self.transport.is_closing()

    def _close_waiting(self) -> None:
        self._cancel_head_timer()
        self.transport.close()

    def _refuse(self, status: int, message: str) -> None:
        """Answer ``status`` with ``message`` and close the connection."""
        self._cancel_head_timer()
        self._in_head = False
        if self.transport.is_closing():
            return
        body = (message + "\n").encode("utf-8")
        self.transport.write(
            b"HTTP/1.1 %d %s\r\ncontent-type: text/plain; charset=utf-8\r\n"
            b"content-length: %d\r\nconnection: close\r\n\r\n%s"
            % (status, _REASONS[status], len(body), body)
        )
        self.transport.close()

    # ------------------------------------------------------------------ the head
    def _cancel_head_timer(self) -> None:
        if self._head_timer is not None:
            self._head_timer.cancel()
            self._head_timer = None

    def _head_timeout(self) -> None:
        self._head_timer = None
        if self._in_head:
            self._refuse(408, f"no complete request within {HEAD_TIMEOUT_S:g} s")

    def data_received(self, data: bytes) -> None:
        if not self._in_head:
            super().data_received(data)
            return
        room = MAX_HEAD_BYTES - self._head_bytes
        first, rest = (data, b"") if len(data) <= room else (data[:room], data[room:])
        self._head_bytes += len(first)
        super().data_received(first)
        if not rest:
            return
        if self._in_head:
            self._refuse(431, f"the request's head is larger than {MAX_HEAD_BYTES} bytes")
            return
        if self.transport.get_protocol() is self and not self.transport.is_closing():
            super().data_received(rest)

    def on_headers_complete(self) -> None:
        self._in_head = False
        self._cancel_head_timer()
        super().on_headers_complete()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if self.transport.is_closing() or self.pipeline or not self.cycle.response_complete:
            return
        # Idle: the next request's head has the same cap and deadline.
        self._in_head = True
        self._head_bytes = 0
        self._waiting_since = time.monotonic()
        self._cancel_head_timer()
        self._head_timer = self.loop.call_later(HEAD_TIMEOUT_S, self._head_timeout)

    def connection_lost(self, exc: Exception | None) -> None:
        self._cancel_head_timer()
        super().connection_lost(exc)


def _oldest_waiting(connections: list[Any]) -> GuardedHttpProtocol | None:
    waiting = [c for c in connections if isinstance(c, GuardedHttpProtocol) and c.waiting]
    return min(waiting, key=lambda c: c._waiting_since, default=None)


class PacedWebSocketProtocol(WebSocketsSansIOProtocol):
    """uvicorn's WebSocket protocol (websockets, sans-I/O) fed :data:`WS_FEED_BYTES` at
    a time: a large read is parsed over several turns of the event loop, reading paused
    until it is done. Pass it as ``ws=`` to ``uvicorn.Config``."""

    def data_received(self, data: bytes) -> None:
        if len(data) <= WS_FEED_BYTES:
            super().data_received(data)
            return
        self.transport.pause_reading()
        self._feed(data)

    def shutdown(self) -> None:
        """uvicorn's shutdown of the connection, but not of one already closing: the
        peer's close answered and the transport closing before the server's shutdown
        reached it, there is nothing left to send (uvicorn's would send a second close
        frame, which websockets refuses with InvalidState: the server ended with a
        traceback and exit code 1)."""
        if self.transport.is_closing():
            self.stop_keepalive()
            return
        super().shutdown()

    def _feed(self, data: bytes) -> None:
        super().data_received(data[:WS_FEED_BYTES])
        rest = data[WS_FEED_BYTES:]
        if self.transport.is_closing():
            return
        if rest:
            self.loop.call_soon(self._feed, rest)
        else:
            self.transport.resume_reading()
