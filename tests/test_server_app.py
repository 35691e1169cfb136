"""The server on a real uvicorn over loopback: the API, the socket protocol, the driver
seat, the bounds on messages, the access policy and shutdown."""

from __future__ import annotations

import json
import re
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import httpx
import pytest
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import ClientConnection, connect

from armjog.backends.base import Backend
from armjog.config import default_config
from armjog.control.loop import JogLoop
from armjog.errors import BackendIOError
from armjog.moves.telemetry import LOG_KEYS
from armjog.server import schema
from armjog.server.auth import AccessPolicy
from armjog.server.runner import BackgroundServer
from browser_support import (
    TIMEOUT_S,
    api_state,
    recv_until,
    running_server,
    tip,
    wait_at_rest,
    wait_until,
    ws_url,
)
from jog_support import sim_loop
from peers.machine import process_thread_ids, run_queue_wait_s

TOKEN = "test-token-0123456789abcdef"


def ws_connect(server: BackgroundServer, **kwargs: Any) -> ClientConnection:
    """A client that buffers everything, so closing never waits on unread messages."""
    return connect(
        ws_url(server), open_timeout=TIMEOUT_S, max_queue=None, close_timeout=5, **kwargs
    )


def welcome(ws: ClientConnection) -> dict[str, Any]:
    return recv_until(ws, lambda m: m["type"] == "welcome")


def jog_for(ws: ClientConnection, vx: float, vy: float, seconds: float) -> None:
    """Send jog messages at 40 Hz for ``seconds``."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        ws.send(json.dumps({"type": "jog", "vx": vx, "vy": vy}))
        time.sleep(0.025)


def jog_until(
    ws: ClientConnection, vx: float, vy: float, done: Callable[[], bool], what: str
) -> None:
    """Send jog messages at 40 Hz until ``done()`` (at most TIMEOUT_S). Not a fixed
    time: on a loaded machine the loop gets fewer ticks, or a late jog lets the
    watchdog brake, and a fixed time then covers less distance than it does here."""
    deadline = time.monotonic() + TIMEOUT_S
    while not done():
        assert time.monotonic() < deadline, f"timed out after {TIMEOUT_S} s waiting for {what}"
        ws.send(json.dumps({"type": "jog", "vx": vx, "vy": vy}))
        time.sleep(0.025)


def error_with(code: str) -> Any:
    return lambda m: m["type"] == "error" and m["code"] == code


# ---------------------------------------------------------------------- HTTP
def test_page_and_static_files_are_served_with_security_headers(server: BackgroundServer) -> None:
    page = httpx.get(server.base + "/", timeout=TIMEOUT_S)
    assert page.status_code == 200
    assert page.headers["content-type"].startswith("text/html")
    assert '<script type="module" src="/static/main.js">' in page.text
    csp = page.headers["content-security-policy"]
    assert "default-src 'self'" in csp and "frame-ancestors 'none'" in csp
    assert page.headers["x-frame-options"] == "DENY"
    assert page.headers["referrer-policy"] == "no-referrer"
    for name in ("main.js", "view.js", "drive.js", "connection.js", "panel.js", "style.css"):
        r = httpx.get(f"{server.base}/static/{name}", timeout=TIMEOUT_S)
        assert r.status_code == 200, name
        kind = "text/css" if name.endswith(".css") else "text/javascript"
        assert r.headers["content-type"].startswith(kind), name
    assert httpx.get(server.base + "/docs", timeout=TIMEOUT_S).status_code == 404


def test_api_state_has_telemetry_geometry_and_the_region(server: BackgroundServer) -> None:
    state = wait_until(lambda: (s := api_state(server))["telemetry"] and s, what="telemetry")
    assert set(LOG_KEYS) <= set(state["telemetry"])  # the same keys as armjog drive writes
    assert {"cmd_seq", "manipulability", "joints", "tick"} <= set(state["telemetry"])
    arm = state["arm"]
    assert arm["l1"] == 0.2 and arm["l2"] == 0.15 and arm["floor_m"] == 0.0
    assert arm["joints"]["alpha"]["max_deg"] == pytest.approx(180.0)
    ws = state["workspace"]
    assert ws["reach"] == pytest.approx(0.35)
    assert ws["grid"]["cols"] > 100 and ws["grid"]["bits"]
    assert len(ws["singular_rings"]) == 2
    assert state["session"] == {"driver": None, "clients": 0, "max_clients": 16}
    assert state["server"]["backend"] == "sim"
    assert state["server"]["loop_scheduling"] == "normal"  # no realtime_priority configured
    assert state["server"]["arm_name"] == "built-in desk arm"
    assert state["server"]["state_hz"] >= 30


def test_foreign_host_header_is_refused_on_loopback(server: BackgroundServer) -> None:
    r = httpx.get(server.base + "/api/state", headers={"host": "evil.example"}, timeout=TIMEOUT_S)
    assert r.status_code == 421
    assert "this machine's own name" in r.text


# ---------------------------------------------------------------------- the socket
def test_jog_moves_the_tip_and_stop_stops_it(server: BackgroundServer) -> None:
    with ws_connect(server) as ws:
        hello = welcome(ws)
        assert hello["role"] == "driver" and hello["protocol"] == schema.PROTOCOL_VERSION
        x0, y0 = tip(server)
        jog_until(ws, 0.05, 0.0, lambda: tip(server)[0] - x0 > 0.008, "the tip to move right")
        x1, y1 = tip(server)
        assert x1 - x0 > 0.008 and abs(y1 - y0) < 0.3 * (x1 - x0)
        ws.send(json.dumps({"type": "stop"}))
        rest = wait_at_rest(server)
        assert rest["status"] == "stopped"
        message = recv_until(
            ws, lambda m: m["type"] == "state" and m["telemetry"]["status"] == "stopped"
        )
        assert message["session"]["driver"]["id"] == hello["client"]["id"]


def test_state_is_streamed_at_30_hz_or_more(server: BackgroundServer) -> None:
    with ws_connect(server) as ws:
        welcome(ws)
        recv_until(ws, lambda m: m["type"] == "state")
        # 30 a second, but for the time this process's threads waited for a CPU (the
        # event loop's, the client's, one holding the GIL they need): a loaded machine
        # gave 24 in a second (as check_rate in test_backend_loop does for the loop).
        threads = process_thread_ids()
        waited0 = run_queue_wait_s(threads)
        start = time.monotonic()
        count = 0
        while time.monotonic() - start < 1.0:
            if json.loads(ws.recv(timeout=TIMEOUT_S))["type"] == "state":
                count += 1
        elapsed = time.monotonic() - start
        waited = run_queue_wait_s(threads) - waited0
        assert count >= 30 * max(0.0, min(1.0, elapsed) - waited), (
            f"{count} states in {elapsed:.2f} s (threads waited {waited:.2f} s for a CPU)"
        )


def test_stale_jogs_time_out(server: BackgroundServer) -> None:
    with ws_connect(server) as ws:
        welcome(ws)
        ws.send(json.dumps({"type": "jog", "vx": 0.05, "vy": 0.0}))  # once, then silence
        recv_until(ws, lambda m: m["type"] == "state" and m["telemetry"]["status"] == "timeout")
        wait_at_rest(server)


def test_invalid_message_gets_an_error_and_stops(server: BackgroundServer) -> None:
    with ws_connect(server) as ws:
        welcome(ws)
        jog_for(ws, 0.05, 0.0, 0.2)
        ws.send('{"type": "jog", "vx": "fast", "vy": 0}')
        error = recv_until(ws, error_with("invalid"))
        assert "vx must be a finite number" in error["message"] and error["stopped"] is True
        recv_until(ws, lambda m: m["type"] == "state" and m["telemetry"]["status"] == "rejected")
        assert server.loop.rejected == 1
        wait_at_rest(server)
        ws.send(b"\x00\x01")
        error = recv_until(ws, error_with("invalid"))
        assert "binary frames" in error["message"]


def test_oversized_message_is_refused_without_disturbing_the_loop(server: BackgroundServer) -> None:
    with ws_connect(server) as ws:
        welcome(ws)
        jog_for(ws, 0.04, 0.0, 0.2)
        # Every tick from here on: the refusal must neither stop nor reject (a single
        # look at the latest tick after the error raced the watchdog on a loaded machine:
        # the test's own pause could outlast command_timeout_s).
        seen: list[dict[str, Any]] = []
        server.loop.add_listener(seen.append)
        ws.send(json.dumps({"type": "jog", "vx": 0.04, "vy": 0.0, "pad": "x" * 5000}))
        jog_for(ws, 0.04, 0.0, 0.1)
        error = recv_until(ws, error_with("too_large"))
        assert f"limit is {schema.MAX_MESSAGE_BYTES} bytes" in error["message"]
        assert error["stopped"] is False
        assert server.loop.rejected == 0
        after = len(seen)
        jog_until(
            ws,
            0.04,
            0.0,
            lambda: any(t["status"] in ("ok", "scaled") for t in seen[after:]),
            "jogging after the refusal",
        )  # still jogging
        server.loop.remove_listener(seen.append)
        statuses = {t["status"] for t in seen}
        assert statuses <= {"ok", "scaled", "timeout"}, statuses  # never stopped or rejected
        ws.send(json.dumps({"type": "stop"}))
        wait_at_rest(server)


def test_a_frame_beyond_the_transport_limit_closes_the_socket_and_stops(
    server: BackgroundServer,
) -> None:
    with ws_connect(server, max_size=None) as ws:
        welcome(ws)
        jog_for(ws, 0.04, 0.0, 0.2)
        ws.send("x" * 200_000)
        with pytest.raises(ConnectionClosed) as closed:
            while True:
                ws.recv(timeout=TIMEOUT_S)
        assert closed.value.rcvd is not None and closed.value.rcvd.code == 1009
    rest = wait_at_rest(server)
    assert rest["status"] in ("stopped", "timeout")
    assert server.arm_server.session.driver is None


def test_a_flood_is_rate_limited_but_stop_always_gets_through(server: BackgroundServer) -> None:
    with ws_connect(server) as ws:
        welcome(ws)
        threads = process_thread_ids()  # the loop's, the server's, this one, the client's
        waited0 = run_queue_wait_s(threads)
        t0 = dict(server.loop.telemetry)
        wall0 = time.monotonic()
        for _ in range(1000):
            ws.send('{"type": "jog", "vx": 0.02, "vy": 0.0}')
        ws.send('{"type": "stop"}')
        error = recv_until(ws, error_with("rate_limited"))
        assert error["stopped"] is False
        rest = wait_at_rest(server)
        assert rest["status"] == "stopped"
        # The loop kept its rate: ticks advanced with the wall clock, but for the time
        # this process's threads waited for a CPU (a loaded machine's, not the flood's:
        # the loop's thread, or one holding the GIL it needs, such as the server's
        # parsing the flood; under load the flood's own time was mostly that).
        elapsed = time.monotonic() - wall0
        waited = run_queue_wait_s(threads) - waited0
        ticks = server.loop.telemetry["tick"] - t0["tick"]
        assert ticks >= 0.5 * max(0.0, elapsed - waited) * server.loop.config.rate_hz, (
            f"{ticks} ticks in {elapsed:.2f} s (threads waited {waited:.2f} s for a CPU)"
        )
        assert server.loop.rejected == 0
        # Only one rate-limit notice per second, not one per dropped message.
        ws.send('{"type": "jog", "vx": 0.0, "vy": 0.0}')
        errors = 0
        end = time.monotonic() + 0.3
        while time.monotonic() < end:
            try:
                if json.loads(ws.recv(timeout=0.1))["type"] == "error":
                    errors += 1
            except TimeoutError:
                pass
        assert errors <= 1


def test_second_client_views_until_it_takes_over(server: BackgroundServer) -> None:
    with ws_connect(server) as first, ws_connect(server) as second:
        one, two = welcome(first), welcome(second)
        assert one["role"] == "driver" and two["role"] == "viewer"
        x0, _ = tip(server)
        jog_for(second, 0.05, 0.0, 0.2)
        error = recv_until(second, error_with("not_driver"))
        assert "send take_over" in error["message"] and error["stopped"] is False
        assert tip(server)[0] == pytest.approx(x0, abs=1e-9)  # the viewer did not move it

        second.send(json.dumps({"type": "take_over"}))
        role = recv_until(second, lambda m: m["type"] == "role")
        assert role["role"] == "driver"
        lost = recv_until(first, lambda m: m["type"] == "role")
        assert lost["role"] == "viewer" and "took over" in lost["reason"]
        state = recv_until(
            first,
            lambda m: (
                m["type"] == "state"
                and m["session"]["driver"] is not None
                and m["session"]["driver"]["id"] == two["client"]["id"]
            ),
        )
        assert state["session"]["clients"] == 2
        jog_until(second, 0.05, 0.0, lambda: tip(server)[0] > x0 + 0.005, "the new driver")
        jog_for(first, -0.05, 0.0, 0.1)  # the old driver is a viewer now
        recv_until(first, error_with("not_driver"))


def test_a_viewers_stop_stops_the_arm_and_unseats_the_driver(server: BackgroundServer) -> None:
    with ws_connect(server) as driver, ws_connect(server) as viewer:
        welcome(driver), welcome(viewer)
        jog_for(driver, 0.05, 0.0, 0.2)
        viewer.send(json.dumps({"type": "stop"}))
        lost = recv_until(driver, lambda m: m["type"] == "role")
        assert lost["role"] == "viewer" and "pressed STOP" in lost["reason"]
        jog_for(driver, 0.05, 0.0, 0.1)
        recv_until(driver, error_with("not_driver"))
        assert wait_at_rest(server)["status"] == "stopped"
        assert server.arm_server.session.driver is None


def test_a_take_over_holds_when_the_old_driver_lets_go(server: BackgroundServer) -> None:
    """The page that loses the seat mid-jog sends a stop as it lets go of its held
    inputs: that stop stops the arm but does not unseat the new driver."""
    with ws_connect(server) as first, ws_connect(server) as second:
        welcome(first)
        two = welcome(second)
        jog_for(first, 0.05, 0.0, 0.2)
        second.send(json.dumps({"type": "take_over"}))
        assert recv_until(second, lambda m: m["type"] == "role")["role"] == "driver"
        assert recv_until(first, lambda m: m["type"] == "role")["role"] == "viewer"
        first.send(json.dumps({"type": "stop"}))  # what the page's dead-man logic sends
        wait_at_rest(server)
        driver = server.arm_server.session.driver
        assert driver is not None and driver.id == two["client"]["id"]
        x0, _ = tip(server)
        jog_until(second, 0.05, 0.0, lambda: tip(server)[0] > x0 + 0.005, "still driving")


def test_the_driver_leaving_stops_the_arm_and_frees_the_seat(server: BackgroundServer) -> None:
    with ws_connect(server) as driver, ws_connect(server) as viewer:
        assert welcome(driver)["role"] == "driver"
        assert welcome(viewer)["role"] == "viewer"
        jog_for(driver, 0.05, 0.0, 0.2)
        driver.close()
        # The driver left mid-jog: the arm stops, and nobody drives (no surprise promotion).
        assert wait_at_rest(server)["status"] == "stopped"
        state = recv_until(viewer, lambda m: m["type"] == "state" and m["session"]["clients"] == 1)
        assert state["session"]["driver"] is None
        with ws_connect(server) as newcomer:  # a new client takes the free seat
            assert welcome(newcomer)["role"] == "driver"


def test_release_gives_up_the_seat(server: BackgroundServer) -> None:
    with ws_connect(server) as ws:
        welcome(ws)
        ws.send(json.dumps({"type": "release"}))
        role = recv_until(ws, lambda m: m["type"] == "role")
        assert role["role"] == "viewer"
        ws.send(json.dumps({"type": "take_over"}))
        assert recv_until(ws, lambda m: m["type"] == "role")["role"] == "driver"


def test_too_many_clients_are_turned_away() -> None:
    with (
        running_server(max_clients=2) as server,
        ws_connect(server) as a,
        ws_connect(server) as b,
    ):
        welcome(a), welcome(b)
        with ws_connect(server) as c:
            error = recv_until(c, error_with("too_many_clients"))
            assert "2 clients are connected" in error["message"]
            with pytest.raises(ConnectionClosed) as closed:
                c.recv(timeout=TIMEOUT_S)
            assert closed.value.rcvd is not None and closed.value.rcvd.code == 1013


def test_cross_origin_websocket_is_refused(server: BackgroundServer) -> None:
    with pytest.raises(InvalidStatus) as refused:
        ws_connect(server, origin="http://evil.example")  # type: ignore[arg-type]
    assert refused.value.response.status_code == 403
    assert server.arm_server.refused_sockets == 1
    own = server.base.lower()
    with ws_connect(server, origin=own) as ws:  # type: ignore[arg-type]
        assert welcome(ws)["role"] == "driver"


# ---------------------------------------------------------------------- off loopback
def test_off_loopback_every_request_needs_the_token() -> None:
    with running_server(host="127.0.0.2", token=TOKEN) as server:
        assert TOKEN in server.url and server.url.startswith("http://127.0.0.2:")
        for path in ("/", "/api/state", "/static/main.js"):
            r = httpx.get(server.base + path, timeout=TIMEOUT_S)
            assert r.status_code == 401, path
            assert TOKEN not in r.text
        assert (
            httpx.get(server.base + "/?token=wrong-0123456789abc", timeout=TIMEOUT_S).status_code
            == 401
        )

        page = httpx.get(server.url, timeout=TIMEOUT_S)
        assert page.status_code == 200
        cookie = page.headers["set-cookie"]
        assert "HttpOnly" in cookie and "SameSite=Strict" in cookie
        assert "Secure" not in cookie  # plain http: a Secure cookie would never come back
        value = cookie.split(";", 1)[0].split("=", 1)[1]
        assert TOKEN not in cookie and value == AccessPolicy(TOKEN, "0.0.0.0").cookie(server.port)
        jar = {f"armjog_token_{server.port}": value}
        assert (
            httpx.get(server.base + "/api/state", cookies=jar, timeout=TIMEOUT_S).status_code == 200
        )
        bearer = {"authorization": f"Bearer {TOKEN}"}
        assert (
            httpx.get(server.base + "/api/state", headers=bearer, timeout=TIMEOUT_S).status_code
            == 200
        )

        with pytest.raises(InvalidStatus) as refused:
            connect(ws_url(server), open_timeout=TIMEOUT_S)
        assert refused.value.response.status_code == 403
        with connect(ws_url(server, TOKEN), open_timeout=TIMEOUT_S) as ws:
            assert welcome(ws)["role"] == "driver"
        header = {"cookie": f"armjog_token_{server.port}={value}"}
        with connect(ws_url(server), additional_headers=header, open_timeout=TIMEOUT_S) as ws:
            assert welcome(ws)["role"] == "driver"


# ---------------------------------------------------------------------- any backend
class RecordingBackend(Backend):
    """A backend the server knows nothing about: records targets, fails on request."""

    kind = "recording"

    def __init__(self, start: Mapping[str, float]) -> None:
        super().__init__(tuple(start))
        self.writes: list[dict[str, float]] = []
        self.broken = False
        self.stopped = self.closed = False

    def connect(self) -> None:
        if self.broken:
            raise BackendIOError("the recording bus is unplugged")
        self.closed = False

    def write_targets(self, targets_rad: Mapping[str, float]) -> None:
        if self.broken:
            raise BackendIOError("the recording bus is unplugged")
        self.writes.append(dict(targets_rad))

    def stop(self) -> None:
        self.stopped = True

    def close(self) -> None:
        self.closed = True


def test_any_backend_works_and_a_fault_is_reported() -> None:
    config = default_config()
    backend = RecordingBackend(config.start)
    loop = JogLoop(config, backend)
    with running_server(config=config, loop=loop) as server, ws_connect(server) as ws:
        welcome(ws)
        jog_until(
            ws,
            0.0,
            -0.05,
            lambda: bool(backend.writes) and backend.writes[-1]["alpha"] != config.start["alpha"],
            "the recording backend to be driven",
        )
        assert api_state(server)["server"]["backend"] == "recording"
        backend.broken = True
        state = recv_until(ws, lambda m: m["type"] == "state" and m["telemetry"]["fault"])
        assert "unplugged" in state["telemetry"]["fault"]
        assert state["telemetry"]["status"] == "fault"
        assert "unplugged" in api_state(server)["telemetry"]["fault"]
        backend.broken = False
        recv_until(ws, lambda m: m["type"] == "state" and m["telemetry"]["fault"] is None)
    assert backend.stopped and backend.closed


def test_shutdown_stops_the_arm_and_closes_the_backend() -> None:
    server = BackgroundServer(default_config()).start()
    with ws_connect(server) as ws:
        welcome(ws)
        jog_for(ws, 0.05, 0.0, 0.3)
        server.stop()
    assert not server.loop.backend.connected  # type: ignore[attr-defined]
    assert server.loop.at_rest()
    assert server.loop.telemetry["alpha_rate"] == 0.0 and server.loop.telemetry["beta_rate"] == 0.0


def test_state_hz_below_30_is_refused() -> None:
    from armjog.server.app import create_app

    with pytest.raises(ValueError, match="at least 30"):
        create_app(sim_loop(default_config()), state_hz=10)


def test_the_page_takes_the_servers_limits_from_the_state(server: BackgroundServer) -> None:
    """The page's limits for keyframe waits and names come from /api/state's server
    block: written once, in the schema, not copied into the page's scripts."""
    limits = httpx.get(server.base + "/api/state", timeout=TIMEOUT_S).json()["server"]
    assert limits["max_wait_s"] == schema.MAX_WAIT_S
    assert limits["max_name_chars"] == schema.MAX_NAME_CHARS
    assert limits["max_keyframes"] == schema.MAX_KEYFRAMES
    static = Path(schema.__file__).with_name("static")
    for name in ("teach.js", "program.js", "main.js", "index.html"):
        text = (static / name).read_text(encoding="utf-8")
        for value in (schema.MAX_WAIT_S, schema.MAX_NAME_CHARS, schema.MAX_KEYFRAMES):
            assert not re.search(rf"(?<![\w.]){value:g}(?![\w.])", text), (name, value)
