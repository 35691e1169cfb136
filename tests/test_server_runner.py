"""The runner: binding, the printed URL, and what a shutdown signal does."""

from __future__ import annotations

import concurrent.futures
import signal
import socket
import time

import pytest
from websockets.sync.client import connect

from armjog.config import default_config
from armjog.server import runner
from armjog.server.app import arm_name, create_app
from armjog.server.connections import PacedWebSocketProtocol
from armjog.server.runner import ArmUvicorn, bind, page_url, uvicorn_config
from browser_support import TIMEOUT_S, recv_until, running_server, ws_url
from jog_support import sim_loop


def test_bind_port_zero_picks_a_free_port() -> None:
    with bind("127.0.0.1", 0) as sock:
        host, port = sock.getsockname()
        assert host == "127.0.0.1" and port > 0
        with pytest.raises(OSError), bind("127.0.0.1", port):
            pass


def test_bind_ipv6_loopback() -> None:
    if not socket.has_ipv6:
        pytest.skip("no IPv6 here")
    try:
        sock = bind("::1", 0)
    except OSError as exc:
        pytest.skip(f"IPv6 loopback unavailable: {exc}")
    with sock:
        assert sock.family == socket.AF_INET6


def test_page_urls(monkeypatch: pytest.MonkeyPatch) -> None:
    assert page_url("127.0.0.1", 8765) == "http://127.0.0.1:8765/"
    assert page_url("::1", 80) == "http://[::1]:80/"
    assert page_url("localhost", 1, "abc") == "http://localhost:1/?token=abc"
    # Bound to every interface: the URL names an address a phone can use.
    monkeypatch.setattr(
        runner, "_lan_address", lambda version: "192.168.7.9" if version == 4 else "fd00::9"
    )
    assert page_url("0.0.0.0", 8765, "t") == "http://192.168.7.9:8765/?token=t"
    assert page_url("::", 8765) == "http://[fd00::9]:8765/"


def test_a_signal_stops_the_arm_first_and_a_second_forces_the_exit() -> None:
    loop = sim_loop(default_config())
    stopped = []
    loop.stop = lambda **kw: stopped.append(kw) or 0  # type: ignore[method-assign]
    server = ArmUvicorn(uvicorn_config(create_app(loop), None), loop)
    server.handle_exit(signal.SIGTERM, None)
    assert server.should_exit and not server.force_exit
    server.handle_exit(signal.SIGINT, None)
    assert server.force_exit
    deadline = time.monotonic() + 5
    while len(stopped) < 2 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert stopped == [{"source": "signal"}, {"source": "signal"}]
    assert server._captured_signals == []  # not re-raised after a clean shutdown


def test_arm_names() -> None:
    assert arm_name("<built-in desk arm>") == "built-in desk arm"
    assert arm_name("configs/so101.toml") == "so101.toml"


def test_shutdown_right_after_the_peer_closed_its_websocket() -> None:
    """The server shuts down between a WebSocket peer's close frame and the end of its
    connection (the close answered, the transport closing): that connection's shutdown
    sends nothing more and raises nothing. Driven on the server's own event loop with
    the peer's real close frame, so the interleaving is not left to timing (a server
    that shut down in that window under load ended with InvalidState and exit code 1)."""
    with (
        running_server() as server,
        connect(ws_url(server), open_timeout=TIMEOUT_S, max_queue=None) as ws,
    ):
        recv_until(ws, lambda m: m["type"] == "welcome")
        connections = server.server.server_state.connections
        conns = [c for c in connections if isinstance(c, PacedWebSocketProtocol)]
        assert len(conns) == 1, conns
        protocol = conns[0]
        done: concurrent.futures.Future[None] = concurrent.futures.Future()

        def close_then_shut_down() -> None:
            try:
                # a client's close frame, code 1000, masked with a zero key
                protocol.data_received(b"\x88\x82\x00\x00\x00\x00\x03\xe8")
                assert protocol.transport.is_closing()
                protocol.shutdown()
                done.set_result(None)
            except BaseException as exc:  # (reported in the test's thread)
                done.set_exception(exc)

        protocol.loop.call_soon_threadsafe(close_then_shut_down)
        done.result(timeout=TIMEOUT_S)
