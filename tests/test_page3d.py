"""The page's 3D view (three.js) in a real browser: Playwright driving headless Chromium
(Debian's, by path; WebGL through its software renderer) against a real server.

A planar arm's page draws it flat and, on V or the 3D button, in 3D in its plane; what
is checked is that the view draws the arm where the loop says it is, that its pixels
move with the arm, that it outlines the reachable region, that orbiting and the view
buttons move the camera, and the view's frame rate while jogging.
"""

from __future__ import annotations

import base64
import math
from typing import Any

from armjog.server.runner import BackgroundServer
from browser_support import BrowserPage, api_state, new_page, tip, wait_at_rest, wait_until
from page3d_support import (
    MEASURE_FRAMES,
    STOPPED_RGB,
    camera_direction,
    drawn_tip,
    near,
    open_3d,
    pixels,
    snapshot,
)

#: The frame rate the view must allow: its own work per frame within 1/50 s.
FRAME_BUDGET_MS = 1000.0 / 50


def test_the_3d_view_draws_the_arm_where_the_loop_says_and_follows_it(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    assert p.is_visible("#workspace") and p.is_hidden("#workspace3d")
    open_3d(p)
    assert p.is_hidden("#workspace") and p.is_visible("#workspace3d")
    assert p.is_visible("#camera") and p.is_hidden("#mode-group")
    # The canvas has the scene on it: many distinct colours.
    assert len(set(snapshot(p))) > 20
    rest = wait_at_rest(server)
    before = drawn_tip(p)
    # A planar arm stands in the world's x-z plane: the page's y is up.
    assert math.dist(before["world"], (rest["x"], 0.0, rest["y"])) < 1e-9
    assert near(pixels(p, [before["screen"]])[0], STOPPED_RGB)
    shot = snapshot(p)

    start = tip(server)
    p.keyboard.down("ArrowRight")
    wait_until(lambda: tip(server)[0] > start[0] + 0.04, what="the tip to move right")
    p.keyboard.up("ArrowRight")
    rest = wait_at_rest(server)
    after = drawn_tip(p)
    assert math.dist(after["world"], (rest["x"], 0.0, rest["y"])) < 1e-9
    assert after["screen"][0] > before["screen"][0] + 10  # to the right on the screen
    old, new = pixels(p, [before["screen"], after["screen"]])
    assert near(new, STOPPED_RGB) and not near(old, STOPPED_RGB)
    changed = sum(a != b for a, b in zip(shot, snapshot(p), strict=True))
    assert changed > 50, changed

    # V again: the flat drawing is back.
    p.keyboard.press("KeyV")
    p.wait_for_selector("body[data-view='2d']")
    assert p.is_visible("#workspace") and p.is_hidden("#workspace3d")


def test_orbit_and_the_view_buttons_move_the_camera(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    page = new_page(browser, pages, has_touch=True)
    p = page.open(server.url)
    p.click("#view-3d")
    open_3d(p)
    box = p.locator("#workspace3d").bounding_box()
    before = camera_direction(p)
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    p.mouse.move(cx, cy)
    p.mouse.down()
    p.mouse.move(cx + 200, cy + 40, steps=6)  # orbit: drag with the left button
    p.mouse.up()
    after = camera_direction(p)
    assert math.dist(before, after) > 0.2, (before, after)
    # A finger: real touch events through the DevTools protocol, dragged left.
    cdp = page.context.new_cdp_session(p)
    cdp.send(
        "Input.dispatchTouchEvent", {"type": "touchStart", "touchPoints": [{"x": cx, "y": cy}]}
    )
    for k in range(1, 6):
        point = {"x": cx - 40 * k, "y": cy}
        cdp.send("Input.dispatchTouchEvent", {"type": "touchMove", "touchPoints": [point]})
    cdp.send("Input.dispatchTouchEvent", {"type": "touchEnd", "touchPoints": []})
    touched = camera_direction(p)
    assert math.dist(after, touched) > 0.2, (after, touched)
    shot = snapshot(p)
    distance = (
        "() => { const v = window.armjog.view3d;"
        " return v.camera.position.distanceTo(v.controls.target); }"
    )
    far = p.evaluate(distance)
    p.mouse.wheel(0, -400)  # zoom in
    p.wait_for_function(f"() => ({distance})() < {far} * 0.95")
    assert snapshot(p) != shot
    wait_at_rest(server)
    for name, expected in (("side", (0, -1, 0)), ("front", (1, 0, 0)), ("top", (0, 0, 1))):
        p.click(f"#camera [data-camera={name}]")
        direction = camera_direction(p)
        assert math.dist(direction, expected) < 1e-3, (name, direction)
        # The tip is on the canvas from every side.
        x, y = drawn_tip(p)["screen"]
        assert 0 <= x <= box["width"] and 0 <= y <= box["height"], name
    # From above (the tip is the arm's highest point here) it shows in its colour.
    assert near(pixels(p, [drawn_tip(p)["screen"]])[0], STOPPED_RGB)


def test_the_3d_view_keeps_50_frames_a_second_while_jogging(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    """Measured in the page over 5 s with requestAnimationFrame while a key jogs the arm:
    the frame rate, and the view's own work per drawn frame (its update and three.js's
    render, in the page's thread), with the view's resolution adapting to the frame
    rate as it does for a user. On a loaded machine the browser may be given less CPU
    than a frame needs, whatever the page does, so what must hold is the page's part:
    its work per frame within 1/50 s at the 95th percentile. The figures are printed
    (pytest -s)."""
    p = new_page(browser, pages).open(server.url)
    open_3d(p, adaptive=True)
    p.keyboard.down("Shift")  # fine: 20 mm/s, so 5 s of jog stays clear of the limits
    p.keyboard.down("ArrowLeft")
    wait_until(lambda: server.loop.telemetry["status"] != "stopped", what="the jog to start")
    result = p.evaluate(MEASURE_FRAMES, 5.0)
    p.keyboard.up("ArrowLeft")
    p.keyboard.up("Shift")
    print(f"3D view while jogging, 1280x800: {result}")
    assert result["drawn"] > 50, result  # it drew (the telemetry comes at up to 50 Hz)
    assert result["work"]["p95"] < FRAME_BUDGET_MS, result


def test_the_3d_view_outlines_the_reachable_region_of_a_planar_arm(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    """The outline is the flat drawing's region (``/api/state``'s grid), in the arm's
    plane: every vertex halfway between a reachable cell and an unreachable one, and
    the outer edge out at the reach; the view draws it."""
    p = new_page(browser, pages).open(server.url)
    open_3d(p)
    assert p.is_visible("#legend-region-3d")
    grid = api_state(server)["workspace"]["grid"]
    bits = base64.b64decode(grid["bits"])
    cols, rows, cell = grid["cols"], grid["rows"], grid["cell"]

    def reachable(i: int, j: int) -> bool:
        k = j * cols + i
        return 0 <= i < cols and 0 <= j < rows and bool(bits[k >> 3] & (0x80 >> (k & 7)))

    points = p.evaluate("() => window.armjog.view3d.regionPoints()")
    assert len(points) > 200 and len(points) % 2 == 0
    for x, y, z in points:
        assert abs(y) < 1e-9  # in the arm's plane (the world's x-z)
        # (x, z) lies on a line between cell centres: across two cells, one reachable
        fx, fz = (x - grid["x_min"]) / cell - 0.5, (z - grid["y_min"]) / cell - 0.5
        if abs(fx - round(fx)) < 1e-3:  # at a centre in x: between two cells in z
            i, j = round(fx), math.floor(fz)
            pair = reachable(i, j), reachable(i, j + 1)
        else:
            i, j = math.floor(fx), round(fz)
            assert abs(fz - j) < 1e-3, (x, z)
            pair = reachable(i, j), reachable(i + 1, j)
        assert pair[0] != pair[1], (x, z)
    reach = server.loop.config.l1 + server.loop.config.l2
    farthest = max(math.hypot(x, z) for x, _, z in points)
    assert reach - 2 * cell < farthest <= reach + cell
    # Drawn: hidden, the picture changes.
    shot = snapshot(p, step=3)
    p.evaluate("() => { const v = window.armjog.view3d; v.region.visible = false; v.dirty = 1; }")
    changed = sum(a != b for a, b in zip(shot, snapshot(p, step=3), strict=True))
    assert changed > 100, changed
