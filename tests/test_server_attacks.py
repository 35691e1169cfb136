"""The server under attack, on a real uvicorn over loopback: inputs that used to stall
its event loop (a quadratic cookie, a 1 MB header, a dotted-key program, silent
sockets, deep nesting, huge integers) are each answered or refused at once while the
state stream keeps its 50 Hz, and a STOP on the driver's socket stops a running program
within 100 ms (plus braking) while the attack runs, measured from the loop's telemetry.

Two things are checked of every interval that matters (the time from a STOP's send to
the tick that acted on it, an attack request's answer, the longest gap between two
states the server put out for the driver):

- its length, within 100 ms but for the time this process's threads waited for a CPU
  *during that interval* (the server, its loop and these clients share one process on
  a loaded two-core machine);
- the CPU time the server's event-loop thread ran during it, within 100 ms. A stall is
  the event loop's own work, which is CPU time whatever the machine's load; waiting for
  a CPU is not. On a machine loaded enough that the waits excuse a stall's length (one
  at a load of 12 made a 4 s stall of the old code's cookie parsing look excused), its
  CPU time still shows it.

The states' arrival at the driver's socket is checked for its length only: a long gap
there can be this client's own thread waiting while the server works on. An attack
pauses :data:`ATTACK_PAUSE_S` between requests, so the event loop's legitimate work on
them stays a small share of any interval (a request that stalls the loop stalls it
whatever comes after it).
"""

from __future__ import annotations

import contextlib
import itertools
import json
import logging
import socket
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import httpx
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

from armjog.control.loop import MOVE_HEARTBEAT_TIMEOUT_S
from armjog.server import connections, schema
from armjog.server.runner import BackgroundServer
from browser_support import TIMEOUT_S, recv_until, running_server, wait_at_rest, wait_until
from peers.machine import cpu_time_s, process_thread_ids, run_queue_wait_s

TOKEN = "attack-test-token-0123456789abcdef"

#: Back and forth at x = -0.1 for about 10 s: a program still running when STOP comes.
LONG = """\
[program]
name = "long"
speed_mps = 0.08

[[step]]
move_to = [-0.10, 0.25]
""" + "".join(f"\n[[step]]\nline_to = [-0.10, {y}]\n" for y in (0.15, 0.25, 0.15, 0.25, 0.15, 0.25))

#: The issue's attacks, each as bytes or text (and the token percent-encoded).
BACKSLASH_COOKIE = b'x="' + b"\\" * 45_000 + b'"'
MANY_COOKIES = b"; ".join(b"c%d=v" % i for i in range(100_000))  # about 1 MB
DOTTED_PROGRAM = "[[step]]\n" + "a" + ".a" * 32_700 + " = 1"  # 64 KiB
DEEP_PROGRAM = "[[step]]\nmove_to = " + "[" * 1000 + "]" * 1000
HUGE_INT_PROGRAM = "[[step]]\nwait_s = " + "9" * 5000
ENCODED_TOKEN_QUERY = b"%74oken=" + "".join(f"%{ord(c):02x}" for c in TOKEN).encode()

#: A request is answered, or a STOP takes effect, within this, s (plus CPU waits).
WITHIN_S = 0.1

#: An attack's pause between two requests, s.
ATTACK_PAUSE_S = 0.01

#: The sampler's period, s.
SAMPLE_EVERY_S = 0.01


@pytest.fixture(scope="module")
def server() -> Iterator[BackgroundServer]:
    with running_server(token=TOKEN) as s:
        yield s


def rss_bytes() -> int:
    with open("/proc/self/statm", encoding="ascii") as f:
        return int(f.read().split()[1]) * 4096


class Sampler:
    """Every :data:`SAMPLE_EVERY_S`, in a thread: the time, the CPU time the server's
    event-loop thread has run and the time this process's threads have waited for a
    CPU (both cumulative), so that any interval's share of each can be read after."""

    def __init__(self, server: BackgroundServer) -> None:
        assert server.thread_id is not None
        self._event_loop = server.thread_id
        #: (time, the event loop's CPU time, each thread's wait for a CPU), s.
        self.samples: list[tuple[float, float, dict[int, float]]] = []
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _sample(self) -> None:
        cpu = cpu_time_s([self._event_loop])
        waited = {tid: run_queue_wait_s([tid]) for tid in process_thread_ids()}
        self.samples.append((time.monotonic(), cpu, waited))

    def _run(self) -> None:
        while not self._done.wait(SAMPLE_EVERY_S):
            self._sample()

    def __enter__(self) -> Sampler:
        self._sample()
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._done.set()
        self._thread.join(TIMEOUT_S)
        self._sample()

    def during(self, start: float, end: float) -> tuple[float, float]:
        """(the event loop's CPU time, the threads' waits for a CPU) from the last sample
        at or before ``start`` to the first at or after ``end``, s."""
        before = max((s for s in self.samples if s[0] <= start), default=self.samples[0])
        after = min((s for s in self.samples if s[0] >= end), default=self.samples[-1])
        waited = sum(w - before[2].get(tid, 0.0) for tid, w in after[2].items())
        return after[1] - before[1], waited


def check_interval(sampler: Sampler, what: str, start: float, end: float) -> None:
    """``what`` lasted from ``start`` to ``end`` (monotonic s): within :data:`WITHIN_S`
    but for the CPU waits meanwhile, and the event loop ran at most WITHIN_S of it."""
    cpu, waited = sampler.during(start, end)
    took = end - start
    excuse = f"(this process's threads waited {waited:.2f} s for a CPU meanwhile)"
    assert took <= WITHIN_S + waited, f"{what} took {took * 1e3:.0f} ms {excuse}"
    assert cpu <= WITHIN_S, (
        f"the event loop ran for {cpu * 1e3:.0f} ms of CPU during the {took * 1e3:.0f} ms "
        f"{what} took"
    )


# ---------------------------------------------------------------------- the driver
class Driver:
    """The driver's socket: a thread reads every message (arrival times of the states)
    and sends "alive" as the page does; the loop's every tick is recorded too."""

    def __init__(self, server: BackgroundServer) -> None:
        self.server = server
        #: When the server's broadcaster put each state out for this socket (monotonic s).
        self.put: list[float] = []
        self._stack = contextlib.ExitStack()
        self.ws: ClientConnection = self._stack.enter_context(
            connect(
                f"{server.base.replace('http://', 'ws://')}/ws?token={TOKEN}",
                open_timeout=TIMEOUT_S,
                max_queue=None,
            )
        )
        hello = recv_until(self.ws, lambda m: m["type"] == "welcome")
        assert hello["role"] == "driver", "another client drives"
        self.key = recv_until(self.ws, lambda m: m["type"] == "client_key")["key"]
        client = server.arm_server.session.by_key(self.key)
        assert client is not None
        put_state = client.outbox.put_state

        def noting_put_state(text: str) -> None:  # in the event loop, as the server runs it
            self.put.append(time.monotonic())
            put_state(text)

        client.outbox.put_state = noting_put_state  # type: ignore[method-assign]
        self.states: list[float] = []
        self.notices: list[dict[str, Any]] = []
        self.ticks: list[dict[str, Any]] = []
        self._done = threading.Event()
        self._threads = [
            threading.Thread(target=self._read, daemon=True),
            threading.Thread(target=self._beat, daemon=True),
        ]
        server.loop.add_listener(self.ticks.append)
        for thread in self._threads:
            thread.start()

    def _read(self) -> None:
        with contextlib.suppress(Exception):
            while not self._done.is_set():
                message = json.loads(self.ws.recv(timeout=TIMEOUT_S))
                if message["type"] == "state":
                    self.states.append(time.monotonic())
                else:
                    self.notices.append(message)

    def _beat(self) -> None:
        while not self._done.wait(0.25):
            with contextlib.suppress(Exception):
                self.ws.send('{"type": "alive"}')

    def close(self) -> None:
        self._done.set()
        self.server.loop.remove_listener(self.ticks.append)
        self._stack.close()
        for thread in self._threads:
            thread.join(TIMEOUT_S)

    def start_program(self) -> None:
        response = httpx.post(
            self.server.base + "/api/program/start",
            json={"text": LONG, "source": "long.program.toml"},
            headers={schema.CLIENT_KEY_HEADER: self.key, "authorization": f"Bearer {TOKEN}"},
            timeout=TIMEOUT_S,
        )
        assert response.status_code == 200, response.text
        wait_until(
            lambda: self.server.loop.telemetry.get("mode") == "move",
            what="the program to move the arm",
        )

    def stop_latency_s(self) -> tuple[float, float, float]:
        """Send STOP; (when it was sent, monotonic s; the time until the loop's
        telemetry shows it acted on it; the time until the arm was at rest after that,
        s)."""
        loop = self.server.loop
        sent = loop.clock.now()
        sent_monotonic = time.monotonic()
        self.ws.send('{"type": "stop"}')
        acted = wait_until(
            lambda: next(
                (t for t in list(self.ticks) if t["t"] + loop.t0 > sent and t["mode"] == "jog"),
                None,
            ),
            what="the program to stop",
        )
        rest = wait_until(
            lambda: next(
                (
                    t
                    for t in list(self.ticks)
                    if t["tick"] > acted["tick"] and t["alpha_rate"] == t["beta_rate"] == 0.0
                ),
                None,
            ),
            what="the arm to come to rest",
        )
        return sent_monotonic, acted["t"] + loop.t0 - sent, rest["t"] - acted["t"]


@contextlib.contextmanager
def driving(server: BackgroundServer) -> Iterator[Driver]:
    wait_at_rest(server)
    driver = Driver(server)
    try:
        yield driver
    finally:
        driver.close()


def longest_gap(arrivals: list[float], start: float, end: float) -> tuple[float, float]:
    """The longest interval between two arrivals (or ``start``, ``end``): its ends."""
    inside = [t for t in arrivals if start <= t <= end]
    edges = [start, *inside, end]
    return max(itertools.pairwise(edges), key=lambda pair: pair[1] - pair[0])


# ---------------------------------------------------------------------- the attacks
def raw_request(server: BackgroundServer, head: bytes) -> tuple[float, bytes]:
    """Send ``head`` on a fresh connection; (seconds until the answer or the close,
    the answer's first bytes)."""
    with socket.create_connection(("127.0.0.1", server.port), timeout=TIMEOUT_S) as s:
        start = time.monotonic()
        with contextlib.suppress(OSError):  # a refusal may close before all is sent
            s.sendall(head)
        try:
            answer = s.recv(64)
        except OSError:
            answer = b""
        return time.monotonic() - start, answer


def get_with(server: BackgroundServer, header: bytes) -> bytes:
    host = b"127.0.0.1:%d" % server.port
    return b"GET /api/state HTTP/1.1\r\nHost: " + host + b"\r\n" + header + b"\r\n\r\n"


def preview(server: BackgroundServer, text: str) -> httpx.Response:
    return httpx.post(
        server.base + "/api/program/preview",
        json={"text": text},
        headers={"authorization": f"Bearer {TOKEN}"},
        timeout=60.0,
    )


class Attack:
    """Runs ``once`` over and over in a thread until stopped; records each run's time
    and result."""

    def __init__(self, once: Callable[[], Any]) -> None:
        self.once = once
        #: (started, monotonic s; how long it took, s; its result) of each run.
        self.runs: list[tuple[float, float, Any]] = []
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._done.is_set():
            start = time.monotonic()
            result = self.once()
            self.runs.append((start, time.monotonic() - start, result))
            self._done.wait(ATTACK_PAUSE_S)

    def __enter__(self) -> Attack:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._done.set()
        self._thread.join(60.0)


def attack_of(name: str, server: BackgroundServer) -> Callable[[], Any]:
    if name == "backslash cookie":
        return lambda: raw_request(server, get_with(server, b"Cookie: " + BACKSLASH_COOKIE))
    if name == "1 MB of cookies":
        return lambda: raw_request(server, get_with(server, b"Cookie: " + MANY_COOKIES))
    if name == "dotted-key program":
        return lambda: preview(server, DOTTED_PROGRAM).status_code
    if name == "deep nesting":
        return lambda: preview(server, DEEP_PROGRAM).status_code
    if name == "huge integer":
        return lambda: preview(server, HUGE_INT_PROGRAM).status_code
    if name == "percent-encoded token":
        host = b"Host: 127.0.0.1:%d\r\nConnection: close\r\n\r\n" % server.port
        head = b"GET /api/state?" + ENCODED_TOKEN_QUERY + b" HTTP/1.1\r\n" + host
        return lambda: raw_request(server, head)
    raise ValueError(name)


ATTACKS = [
    "backslash cookie",
    "1 MB of cookies",
    "dotted-key program",
    "deep nesting",
    "huge integer",
    "percent-encoded token",
]


@pytest.mark.parametrize("name", ATTACKS)
def test_stop_gets_through_and_the_stream_keeps_its_rate_under_attack(
    server: BackgroundServer, name: str
) -> None:
    with driving(server) as driver:
        driver.start_program()
        rss0 = rss_bytes()
        with Sampler(server) as sampler:
            start = time.monotonic()
            with Attack(attack_of(name, server)) as attack:
                wait_until(lambda: attack.runs, what="the attack's first answer")
                time.sleep(0.2)
                sent, acted_s, braking_s = driver.stop_latency_s()
                rss1 = rss_bytes()
                time.sleep(0.2)
            end = time.monotonic()
        put_gap = longest_gap(driver.put, start, end)
        arrival_gap = longest_gap(driver.states, start, end)
    check_interval(sampler, "the STOP to act", sent, sent + acted_s)
    assert braking_s < 1.0, f"the arm braked for {braking_s:.2f} s"
    check_interval(sampler, "the longest gap between states put out", *put_gap)
    _cpu, waited = sampler.during(*arrival_gap)
    took = arrival_gap[1] - arrival_gap[0]
    assert took <= WITHIN_S + waited, (
        f"no state arrived for {took * 1e3:.0f} ms (this process's threads waited "
        f"{waited:.2f} s for a CPU meanwhile)"
    )
    if name in ("backslash cookie", "1 MB of cookies", "percent-encoded token"):
        for started, took, _result in attack.runs:
            check_interval(sampler, "a request", started, started + took)
        answers = {result[1][:12] for _started, _took, result in attack.runs}
        if name == "percent-encoded token":
            assert answers == {b"HTTP/1.1 200"}, answers
        else:
            assert answers <= {b"HTTP/1.1 401", b"HTTP/1.1 431", b""}, answers
    else:
        assert {result for _started, _took, result in attack.runs} == {422}
    assert rss1 - rss0 < 100 * 2**20, f"the server grew by {(rss1 - rss0) / 2**20:.0f} MB"


def test_silent_sockets_do_not_lock_out_a_new_client(server: BackgroundServer) -> None:
    with driving(server) as driver:
        driver.start_program()
        silent = [
            socket.create_connection(("127.0.0.1", server.port), timeout=TIMEOUT_S)
            for _ in range(64)
        ]
        try:
            time.sleep(0.2)  # all of them accepted
            with Sampler(server) as sampler:
                start = time.monotonic()
                page = httpx.get(f"{server.base}/?token={TOKEN}", timeout=TIMEOUT_S)
                loaded = time.monotonic()
                state = httpx.get(
                    server.base + "/api/state",
                    headers={"authorization": f"Bearer {TOKEN}"},
                    timeout=TIMEOUT_S,
                )
                sent, acted_s, braking_s = driver.stop_latency_s()
        finally:
            for s in silent:
                s.close()
    assert page.status_code == 200 and "<html" in page.text.lower()
    assert state.status_code == 200
    _cpu, waited = sampler.during(start, loaded)
    excuse = f"(this process's threads waited {waited:.2f} s for a CPU meanwhile)"
    assert loaded - start <= 1.0 + waited, f"the page took {loaded - start:.2f} s {excuse}"
    check_interval(sampler, "the STOP to act", sent, sent + acted_s)
    assert braking_s < 1.0


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        (DEEP_PROGRAM, 2, "nested more than 20 deep"),
        (HUGE_INT_PROGRAM, 2, "more than 100 digits"),
        (DOTTED_PROGRAM, 2, "dotted key of more than 16 parts"),
    ],
    ids=["deep nesting", "huge integer", "dotted key"],
)
def test_unreadable_programs_are_refused_with_their_line_and_one_log_line(
    server: BackgroundServer,
    text: str,
    line: int,
    words: str,
    caplog: pytest.LogCaptureFixture,
) -> None:
    caplog.set_level(logging.WARNING)
    with driving(server) as driver:
        for path in ("/api/program/preview", "/api/program/start"):
            caplog.clear()
            response = httpx.post(
                server.base + path,
                json={"text": text, "source": "bad.program.toml"},
                headers={"authorization": f"Bearer {TOKEN}", schema.CLIENT_KEY_HEADER: driver.key},
                timeout=TIMEOUT_S,
            )
            body = response.json()
            assert response.status_code == 422 and body["code"] == "unreadable", body
            assert f"bad.program.toml:{line}: " in body["error"] and words in body["error"]
            assert body["problems"][0]["line"] == line
            records = [r for r in caplog.records if r.name.startswith(("armjog", "uvicorn"))]
            assert len(records) == 1, [r.getMessage() for r in records]
            assert records[0].exc_info is None and words in records[0].getMessage()


def test_a_huge_jog_is_refused_and_never_echoed_in_the_telemetry(server: BackgroundServer) -> None:
    with driving(server) as driver:
        driver.ws.send('{"type": "jog", "vx": 1.4e308, "vy": 0.0}')
        error = wait_until(
            lambda: next((m for m in list(driver.notices) if m["type"] == "error"), None),
            what="the refusal",
        )
        time.sleep(0.1)
        commanded = [abs(t["cmd_vx"]) for t in list(driver.ticks)]
    assert error["code"] == "invalid" and "within -10 to 10 m/s" in error["message"]
    assert commanded and max(commanded) == 0.0


def test_every_socket_gets_a_close_frame_on_shutdown() -> None:
    with contextlib.ExitStack() as stack:
        server = stack.enter_context(running_server())
        url = server.base.replace("http://", "ws://") + "/ws"
        sockets = [stack.enter_context(connect(url, open_timeout=TIMEOUT_S)) for _ in range(3)]
        for ws in sockets:
            recv_until(ws, lambda m: m["type"] == "welcome")
        server.stop()
        for ws in sockets:
            with pytest.raises(ConnectionClosed) as closed:
                while True:
                    ws.recv(timeout=TIMEOUT_S)
            assert closed.value.rcvd is not None, "no close frame came"
            assert closed.value.rcvd.code == 1001
            assert closed.value.rcvd.reason == "the armjog server is shutting down"


def test_a_running_program_stops_by_itself_when_the_event_loop_stalls(
    server: BackgroundServer, caplog: pytest.LogCaptureFixture
) -> None:
    """The path nothing on the event loop can block: a stall of the event loop (here a
    callback that sleeps 1.5 s, standing for any work that should not be there) stops
    the server's heartbeat to the jog loop, and the jog loop stops the running program
    by itself, within its heartbeat timeout, while the stall still lasts."""
    stall_s = 1.5
    caplog.set_level(logging.WARNING, logger="armjog.control.loop")
    with driving(server) as driver:
        driver.start_program()
        event_loop = server.arm_server._broadcaster.get_loop()  # type: ignore[union-attr]
        loop = server.loop
        with Sampler(server) as sampler:
            stalled = time.monotonic()
            stalled_clock = loop.clock.now()
            event_loop.call_soon_threadsafe(time.sleep, stall_s)
            acted = wait_until(
                lambda: next(
                    (
                        t
                        for t in list(driver.ticks)
                        if t["t"] + loop.t0 > stalled_clock and t["mode"] != "move"
                    ),
                    None,
                ),
                what="the program to stop",
            )
            acted_s = acted["t"] + loop.t0 - stalled_clock
            rest = wait_until(
                lambda: next(
                    (
                        t
                        for t in list(driver.ticks)
                        if t["tick"] > acted["tick"] and t["alpha_rate"] == t["beta_rate"] == 0.0
                    ),
                    None,
                ),
                what="the arm to come to rest",
            )
        _cpu, waited = sampler.during(stalled, stalled + acted_s)
    # The last heartbeat came up to one state period before the stall began.
    bound_s = MOVE_HEARTBEAT_TIMEOUT_S + 1.0 / schema.STATE_HZ + WITHIN_S
    excuse = f"(this process's threads waited {waited:.2f} s for a CPU meanwhile)"
    assert acted_s <= min(bound_s + waited, stall_s), (
        f"the program went on {acted_s * 1e3:.0f} ms into a {stall_s:g} s stall {excuse}"
    )
    said = [r.getMessage() for r in caplog.records if r.name == "armjog.control.loop"]
    assert any("no heartbeat" in m and "during a move: stopping it" in m for m in said), said
    assert rest["t"] - acted["t"] < 1.0, f"the arm braked for {rest['t'] - acted['t']:.2f} s"


def closed_within(s: socket.socket, timeout_s: float) -> tuple[bool, bytes]:
    """(whether the peer closed ``s`` within ``timeout_s``, what it sent before)."""
    s.settimeout(timeout_s)
    got = b""
    try:
        while chunk := s.recv(4096):
            got += chunk
    except TimeoutError:
        return False, got
    except OSError:
        pass
    return True, got


def test_a_head_not_sent_in_time_is_answered_408_and_closed(
    server: BackgroundServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(connections, "HEAD_TIMEOUT_S", 0.5)
    with (
        socket.create_connection(("127.0.0.1", server.port), timeout=TIMEOUT_S) as silent,
        socket.create_connection(("127.0.0.1", server.port), timeout=TIMEOUT_S) as trickle,
    ):
        start = time.monotonic()
        # A byte every 50 ms, for up to 3 s: a deadline renewed by each byte would never
        # come; the head's deadline closes it.
        trickle.settimeout(0.05)
        closed_after = None
        for byte in itertools.islice(itertools.cycle(b"GET /api/state HTTP/1.1\r\n"), 60):
            try:
                trickle.sendall(bytes([byte]))
                if trickle.recv(4096) == b"":
                    closed_after = time.monotonic() - start
                    break
            except TimeoutError:
                continue
            except OSError:  # closed, answered (a 408) or reset
                closed_after = time.monotonic() - start
                break
        closed, answer = closed_within(silent, TIMEOUT_S)
    assert closed and answer.startswith(b"HTTP/1.1 408"), answer
    assert b"no complete request within 0.5 s" in answer
    assert closed_after is not None and closed_after < 2.0, closed_after


def test_a_head_over_32_kib_is_refused_431(server: BackgroundServer) -> None:
    pad = b"X-Pad: " + b"a" * connections.MAX_HEAD_BYTES + b"\r\n"
    _took, answer = raw_request(server, get_with(server, pad))
    assert answer.startswith(b"HTTP/1.1 431"), answer
    small = b"X-Pad: " + b"a" * (connections.MAX_HEAD_BYTES // 2)
    assert raw_request(server, get_with(server, small))[1].startswith(b"HTTP/1.1 401")


def test_an_address_over_its_limit_closes_its_own_oldest_silent_socket(
    server: BackgroundServer,
) -> None:
    extra = 5
    count = connections.MAX_PER_ADDRESS + extra
    sockets = []
    try:
        for _ in range(count):
            sockets.append(socket.create_connection(("127.0.0.1", server.port), TIMEOUT_S))
            time.sleep(0.01)  # accepted in this order
        time.sleep(0.3)
        closed = [closed_within(s, 0.05)[0] for s in sockets]
    finally:
        for s in sockets:
            s.close()
    assert closed == [True] * extra + [False] * connections.MAX_PER_ADDRESS, closed
