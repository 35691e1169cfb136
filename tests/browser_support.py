"""Helpers shared by the server and browser tests: waiting, talking to a running server,
and launching Debian's Chromium for Playwright.

Browser tests skip, with the reason, only where Chromium is missing and
``ARMJOG_REQUIRE_BROWSER`` is unset; CI sets it, and then a missing Chromium fails.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar

import httpx
import pytest

from armjog.config import default_config
from armjog.server.runner import BackgroundServer

T = TypeVar("T")

#: Generous: the tests must pass on a loaded two-core machine.
TIMEOUT_S = 15.0

CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-dev-shm-usage",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-default-apps",
    "--disable-sync",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-features=Translate,MediaRouter,OptimizationHints",
    # The page stops the arm when hidden; a headless page must count as visible.
    "--disable-background-timer-throttling",
    "--disable-renderer-backgrounding",
    "--disable-backgrounding-occluded-windows",
]


def wait_until(
    condition: Callable[[], T], timeout_s: float = TIMEOUT_S, what: str = "condition"
) -> T:
    """Poll ``condition`` until it returns something truthy; return that."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.02)


@contextmanager
def running_server(**options: Any) -> Iterator[BackgroundServer]:
    """A real uvicorn server on loopback, port 0, driving the simulated desk arm."""
    config = options.pop("config", None) or default_config()
    with BackgroundServer(config, **options) as server:
        yield server


def ws_url(server: BackgroundServer, token: str | None = None) -> str:
    url = server.base.replace("http://", "ws://", 1) + "/ws"
    return f"{url}?token={token}" if token else url


def api_state(server: BackgroundServer, **kwargs: Any) -> dict[str, Any]:
    response = httpx.get(server.base + "/api/state", timeout=TIMEOUT_S, **kwargs)
    response.raise_for_status()
    result: dict[str, Any] = response.json()
    return result


def telemetry(server: BackgroundServer) -> dict[str, Any]:
    """The loop's latest telemetry, read in-process."""
    return dict(server.loop.telemetry)


def tip(server: BackgroundServer) -> tuple[float, float]:
    t = server.loop.telemetry
    return t["x"], t["y"]


def wait_at_rest(server: BackgroundServer, timeout_s: float = TIMEOUT_S) -> dict[str, Any]:
    """Wait until the joints stand still (rates zero, targets unchanged for 50 ms);
    return the telemetry then."""
    previous: dict[str, Any] = {}

    def resting() -> dict[str, Any] | None:
        nonlocal previous
        t = dict(server.loop.telemetry)
        still = (
            t
            and t["alpha_rate"] == 0.0
            and t["beta_rate"] == 0.0
            and previous.get("joints") == t["joints"]
            and t["tick"] - previous.get("tick", t["tick"]) >= 5
        )
        if not still:
            previous = t
            time.sleep(0.05)
            return None
        return t

    return wait_until(resting, timeout_s, "the arm to come to rest")


def recv_until(
    ws: Any, predicate: Callable[[dict[str, Any]], bool], timeout_s: float = TIMEOUT_S
) -> dict[str, Any]:
    """Read messages from a websockets sync client until one satisfies ``predicate``."""
    deadline = time.monotonic() + timeout_s
    while True:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise AssertionError("timed out waiting for a matching message")
        message = json.loads(ws.recv(timeout=remaining))
        if predicate(message):
            return message


# ---------------------------------------------------------------------- Chromium
def chromium_path() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def require_chromium() -> str:
    """Chromium's path; skip the test if it is missing, unless CI requires it."""
    path = chromium_path()
    if path is None:
        message = "Debian's chromium is not installed (apt-get install chromium)"
        if os.environ.get("ARMJOG_REQUIRE_BROWSER"):
            pytest.fail(f"ARMJOG_REQUIRE_BROWSER is set but {message}")
        pytest.skip(message)
    return path


def launch_chromium(playwright: Any) -> Any:
    """Headless Chromium by path (Playwright cannot download browsers here)."""
    return playwright.chromium.launch(
        executable_path=require_chromium(), headless=True, args=CHROMIUM_ARGS
    )


#: Replaces the Gamepad API with one pad whose stick the test sets through
#: ``window.__testPad.axes``.
FAKE_GAMEPAD_SCRIPT = """
(() => {
  const pad = {
    id: "Test pad (STANDARD GAMEPAD)", index: 0, connected: true, mapping: "standard",
    timestamp: 0, axes: [0, 0, 0, 0],
    buttons: Array.from({ length: 17 }, () => ({ pressed: false, touched: false, value: 0 })),
  };
  window.__testPad = pad;
  Object.defineProperty(navigator, "getGamepads", { value: () => [pad], configurable: true });
})();
"""
