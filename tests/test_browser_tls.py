"""The page over https in a real browser (Playwright, Debian's Chromium by path): a
secure context with the Gamepad API, its WebSocket on wss, jogging, and the token flow.

Chromium maps the name ``armjog.test`` to 127.0.0.2: to the browser that is an address
on the network, not this machine, so over plain http the page is not a secure context
(as on a phone on the LAN), and over https it is. The certificate comes from a test CA
the browser does not know: the contexts ignore certificate errors.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from typing import Any

import pytest

from armjog.server.runner import BackgroundServer, load_tls
from browser_support import (
    CHROMIUM_ARGS,
    BrowserPage,
    new_page,
    require_chromium,
    running_server,
    tip,
    wait_at_rest,
    wait_until,
)
from tls_support import make_certificate

try:
    import playwright.sync_api as playwright_sync
except ImportError:  # pragma: no cover - the test extra installs it
    if os.environ.get("ARMJOG_REQUIRE_BROWSER"):
        raise
    pytest.skip("playwright is not installed (pip install -e '.[test]')", allow_module_level=True)

TOKEN = "browser-tls-token-0123456789abcd"
LAN_NAME = "armjog.test"  # 127.0.0.2 to this browser only


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    path = require_chromium()
    with playwright_sync.sync_playwright() as p:
        b = p.chromium.launch(
            executable_path=path,
            headless=True,
            args=[*CHROMIUM_ARGS, f"--host-resolver-rules=MAP {LAN_NAME} 127.0.0.2"],
        )
        yield b
        b.close()


@pytest.fixture(scope="module")
def certificate(tmp_path_factory: pytest.TempPathFactory) -> Any:
    return make_certificate(tmp_path_factory.mktemp("tls"))


def on_lan(server: BackgroundServer) -> str:
    """The server's token URL under the name the browser takes for a LAN address."""
    return server.url.replace("127.0.0.2", LAN_NAME, 1)


def secure_features(p: Any) -> dict[str, Any]:
    result: dict[str, Any] = p.evaluate(
        """() => ({
            secure: window.isSecureContext,
            gamepads: typeof navigator.getGamepads === 'function',
            socket: window.armjog.connection.url.replace(/\\?tab=[A-Z0-9]+$/, ""),
            protocol: location.protocol,
        })"""
    )
    return result


def jog_right(p: Any, server: BackgroundServer) -> None:
    start = tip(server)
    p.keyboard.down("ArrowRight")
    wait_until(lambda: tip(server)[0] - start[0] > 0.01, what="the key to move the tip")
    p.keyboard.up("ArrowRight")
    rest = wait_at_rest(server)
    assert rest["status"] == "stopped"  # the page sent stop: the socket works both ways
    assert rest["x"] - start[0] > 0.01 and math.dist(start, (rest["x"], rest["y"])) < 0.1


def test_over_https_the_page_is_a_secure_context_on_wss_and_jogs(
    browser: Any, certificate: Any, pages: list[BrowserPage]
) -> None:
    tls = load_tls(certificate.cert, certificate.key)
    with running_server(tls=tls) as server:
        p = new_page(browser, pages, ignore_https_errors=True).open(server.url)
        features = secure_features(p)
        assert features == {
            "secure": True,
            "gamepads": True,
            "socket": f"wss://127.0.0.1:{server.port}/ws",
            "protocol": "https:",
        }
        jog_right(p, server)


def test_on_a_lan_name_only_https_gives_the_gamepad_api_and_the_token_still_works(
    browser: Any, certificate: Any, pages: list[BrowserPage]
) -> None:
    # Plain http on a name that is not this machine: not a secure context, where the
    # Gamepad API's spec (and other browsers than Chromium) give no gamepads.
    with running_server(host="127.0.0.2", token=TOKEN) as server:
        p = new_page(browser, pages).open(on_lan(server))
        features = secure_features(p)
        assert features["secure"] is False, features
        assert features["socket"] == f"ws://{LAN_NAME}:{server.port}/ws"
        p.goto("about:blank")  # before the server goes: no reconnecting to it

    tls = load_tls(certificate.cert, certificate.key)
    with running_server(host="127.0.0.2", token=TOKEN, tls=tls) as server:
        page = new_page(browser, pages, ignore_https_errors=True)
        page.expected.append("status of 401")
        response = page.page.goto(server.base.replace("127.0.0.2", LAN_NAME) + "/")
        assert response is not None and response.status == 401  # no token, no page
        p = page.open(on_lan(server))
        assert "token" not in p.url  # taken out of the address bar; the cookie carries it
        features = secure_features(p)
        assert features == {
            "secure": True,
            "gamepads": True,
            "socket": f"wss://{LAN_NAME}:{server.port}/ws",
            "protocol": "https:",
        }
        jog_right(p, server)
        p.reload()  # the cookie keeps working over https without the token in the URL
        p.wait_for_selector("body[data-conn=open][data-role=driver]")
        jog_right(p, server)
        assert server.arm_server.refused_sockets == 0
