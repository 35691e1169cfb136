"""Connected clients, the driver seat, and the bounds on what each client may cost.

Everything here runs in the event loop's thread, so nothing needs a lock. The session
never talks to the jog loop: it tells the caller when the arm must stop (a driver
left or was replaced) and the caller stops it.

Rules:

- the first client to connect while nobody drives becomes the driver; others view;
- a viewer may take over at any time: the arm stops, the old driver becomes a viewer
  and is told who took over;
- when the driver leaves or releases, nobody drives until someone takes over (or a new
  client connects), so a viewer never starts driving by surprise.
"""

from __future__ import annotations

import asyncio
import collections
import hmac
import json
import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from armjog.server import schema

#: Most clients at once (drivers and viewers).
MAX_CLIENTS = 16

#: Sustained client messages per second, and the burst above it. A page sends ~40/s.
MESSAGE_RATE_HZ = 100.0
MESSAGE_BURST = 50

#: Notices (errors, role changes) waiting for a slow client; older ones are dropped.
MAX_PENDING_NOTICES = 16

#: After losing the seat to a take-over, a page's stops for this long are taken as its
#: held inputs being let go (the arm stops; nobody is unseated), s.
SEAT_LOSS_ECHO_S = 2.0

#: At most one "rate_limited" or "not_driver" error per client per this many seconds.
RATE_NOTICE_INTERVAL_S = 1.0

DRIVER = "driver"
VIEWER = "viewer"


class TokenBucket:
    """Allows ``rate_hz`` events per second on average, and bursts of ``burst``.

    The bucket holds up to ``burst`` tokens and refills at ``rate_hz``; each event
    takes one, and is refused when none is left.
    """

    def __init__(
        self, rate_hz: float, burst: int, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.rate = float(rate_hz)
        self.burst = float(burst)
        self._clock = clock
        self._tokens = self.burst
        self._last = clock()

    def take(self) -> bool:
        """Take a token if there is one; False means refuse the event."""
        now = self._clock()
        self._tokens = min(self.burst, self._tokens + (now - self._last) * self.rate)
        self._last = now
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            return True
        return False


class Outbox:
    """What is waiting to be sent to one client: a few notices and the latest state.

    Bounded: a new state replaces an unsent one, and notices beyond
    :data:`MAX_PENDING_NOTICES` push out the oldest. Messages leave in the order they
    were put: a state put before a notice goes before it, so a client never sees a
    state older than a notice it already has (a "move" notice followed by a state
    from before the move would hide the move again). One sender task drains it, so
    sends on a socket never overlap.
    """

    def __init__(self) -> None:
        self._notices: collections.deque[str] = collections.deque(maxlen=MAX_PENDING_NOTICES)
        self._state: str | None = None
        self._ready = asyncio.Event()
        self.closed = False

    def put_state(self, text: str) -> None:
        self._state = text
        self._ready.set()

    def put_notice(self, message: dict[str, Any]) -> None:
        if self._state is not None:  # keep the order: the older state first
            self._notices.append(self._state)
            self._state = None
        self._notices.append(json.dumps(message))
        self._ready.set()

    def close(self) -> None:
        self.closed = True
        self._ready.set()

    async def get(self) -> list[str]:
        """Wait for something to send; notices first, then the state. Empty when closed."""
        await self._ready.wait()
        self._ready.clear()
        if self.closed:
            return []
        out = list(self._notices)
        self._notices.clear()
        if self._state is not None:
            out.append(self._state)
            self._state = None
        return out


@dataclass(eq=False)
class Client:
    """One connected socket."""

    id: int
    label: str
    outbox: Outbox = field(default_factory=Outbox)
    bucket: TokenBucket = field(default_factory=lambda: TokenBucket(MESSAGE_RATE_HZ, MESSAGE_BURST))
    #: When each throttled notice code may be sent again (event loop time, s).
    next_notice: dict[str, float] = field(default_factory=dict)
    #: Proves that an HTTP request comes from this socket; only this socket is told.
    key: str = field(default_factory=lambda: secrets.token_urlsafe(24), repr=False)
    #: When a frame last arrived on this socket (event loop time, s).
    last_seen: float = 0.0
    #: When someone took the driver's seat from this client (time.monotonic(), s).
    lost_seat_at: float | None = None

    def just_lost_the_seat(self) -> bool:
        """True within :data:`SEAT_LOSS_ECHO_S` of losing the seat to a take-over: a
        stop from this page then is its own inputs being let go, not a STOP at the new
        driver."""
        return self.lost_seat_at is not None and (
            time.monotonic() - self.lost_seat_at < SEAT_LOSS_ECHO_S
        )

    @property
    def source(self) -> str:
        """How the jog loop's log names this client."""
        return f"web client {self.id}"

    def describe(self) -> dict[str, Any]:
        return {"id": self.id, "label": self.label}


class Session:
    """The connected clients and who drives.

    Args:
        max_clients: Most clients at once; :meth:`join` refuses more.
        arm: The arm as the welcome describes it (its kind, task and geometry).
    """

    def __init__(self, max_clients: int = MAX_CLIENTS, arm: dict[str, Any] | None = None) -> None:
        self.max_clients = max_clients
        self.arm = arm
        self.clients: list[Client] = []
        self.driver: Client | None = None
        self._next_id = 1
        #: Bumped whenever who drives or how many are connected changes.
        self.version = 0

    def join(self, label: str) -> Client | None:
        """Add a client; it drives if nobody does. None if the session is full."""
        if len(self.clients) >= self.max_clients:
            return None
        client = Client(self._next_id, label)
        self._next_id += 1
        self.clients.append(client)
        if self.driver is None:
            self.driver = client
        self.version += 1
        client.outbox.put_notice(
            schema.welcome(client.describe(), self.role_of(client), arm=self.arm)
        )
        return client

    def leave(self, client: Client) -> bool:
        """Remove a client; True if it was driving (the caller stops the arm)."""
        if client in self.clients:
            self.clients.remove(client)
            self.version += 1
        client.outbox.close()
        if self.driver is client:
            self.driver = None
            return True
        return False

    def by_key(self, key: str | None) -> Client | None:
        """The connected client whose key is ``key``, or None."""
        if not key:
            return None
        for client in self.clients:
            if hmac.compare_digest(client.key.encode(), key.encode()):
                return client
        return None

    def role_of(self, client: Client) -> str:
        return DRIVER if self.driver is client else VIEWER

    def is_driver(self, client: Client) -> bool:
        return self.driver is client

    def take_over(self, client: Client) -> bool:
        """Make ``client`` the driver; True if someone else was driving (the caller
        stops the arm so the new driver starts from rest)."""
        if self.driver is client:
            return False
        previous = self.driver
        self.driver = client
        self.version += 1
        if previous is not None:
            previous.lost_seat_at = time.monotonic()
            previous.outbox.put_notice(schema.role_changed(VIEWER, f"{client.label} took over"))
        reason = f"you took over from {previous.label}" if previous else "you drive"
        client.outbox.put_notice(schema.role_changed(DRIVER, reason))
        return previous is not None

    def release(self, client: Client, reason: str) -> bool:
        """``client`` stops driving; True if it was driving."""
        if self.driver is not client:
            return False
        self.driver = None
        self.version += 1
        client.outbox.put_notice(schema.role_changed(VIEWER, reason))
        return True

    def describe(self) -> dict[str, Any]:
        """Who drives and how many watch, for the state messages."""
        return {
            "driver": None if self.driver is None else self.driver.describe(),
            "clients": len(self.clients),
            "max_clients": self.max_clients,
        }


def client_label(address: str, user_agent: str) -> str:
    """A short human name for a client: its address and browser, e.g.
    ``192.168.1.20 · Chrome on Android``."""
    browser = next(
        (
            name
            for key, name in (
                ("Edg/", "Edge"),
                ("Firefox/", "Firefox"),
                ("Chrome/", "Chrome"),
                ("Chromium/", "Chromium"),
                ("Safari/", "Safari"),
            )
            if key in user_agent
        ),
        "",
    )
    system = next(
        (
            name
            for key, name in (
                ("Android", "Android"),
                ("iPhone", "iPhone"),
                ("iPad", "iPad"),
                ("Windows", "Windows"),
                ("Mac OS", "macOS"),
                ("Linux", "Linux"),
            )
            if key in user_agent
        ),
        "",
    )
    what = " on ".join(part for part in (browser, system) if part)
    return f"{address} · {what}" if what else address
