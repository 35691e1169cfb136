"""The runner: binding, the printed URL, and what a shutdown signal does."""

from __future__ import annotations

import signal
import socket
import time

import pytest

from armjog.config import default_config
from armjog.server import runner
from armjog.server.app import arm_name, create_app
from armjog.server.runner import ArmUvicorn, bind, page_url, uvicorn_config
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
