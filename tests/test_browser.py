"""The page in a real browser: Playwright driving headless Chromium (Debian's, by path).

Each test gets a fresh server on loopback and reads the arm's state in-process, so what
is checked is what the arm did, not only what the page shows. The screenshot test
writes ``docs/screenshot.png`` when it is missing or ``ARMJOG_UPDATE_SCREENSHOT`` is set.
"""

from __future__ import annotations

import http.server
import math
import os
import shutil
import threading
import time
from pathlib import Path
from typing import Any

import pytest

from armjog.server.runner import BackgroundServer
from browser_support import (
    FAKE_GAMEPAD_SCRIPT,
    TIMEOUT_S,
    BrowserPage,
    new_page,
    running_server,
    tip,
    wait_at_rest,
    wait_until,
    ws_url,
)

ROOT = Path(__file__).resolve().parents[1]
SCREENSHOT = ROOT / "docs" / "screenshot.png"
TOKEN = "browser-test-token-0123456789ab"
MS = int(TIMEOUT_S * 1000)


# ---------------------------------------------------------------------- fixtures


def moved(server: BackgroundServer, start: tuple[float, float], at_least_m: float) -> Any:
    return lambda: math.dist(tip(server), start) >= at_least_m


def assert_direction(
    start: tuple[float, float], end: tuple[float, float], ux: float, uy: float
) -> None:
    dx, dy = end[0] - start[0], end[1] - start[1]
    along = dx * ux + dy * uy
    across = abs(-dx * uy + dy * ux)
    assert along > 0.005 and across < 0.25 * along, (dx, dy)


def assert_stays_still(server: BackgroundServer, seconds: float = 0.2) -> None:
    before = tip(server)
    time.sleep(seconds)
    assert math.dist(tip(server), before) < 1e-9


def set_visibility(p: Any, state: str) -> None:
    """Make the page hidden or visible, as switching tabs does."""
    p.evaluate(
        """(state) => {
            const property = { value: state, configurable: true };
            Object.defineProperty(document, "visibilityState", property);
            document.dispatchEvent(new Event("visibilitychange"));
        }""",
        state,
    )


# ---------------------------------------------------------------------- tests
def test_page_loads_draws_and_shows_readouts(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    p.wait_for_function("document.getElementById('alpha').textContent !== '—'")
    assert p.text_content("#alpha") == "60.0"
    assert p.text_content("#beta") == "120.0"
    assert p.text_content("#tip-x") == "25.0"
    assert "you drive" in (p.text_content("#role") or "")
    assert "built-in desk arm" in (p.text_content("#arm-name") or "")
    assert p.is_hidden("#fault") and p.is_hidden("#take-over") and p.is_hidden("#viewing")
    # The canvas has the region, the rings and the arm on it: many distinct colours.
    colours = p.evaluate(
        """() => {
            const c = document.getElementById('workspace');
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            const seen = new Set();
            for (let i = 0; i < d.length; i += 4 * 97) {
                seen.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
            }
            return seen.size;
        }"""
    )
    assert colours > 20


def test_keys_move_the_tip_the_right_way_and_release_stops_it(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    for key, ux, uy in (("ArrowRight", 1, 0), ("ArrowUp", 0, 1), ("KeyA", -1, 0), ("KeyS", 0, -1)):
        start = tip(server)
        p.keyboard.down(key)
        wait_until(moved(server, start, 0.012), what=f"{key} to move the tip")
        ticks: list[dict[str, Any]] = []
        server.loop.add_listener(ticks.append)
        p.keyboard.up(key)
        rest = wait_at_rest(server)
        server.loop.remove_listener(ticks.append)
        assert rest["status"] == "stopped", key  # the page sent stop, not the watchdog
        assert_direction(start, (rest["x"], rest["y"]), ux, uy)
        # It braked: from the first tick that had the stop. (Measured from before the
        # key went up, the bound also held the key-up's way through the browser and the
        # socket, at 0.1 m/s, to 90 ms: a loaded machine took longer.)
        braking = next(t for t in ticks if t["status"] == "stopped")
        assert math.dist((rest["x"], rest["y"]), (braking["x"], braking["y"])) < 0.015, key
        assert_stays_still(server)


def test_shift_is_fine_and_the_slider_sets_the_speed(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    p.fill("#speed", "0.05")  # range inputs take fill; fires "input"
    assert p.text_content("#speed-out") == "50 mm/s"
    p.keyboard.down("ArrowRight")
    wait_until(lambda: server.loop.telemetry["cmd_vx"] == pytest.approx(0.05), what="50 mm/s")
    p.keyboard.down("Shift")
    p.keyboard.up("ArrowRight")
    p.keyboard.down("ArrowRight")
    wait_until(lambda: server.loop.telemetry["cmd_vx"] == pytest.approx(0.01), what="fine: 10 mm/s")
    p.keyboard.up("ArrowRight")
    p.keyboard.up("Shift")
    assert wait_at_rest(server)["status"] == "stopped"


def test_stop_button_stops_and_latches_until_keys_are_released(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    start = tip(server)
    p.keyboard.down("ArrowRight")
    wait_until(moved(server, start, 0.01), what="moving")
    p.click("#stop")
    assert wait_at_rest(server)["status"] == "stopped"
    assert_stays_still(server)  # the key is still held: STOP holds
    p.keyboard.up("ArrowRight")
    again = tip(server)
    p.keyboard.down("ArrowRight")  # a fresh press drives again
    wait_until(moved(server, again, 0.01), what="moving after STOP")
    p.keyboard.press("Space")  # Space is STOP too
    assert wait_at_rest(server)["status"] == "stopped"
    assert_stays_still(server)
    p.keyboard.up("ArrowRight")


def test_drag_joystick_with_mouse_and_touch(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    page = new_page(browser, pages, has_touch=True)
    p = page.open(server.url)
    box = p.locator("#joystick").bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    start = tip(server)
    p.mouse.move(cx, cy)
    p.mouse.down()
    p.mouse.move(cx + box["width"] * 0.45, cy, steps=4)  # right
    wait_until(moved(server, start, 0.012), what="the joystick to move the tip")
    p.mouse.up()
    rest = wait_at_rest(server)
    assert rest["status"] == "stopped"
    assert_direction(start, (rest["x"], rest["y"]), 1, 0)

    # A finger: real touch events through the DevTools protocol, dragged down.
    cdp = page.context.new_cdp_session(p)
    start = tip(server)
    cdp.send(
        "Input.dispatchTouchEvent", {"type": "touchStart", "touchPoints": [{"x": cx, "y": cy}]}
    )
    for k in range(1, 5):
        point = {"x": cx, "y": cy + box["height"] * 0.11 * k}
        cdp.send("Input.dispatchTouchEvent", {"type": "touchMove", "touchPoints": [point]})
    wait_until(moved(server, start, 0.012), what="a touch drag to move the tip")
    cdp.send("Input.dispatchTouchEvent", {"type": "touchEnd", "touchPoints": []})
    rest = wait_at_rest(server)
    assert rest["status"] == "stopped"
    assert_direction(start, (rest["x"], rest["y"]), 0, -1)


def test_press_and_hold_on_the_workspace_goes_there(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    target = (0.07, 0.26)
    x, y = p.evaluate(
        """([x, y]) => {
            const r = document.getElementById('workspace').getBoundingClientRect();
            const [px, py] = window.armjog.view.px(x, y);
            return [r.left + px, r.top + py];
        }""",
        list(target),
    )
    p.mouse.move(x, y)
    p.mouse.down()
    wait_until(lambda: math.dist(tip(server), target) < 0.004, what="the tip to reach the point")
    p.mouse.up()
    rest = wait_at_rest(server)
    assert rest["status"] == "stopped"
    assert math.dist((rest["x"], rest["y"]), target) < 0.005


def test_gamepad_left_stick_with_deadzone(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    page = new_page(browser, pages)
    page.context.add_init_script(FAKE_GAMEPAD_SCRIPT)
    p = page.open(server.url)
    p.evaluate("window.dispatchEvent(new Event('gamepadconnected'))")
    p.wait_for_selector("#gamepad.on")
    start = tip(server)
    p.evaluate("window.__testPad.axes[1] = -0.9")  # stick up
    wait_until(moved(server, start, 0.012), what="the stick to move the tip")
    p.evaluate("window.__testPad.axes[1] = -0.1")  # inside the deadzone: released
    rest = wait_at_rest(server)
    assert rest["status"] == "stopped"
    assert_direction(start, (rest["x"], rest["y"]), 0, 1)
    assert_stays_still(server)


def test_hidden_tab_and_closed_socket_stop_the_arm(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    start = tip(server)
    p.keyboard.down("ArrowRight")
    wait_until(moved(server, start, 0.01), what="moving")
    set_visibility(p, "hidden")
    assert wait_at_rest(server)["status"] == "stopped"
    assert_stays_still(server)
    p.keyboard.up("ArrowRight")
    set_visibility(p, "visible")
    start = tip(server)
    p.keyboard.down("ArrowLeft")
    wait_until(moved(server, start, 0.01), what="moving again")
    p.evaluate("window.armjog.connection.socket.close()")  # the socket drops mid-jog
    assert wait_at_rest(server)["status"] in ("stopped", "timeout")
    # The page reconnects and gets the free seat, but the held key does not restart it.
    p.wait_for_selector("body[data-conn=open][data-role=driver]")
    assert_stays_still(server)
    p.keyboard.up("ArrowLeft")


def test_second_client_views_until_it_takes_over(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    first = new_page(browser, pages).open(server.url)
    second = new_page(browser, pages).open(server.url, role="viewer")
    assert second.is_visible("#take-over") and second.is_visible("#viewing")
    assert "drives" in (second.text_content("#role") or "")
    second.keyboard.down("ArrowRight")  # ignored: a viewer
    assert_stays_still(server, 0.25)
    second.keyboard.up("ArrowRight")

    second.click("#take-over")
    second.wait_for_selector("body[data-role=driver]")
    first.wait_for_selector("body[data-role=viewer]")
    first.wait_for_selector(".toast.role")
    assert "took over" in (first.text_content(".toast.role") or "")
    assert first.is_visible("#take-over")
    start = tip(server)
    second.keyboard.down("ArrowUp")
    wait_until(moved(server, start, 0.01), what="the new driver to move the tip")
    second.keyboard.up("ArrowUp")
    wait_at_rest(server)
    first.keyboard.down("ArrowDown")  # the old driver is a viewer now
    assert_stays_still(server, 0.25)
    first.keyboard.up("ArrowDown")


class _EvilSite(http.server.BaseHTTPRequestHandler):
    """Another web site on this machine whose page tries to drive the arm."""

    target = ""

    def do_GET(self) -> None:
        body = f"""<!doctype html><script>
          window.result = [];
          const ws = new WebSocket({self.target!r});
          ws.onopen = () => window.result.push("open");
          ws.onmessage = () => window.result.push("message");
          ws.onclose = (e) => window.result.push("close " + e.code);
        </script>""".encode()
        self.send_response(200)
        self.send_header("content-type", "text/html")
        self.send_header("content-length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args: Any) -> None:
        pass


def test_cross_origin_websocket_is_refused(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    handler = type("Evil", (_EvilSite,), {"target": ws_url(server)})
    evil = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=evil.serve_forever, daemon=True).start()
    try:
        page = new_page(browser, pages)
        p = page.page
        p.goto(f"http://localhost:{evil.server_address[1]}/")
        p.wait_for_function("window.result && window.result.some(r => r.startsWith('close'))")
        result = p.evaluate("window.result")
        assert "open" not in result and "message" not in result, result
        assert all("WebSocket" in e for e in page.errors), page.errors
        page.errors.clear()  # the browser logs the refused handshake
    finally:
        evil.shutdown()
        evil.server_close()
    assert server.arm_server.refused_sockets == 1
    assert server.arm_server.session.clients == []


def test_off_loopback_no_token_no_access(browser: Any, pages: list[BrowserPage]) -> None:
    with running_server(host="127.0.0.2", token=TOKEN) as server:
        page = new_page(browser, pages)
        page.expected.append("status of 401")
        p = page.page
        response = p.goto(server.base + "/")
        assert response is not None and response.status == 401
        assert "access token" in (p.text_content("body") or "")
        response = p.goto(server.base + "/api/state")
        assert response is not None and response.status == 401

        p.goto(server.url)
        p.wait_for_selector("body[data-conn=open][data-role=driver]")
        assert "token" not in p.url  # taken out of the address bar; the cookie carries it
        start = tip(server)
        p.keyboard.down("ArrowDown")
        wait_until(moved(server, start, 0.01), what="driving with the token")
        p.keyboard.up("ArrowDown")
        wait_at_rest(server)
        p.reload()  # the cookie keeps working without the token in the URL
        p.wait_for_selector("body[data-conn=open][data-role=driver]")
        other = new_page(browser, pages)  # another browser: no cookie, no access
        other.expected.append("status of 401")
        response = other.page.goto(server.base + "/")
        assert response is not None and response.status == 401


def test_phone_layout_fits_and_stop_is_on_screen(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    page = new_page(
        browser, pages, viewport={"width": 390, "height": 844}, has_touch=True, is_mobile=True
    )
    p = page.open(server.url)
    # Against the phone's width, not innerWidth: a mobile Chromium zooms out to fit a
    # page that is too wide, and innerWidth grows with it.
    assert p.evaluate("[document.documentElement.scrollWidth, window.innerWidth]") == [390, 390]
    stop = p.locator("#stop").bounding_box()
    assert stop["y"] + stop["height"] <= 844 and stop["height"] >= 60
    joystick = p.locator("#joystick").bounding_box()
    assert joystick["width"] >= 140
    p.locator("#stop").tap()
    assert wait_at_rest(server)["status"] == "stopped"


def test_screenshot(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage], tmp_path: Path
) -> None:
    page = new_page(browser, pages, device_scale_factor=1)
    p = page.open(server.url)
    start = tip(server)
    p.keyboard.down("ArrowRight")
    wait_until(moved(server, start, 0.035), what="a trail")
    p.keyboard.down("ArrowDown")
    wait_until(lambda: tip(server)[1] < start[1] - 0.03, what="a bend in the trail")
    p.keyboard.up("ArrowRight")
    p.keyboard.up("ArrowDown")
    wait_at_rest(server)
    x, y = p.evaluate(
        """() => {
            const r = document.getElementById('workspace').getBoundingClientRect();
            const [px, py] = window.armjog.view.px(-0.12, 0.16);
            return [r.left + px, r.top + py];
        }"""
    )
    p.mouse.move(x, y)
    p.mouse.down()  # hold-to-go: the target marker and the velocity arrow show
    wait_until(moved(server, tip(server), 0.02), what="moving toward the target")
    shot = tmp_path / "screenshot.png"
    p.screenshot(path=str(shot))
    p.mouse.up()
    wait_at_rest(server)
    assert shot.stat().st_size > 30_000
    if os.environ.get("ARMJOG_UPDATE_SCREENSHOT") or not SCREENSHOT.exists():
        SCREENSHOT.parent.mkdir(exist_ok=True)
        shutil.copyfile(shot, SCREENSHOT)


# ---------------------------------------------------------------------- skipping
def test_browser_tests_skip_only_without_chromium_and_without_the_ci_flag(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import browser_support

    monkeypatch.setattr(browser_support.shutil, "which", lambda name: None)
    monkeypatch.delenv("ARMJOG_REQUIRE_BROWSER", raising=False)
    with pytest.raises(pytest.skip.Exception, match="chromium is not installed"):
        browser_support.require_chromium()
    monkeypatch.setenv("ARMJOG_REQUIRE_BROWSER", "1")
    with pytest.raises(pytest.fail.Exception, match="ARMJOG_REQUIRE_BROWSER is set"):
        browser_support.require_chromium()
    monkeypatch.setattr(browser_support.shutil, "which", lambda name: f"/usr/bin/{name}")
    assert browser_support.require_chromium() == "/usr/bin/chromium"
