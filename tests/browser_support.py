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
    """A real uvicorn server on loopback, port 0, driving the simulated desk arm; yielded
    once its loop has ticked (before that its telemetry is empty)."""
    config = options.pop("config", None) or default_config()
    with BackgroundServer(config, **options) as server:
        wait_until(lambda: "tick" in server.loop.telemetry, what="the loop's first tick")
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


# ---------------------------------------------------------------------- pages
class BrowserPage:
    """A page in its own browser context, with its console errors collected.

    Args:
        browser: A Playwright browser.
        **context_options: For ``browser.new_context`` (viewport 1280×800 by default).
    """

    def __init__(self, browser: Any, **context_options: Any) -> None:
        options = {"viewport": {"width": 1280, "height": 800}, **context_options}
        self.context = browser.new_context(**options)
        self.page = self.context.new_page()
        self.page.set_default_timeout(int(TIMEOUT_S * 1000))
        self.errors: list[str] = []
        #: Console errors containing one of these are expected (a refused request).
        self.expected: list[str] = []
        self.page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))
        self.page.on("console", self._console)

    def _console(self, message: Any) -> None:
        if message.type == "error" and not any(e in message.text for e in self.expected):
            self.errors.append(message.text)

    def open(self, url: str, role: str = "driver") -> Any:
        """Load the page and wait until it is connected with ``role``; the Playwright page."""
        self.page.goto(url)
        self.page.wait_for_selector(f"body[data-conn=open][data-role={role}]")
        return self.page

    def close(self) -> None:
        self.context.close()


def screen_point(page: Any, x: float, y: float) -> tuple[float, float]:
    """Where the workspace point (x, y), m, is on the screen (CSS px, for the mouse)."""
    sx, sy = page.evaluate(
        """([x, y]) => {
            const r = document.getElementById('workspace').getBoundingClientRect();
            const [px, py] = window.armjog.view.px(x, y);
            return [r.left + px, r.top + py];
        }""",
        [x, y],
    )
    return float(sx), float(sy)


def canvas_colours(page: Any, points: list[tuple[float, float]]) -> list[tuple[int, int, int]]:
    """The workspace canvas's colours at world points (m), once the latest frame is drawn."""
    page.wait_for_function("!window.armjog.view.dirty")
    colours = page.evaluate(
        """(points) => {
            const view = window.armjog.view;
            const ctx = view.canvas.getContext('2d');
            return points.map(([x, y]) => {
                const [px, py] = view.px(x, y);
                const [dx, dy] = [Math.round(px * view.dpr), Math.round(py * view.dpr)];
                const d = ctx.getImageData(dx, dy, 1, 1).data;
                return [d[0], d[1], d[2]];
            });
        }""",
        [list(p) for p in points],
    )
    return [tuple(c) for c in colours]


def new_page(browser: Any, pages: list[BrowserPage], **options: Any) -> BrowserPage:
    """A new page in its own context, added to ``pages`` (the fixture checks its errors)."""
    page = BrowserPage(browser, **options)
    pages.append(page)
    return page


def phone_page(browser: Any, pages: list[BrowserPage], size: tuple[int, int]) -> BrowserPage:
    """A new page as a phone of ``size`` (width, height CSS px) shows it: touch, mobile."""
    width, height = size
    return new_page(
        browser,
        pages,
        viewport={"width": width, "height": height},
        has_touch=True,
        is_mobile=True,
    )


# ---------------------------------------------------------------------- fixture bodies
# The browser test modules define their fixtures as one-line ``yield from`` these.
def chromium_session(playwright_sync: Any) -> Iterator[Any]:
    """A headless Chromium for a module's tests (skips per :func:`require_chromium`)."""
    require_chromium()
    with playwright_sync.sync_playwright() as p:
        b = launch_chromium(p)
        yield b
        b.close()


def collected_pages() -> Iterator[list[BrowserPage]]:
    """The pages a test opens; none of them may log an unexpected error."""
    opened: list[BrowserPage] = []
    yield opened
    errors = [e for p in opened for e in p.errors]
    for p in opened:
        p.close()
    assert not errors, errors


#: The controls shown that STOP (pinned over a phone's screen) covers now, at the
#: page's scroll: their ids (or the start of their HTML).
UNDER_STOP = """() => {
  const stop = document.getElementById('stop').getBoundingClientRect();
  const selector = 'button, input, select, textarea, [role=tab], #joystick, .slider';
  const under = [];
  for (const e of document.querySelectorAll(selector)) {
    if (e.id === 'stop' || e.closest('[hidden]') || e.getClientRects().length === 0) continue;
    const r = e.getBoundingClientRect();
    if (r.width === 0 || r.height === 0) continue;
    const across = Math.min(r.right, stop.right) - Math.max(r.left, stop.left);
    const down = Math.min(r.bottom, stop.bottom) - Math.max(r.top, stop.top);
    if (across > 0.5 && down > 0.5) under.push(e.id ? '#' + e.id : e.outerHTML.slice(0, 60));
  }
  return under;
}"""


def under_stop(page: Any) -> list[str]:
    """The controls STOP covers at the page's scroll now (:data:`UNDER_STOP`)."""
    under: list[str] = page.evaluate(UNDER_STOP)
    return under


#: The controls with an id that STOP covers once each is scrolled to (as little as it
#: takes to show it) from the page's top (``where`` 'top') or its end ('end').
SCROLLED_UNDER_STOP = """(where) => {
  const covered = [];
  const root = document.scrollingElement;
  for (const e of document.querySelectorAll('button, input, select, #joystick, .slider')) {
    if (!e.id || e.id === 'stop' || e.closest('[hidden]') || !e.getClientRects().length) continue;
    window.scrollTo(0, where === 'top' ? 0 : root.scrollHeight);
    e.scrollIntoView({ block: 'nearest' });
    const stop = document.getElementById('stop').getBoundingClientRect();
    const r = e.getBoundingClientRect();
    if (r.bottom > stop.top + 0.5 && r.top < stop.bottom - 0.5) covered.push(e.id);
  }
  window.scrollTo(0, 0);
  return covered;
}"""
