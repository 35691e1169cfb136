"""A spatial arm's page in a real browser (Playwright, Debian's Chromium by path) against
a real server running ``examples/so101_feetech.toml`` on the simulated backend: the 3D
view draws the arm from its model where the loop says it is, the z and pitch keys, the
z slider, the cylindrical frame and the gamepad's extra axes and buttons move it as
they say, checked in the loop's own telemetry.

Playwright cannot plug in a gamepad: the gamepad test replaces
``navigator.getGamepads`` in the page with one pad whose axes and buttons the test sets
(:data:`browser_support.FAKE_GAMEPAD_SCRIPT`); the page reads it as it reads a real one.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from armjog.config import load_config
from armjog.moves.program import parse_program
from armjog.server.runner import BackgroundServer
from browser_support import (
    FAKE_GAMEPAD_SCRIPT,
    SCROLLED_UNDER_STOP,
    BrowserPage,
    new_page,
    phone_page,
    running_server,
    under_stop,
    wait_at_rest,
    wait_until,
)
from page3d_support import drawn_tip, near, open_3d, pixels, snapshot

SO101 = Path(__file__).resolve().parents[1] / "examples" / "so101_feetech.toml"


@pytest.fixture
def server() -> Iterator[BackgroundServer]:
    with running_server(config=load_config(SO101)) as s:
        yield s


def tool(server: BackgroundServer) -> tuple[float, float, float]:
    t = server.loop.telemetry
    return t["x"], t["y"], t["z"]


def stopped(server: BackgroundServer) -> dict[str, Any]:
    """The telemetry once the page's stop has come and the arm is at rest. (On a loaded
    machine the page may pause past the jog's timeout just as the key is let go: the
    watchdog stops the arm first, "timeout", and the page's stop comes after.)"""
    wait_until(lambda: server.loop.telemetry["status"] == "stopped", what="the page's stop")
    rest = wait_at_rest(server)
    assert rest["status"] == "stopped", rest["status"]
    return rest


def hold(p: Any, server: BackgroundServer, key: str, done: Any, what: str) -> dict[str, Any]:
    """Hold ``key`` until ``done()``, let go; the telemetry at rest."""
    p.keyboard.down(key)
    try:
        wait_until(done, what=what)
    finally:
        p.keyboard.up(key)
    return stopped(server)


def open_page(browser: Any, pages: list[BrowserPage], server: BackgroundServer) -> Any:
    return new_page(browser, pages).open(server.url)


def test_the_page_draws_a_spatial_arm_in_3d_from_its_model(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = open_page(browser, pages, server)
    open_3d(p)  # the page opens in 3D: a spatial arm has no flat drawing
    assert p.evaluate("() => document.body.dataset.view") == "3d"
    assert p.is_hidden("#view-3d") and p.is_hidden("#workspace")
    assert p.is_visible("#axis-row") and p.is_visible("#slider-pitch")
    assert len(set(snapshot(p))) > 20
    rest = wait_at_rest(server)
    # The page's model of the arm (yaw, shoulder offset, pair, wrist, tool) puts the tool
    # point where the loop's model says it is.
    assert math.dist(drawn_tip(p)["world"], tool(server)) < 1e-6
    assert p.text_content("#tip-z") == f"{rest['z'] * 1000:.1f}"
    start = tool(server)
    rest = hold(
        p, server, "ArrowLeft", lambda: tool(server)[1] > start[1] + 0.03, "the tip to go left"
    )
    after = drawn_tip(p)
    assert math.dist(after["world"], tool(server)) < 1e-6
    assert rest["yaw"] > 0.05  # the base turned: the tip went left (+y) round it
    assert near(pixels(p, [after["screen"]])[0], (0x94, 0xA3, 0xB8))


def test_z_and_pitch_keys_move_the_tool_up_and_turn_its_pitch(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = open_page(browser, pages, server)
    open_3d(p)
    t0 = wait_at_rest(server)
    for key, sign in (("KeyE", 1), ("PageDown", -1)):
        start = wait_at_rest(server)
        rest = hold(
            p,
            server,
            key,
            lambda s=start, k=sign: k * (server.loop.telemetry["z"] - s["z"]) > 0.02,
            f"{key} to move z",
        )
        assert math.hypot(rest["x"] - start["x"], rest["y"] - start["y"]) < 0.002, key
        assert abs(rest["pitch"] - t0["pitch"]) < math.radians(0.2), key
    start = wait_at_rest(server)
    rest = hold(
        p,
        server,
        "KeyR",
        lambda: server.loop.telemetry["pitch"] > start["pitch"] + math.radians(8),
        "R to turn the pitch up",
    )
    assert math.dist(tool(server), (start["x"], start["y"], start["z"])) < 0.002
    start = rest
    hold(
        p,
        server,
        "KeyF",
        lambda: server.loop.telemetry["pitch"] < start["pitch"] - math.radians(8),
        "F to turn it down",
    )


def test_the_cylindrical_frame_jogs_out_from_the_base(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = open_page(browser, pages, server)
    open_3d(p)
    hold(
        p,
        server,
        "ArrowLeft",
        lambda: math.atan2(tool(server)[1], tool(server)[0]) > math.radians(25),
        "the arm to turn left",
    )
    p.keyboard.press("KeyT")
    assert p.get_attribute("#frame-cylindrical", "aria-pressed") == "true"
    a = tool(server)
    psi = math.atan2(a[1], a[0])
    assert psi > math.radians(15)
    hold(
        p, server, "ArrowUp", lambda: math.dist(tool(server)[:2], a[:2]) > 0.02, "the tip to go out"
    )
    b = tool(server)
    d = (b[0] - a[0], b[1] - a[1])
    radial = d[0] * math.cos(psi) + d[1] * math.sin(psi)
    across = abs(-d[0] * math.sin(psi) + d[1] * math.cos(psi))
    assert radial > 0.015 and across < 0.1 * radial, (d, psi)  # out along the radius, not x
    # The base frame again: up is +x.
    p.click("#frame-base")
    hold(p, server, "ArrowUp", lambda: tool(server)[0] > b[0] + 0.02, "the tip to go forward")
    c = tool(server)
    assert abs(c[1] - b[1]) < 0.1 * (c[0] - b[0])


def test_the_z_slider_moves_the_tool_down(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = open_page(browser, pages, server)
    open_3d(p)
    start = wait_at_rest(server)
    box = p.locator("#slider-z").bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    p.mouse.move(cx, cy)
    p.mouse.down()
    p.mouse.move(cx, cy + box["height"] * 0.45, steps=4)  # down
    wait_until(lambda: server.loop.telemetry["z"] < start["z"] - 0.015, what="the tool to go down")
    p.mouse.up()
    rest = stopped(server)
    assert math.hypot(rest["x"] - start["x"], rest["y"] - start["y"]) < 0.002


def test_a_gamepads_triggers_right_stick_and_buttons(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    page = new_page(browser, pages)
    page.context.add_init_script(FAKE_GAMEPAD_SCRIPT)  # no real pad in a test: see above
    p = page.open(server.url)
    open_3d(p)

    def set_pad(script: str) -> None:
        p.evaluate(f"() => {{ const pad = window.__testPad; {script}; }}")

    start = wait_at_rest(server)
    set_pad("pad.buttons[7].value = 1; pad.buttons[7].pressed = true")  # RT: up
    wait_until(lambda: server.loop.telemetry["z"] > start["z"] + 0.015, what="RT to raise it")
    set_pad("pad.buttons[7].value = 0; pad.buttons[7].pressed = false")
    stopped(server)
    start = wait_at_rest(server)
    set_pad("pad.axes[3] = -1")  # right stick up: pitch up
    wait_until(
        lambda: server.loop.telemetry["pitch"] > start["pitch"] + math.radians(5),
        what="the right stick to turn the pitch",
    )
    set_pad("pad.axes[3] = 0")
    stopped(server)

    joints = lambda: server.loop.telemetry["joints"]  # noqa: E731
    gripper = load_config(SO101).joints["gripper"]
    for button, angle in ((0, gripper.min_rad), (2, gripper.max_rad)):  # A closes, X opens
        set_pad(f"pad.buttons[{button}].pressed = true")
        wait_until(
            lambda a=angle: abs(joints()["gripper"] - a) < 1e-3, what=f"button {button}'s grip"
        )
        set_pad(f"pad.buttons[{button}].pressed = false")


def test_a_gamepads_start_button_plans_the_move_home_and_goes(
    browser: Any, pages: list[BrowserPage]
) -> None:
    """On the built-in (planar) desk arm, whose home move the server plans today."""
    with running_server() as desk:
        page = new_page(browser, pages)
        page.context.add_init_script(FAKE_GAMEPAD_SCRIPT)  # no real pad in a test: see above
        p = page.open(desk.url)
        start = desk.loop.telemetry
        p.keyboard.down("ArrowRight")
        wait_until(lambda: desk.loop.telemetry["x"] > start["x"] + 0.03, what="a jog away")
        p.keyboard.up("ArrowRight")
        wait_at_rest(desk)

        def press(button: int) -> None:
            p.evaluate(f"() => {{ window.__testPad.buttons[{button}].pressed = true; }}")
            p.wait_for_timeout(150)  # the page reads the pad every resend (25 ms)
            p.evaluate(f"() => {{ window.__testPad.buttons[{button}].pressed = false; }}")

        press(9)  # Start: the move home is planned and shown
        p.wait_for_selector("#target-go:not([disabled])")
        assert "Home" in (p.text_content("#target-text") or "")
        # Again: it goes. (The page plans the move again when it sees the arm come to
        # rest somewhere new, which can be just after; a press while it plans waits.)
        for _ in range(3):
            p.wait_for_function("() => window.armjog.target.ready")
            press(9)
            deadline = time.monotonic() + 3.0
            while time.monotonic() < deadline and not p.evaluate(
                "() => window.armjog.moveBar.active"
            ):
                p.wait_for_timeout(50)
            if p.evaluate("() => window.armjog.moveBar.active"):
                break
        home = desk.loop.config.start
        wait_until(
            lambda: (
                abs(desk.loop.telemetry["alpha"] - home["alpha"]) < 1e-3
                and abs(desk.loop.telemetry["beta"] - home["beta"]) < 1e-3
            ),
            what="the arm to arrive home",
        )


def test_a_typed_target_with_z_and_a_step_go_where_they_say(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = open_page(browser, pages, server)
    open_3d(p)
    rest = wait_at_rest(server)
    goal = (rest["x"] - 0.02, rest["y"] + 0.03, rest["z"] + 0.02)
    p.click("#tab-jog")
    for field, value in zip(("#typed-x", "#typed-y", "#typed-z"), goal, strict=True):
        p.fill(field, f"{value * 1000:.1f}")
    p.click("#typed-preview")
    p.wait_for_selector("#target-go:not([disabled])")
    assert f"{round(goal[2] * 1000)}) mm" in (p.text_content("#target-text") or "")
    p.click("#target-go")
    wait_until(lambda: math.dist(tool(server), goal) < 5e-4, what="the tool at the target")
    start = wait_at_rest(server)
    # A 10 mm step forward (the up arrow: +x in the base frame) keeps the height.
    p.click(".steps-seg [data-step='0.01']")
    p.keyboard.press("ArrowUp")
    wait_until(lambda: server.loop.telemetry["x"] > start["x"] + 0.0095, what="the step")
    end = wait_at_rest(server)
    assert abs(end["x"] - start["x"] - 0.01) < 2e-4
    assert abs(end["y"] - start["y"]) < 2e-4 and abs(end["z"] - start["z"]) < 2e-4
    # The up and down keys step too (x, y held), and the pitch keys 10° (the tool held).
    for key, dz in (("KeyE", 0.01), ("PageDown", -0.01)):
        start = end
        p.keyboard.press(key)
        wait_until(
            lambda s=start, d=dz: abs(server.loop.telemetry["z"] - s["z"]) > 0.95 * abs(d),
            what=f"{key}'s step",
        )
        end = wait_at_rest(server)
        assert abs(end["z"] - start["z"] - dz) < 2e-4, key
        assert math.hypot(end["x"] - start["x"], end["y"] - start["y"]) < 2e-4, key
        assert abs(end["pitch"] - start["pitch"]) < math.radians(0.05), key
    start = end
    p.keyboard.press("KeyR")
    wait_until(
        lambda: server.loop.telemetry["pitch"] > start["pitch"] + math.radians(9.5),
        what="R's step",
    )
    end = wait_at_rest(server)
    assert end["pitch"] - start["pitch"] == pytest.approx(math.radians(10), abs=math.radians(0.05))
    assert math.dist(tool(server), (start["x"], start["y"], start["z"])) < 2e-4


def test_a_typed_target_out_of_reach_is_refused_in_the_arms_own_words(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    """High above the shoulder: the card says how far the nearest reachable point is and
    where, in millimetres (the server answered 500 to a spatial target it refused)."""
    p = open_page(browser, pages, server)
    open_3d(p)
    wait_at_rest(server)
    p.click("#tab-jog")
    for field, value in zip(("#typed-x", "#typed-y", "#typed-z"), (100, 50, 600), strict=True):
        p.fill(field, str(value))
    p.click("#typed-preview")
    p.wait_for_function(
        "() => /too far from the shoulder/.test(document.querySelector('#target-text').textContent)"
    )
    text = p.text_content("#target-text") or ""
    assert re.search(
        r"nearest point the tip reaches is \d+ mm away, at \(-?\d+, -?\d+, \d+\) mm", text
    ), text
    assert p.is_disabled("#target-go")


def test_the_example_program_of_a_spatial_arm_is_in_space_and_checks(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = open_page(browser, pages, server)
    open_3d(p)
    wait_at_rest(server)
    p.click("#tab-program")
    p.click("#program-example")
    text = p.input_value("#program-text")
    z = server.loop.telemetry["z"]
    assert f", {round(z, 4)}]" in text  # [x, y, z] points at the tip's height
    p.wait_for_selector("#program-summary[data-kind='ok']")
    p.wait_for_selector("#program-run:not([disabled])")


def page_at_rest(p: Any, server: BackgroundServer) -> dict[str, Any]:
    """The telemetry at rest, once the page has had it too (its state stream may lag)."""
    rest = wait_at_rest(server)
    p.wait_for_function(
        """([x, y, z]) => {
            const t = window.armjog.views.telemetry;
            return t && Math.max(Math.abs(t.x - x), Math.abs(t.y - y), Math.abs(t.z - z)) < 1e-9;
        }""",
        arg=[rest["x"], rest["y"], rest["z"]],
    )
    return rest


def test_keyframes_taught_on_the_page_are_in_space_and_replay(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage], tmp_path: Path
) -> None:
    """Marks taught on the page while jogging in z and pitch keep the tool point's z and
    its pitch; the program checks (``armjog run --check``, the real command line) and,
    run from the page, brings the arm back to the last mark's tool point and pitch."""
    p = open_page(browser, pages, server)
    open_3d(p)

    p.click("#tab-teach")
    marks = [page_at_rest(p, server)]
    p.click("#mark")
    start = marks[0]
    hold(p, server, "KeyE", lambda: server.loop.telemetry["z"] > start["z"] + 0.03, "z up")
    up = wait_at_rest(server)
    hold(
        p,
        server,
        "KeyR",
        lambda: server.loop.telemetry["pitch"] > up["pitch"] + math.radians(10),
        "the pitch up",
    )
    marks.append(page_at_rest(p, server))
    p.click("#mark")
    turned = marks[-1]
    hold(p, server, "ArrowLeft", lambda: tool(server)[1] > turned["y"] + 0.03, "the tip left")
    left = wait_at_rest(server)
    hold(p, server, "PageDown", lambda: tool(server)[2] < left["z"] - 0.02, "z down")
    marks.append(page_at_rest(p, server))
    p.keyboard.press("KeyM")
    items = p.locator("#keyframes li")
    assert items.count() == 3
    text = items.nth(1).text_content() or ""
    shown = re.search(r"\(([-\d.]+), ([-\d.]+), ([-\d.]+)\) mm · pitch ([-\d.]+)°", text)
    assert shown, text
    for value, expected in zip(
        shown.groups(), (turned["x"], turned["y"], turned["z"], turned["pitch"]), strict=True
    ):
        scale = 1000 if expected is not turned["pitch"] else 180 / math.pi
        assert abs(float(value) - expected * scale) <= 0.11, text

    # Kept in the browser: a reload brings the marks back, in space.
    before = p.evaluate("() => window.armjog.teach.keyframes")
    p.reload()
    open_3d(p)
    assert p.evaluate("() => window.armjog.teach.keyframes") == before
    assert all("z" in k and "pitch_deg" in k for k in before)
    p.click("#tab-teach")
    p.fill("#teach-name", "taught in space")
    p.click("#teach-edit")
    p.wait_for_selector("#program-summary[data-kind=ok]")
    taught = tmp_path / "taught.program.toml"
    taught.write_text(p.input_value("#program-text"))
    program = parse_program(taught.read_text(), str(taught))
    moves = [s for s in program.steps if s.kind == "move_to"]
    assert len(moves) == 3
    for step, mark in zip(moves, marks, strict=True):
        assert math.dist(step.value, (mark["x"], mark["y"], mark["z"])) < 2e-4, (step, mark)
        assert step.options["pitch_deg"] == pytest.approx(math.degrees(mark["pitch"]), abs=0.01)
    command = ["run", str(taught), "--config", str(SO101), "--check"]
    check = subprocess.run(
        [sys.executable, "-m", "armjog.cli.main", *command],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert check.returncode == 0, check.stdout + check.stderr
    assert "nothing moved" in check.stdout

    # Somewhere else first, then the program from the page: it ends at the last mark.
    away = hold(p, server, "ArrowRight", lambda: tool(server)[1] < marks[-1]["y"] - 0.03, "away")
    # (Run is taken once the page has checked the program again from there.)
    p.wait_for_function(
        """([x, y]) => {
            const e = window.armjog.editor;
            const from = e.previewTip;
            return e.ready && from && Math.hypot(from.x - x, from.y - y) < 1e-3;
        }""",
        arg=[away["x"], away["y"]],
    )
    p.click("#program-run")
    p.wait_for_selector("body[data-move=finished]", timeout=30_000)
    end = wait_at_rest(server)
    last = marks[-1]
    assert math.dist(tool(server), (last["x"], last["y"], last["z"])) < 2e-4
    assert end["pitch"] == pytest.approx(last["pitch"], abs=math.radians(0.05))


def touch_drag(page: BrowserPage, p: Any, selector: str, dx: float, dy: float) -> Any:
    """A finger on ``selector``'s centre (scrolled to as little as it takes to show it,
    which must leave it clear of the STOP bar pinned over the screen's bottom), dragged
    by (dx, dy) CSS px in steps through the DevTools protocol's real touch events, and
    held there; the function that lifts it."""
    handle = p.locator(selector)
    handle.evaluate("(e) => e.scrollIntoView({block: 'nearest'})")
    assert selector not in under_stop(p), f"{selector}, scrolled to, is under STOP"
    box = handle.bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    cdp = page.context.new_cdp_session(p)
    cdp.send(
        "Input.dispatchTouchEvent", {"type": "touchStart", "touchPoints": [{"x": cx, "y": cy}]}
    )
    for k in range(1, 7):
        point = {"x": cx + dx * k / 6, "y": cy + dy * k / 6}
        cdp.send("Input.dispatchTouchEvent", {"type": "touchMove", "touchPoints": [point]})

    def lift() -> None:
        cdp.send("Input.dispatchTouchEvent", {"type": "touchEnd", "touchPoints": []})

    return lift


@pytest.mark.parametrize("size", [(390, 844), (320, 568)], ids=["390x844", "320x568"])
def test_on_a_phone_touch_moves_the_spatial_arm_in_z_pitch_and_the_plane(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage], size: tuple[int, int]
) -> None:
    """On a phone's screen, by touch alone: the z slider takes the tool down (x, y
    held), the pitch slider turns it (the tool point held), the joystick moves it in
    the horizontal plane (z held) — each checked in the loop's telemetry."""
    page = phone_page(browser, pages, size)
    p = page.open(server.url)
    open_3d(p)
    # The first screen: STOP, pinned over its bottom, covers no control; and every
    # control, scrolled to from the top or the end, is clear of it.
    assert p.evaluate("window.scrollY") == 0
    assert under_stop(p) == [], "at the first screen"
    for where in ("top", "end"):
        assert p.evaluate(SCROLLED_UNDER_STOP, where) == [], f"scrolled to from the {where}"
    start = wait_at_rest(server)
    lift = touch_drag(page, p, "#slider-z", 0.0, 60.0)  # down
    try:
        wait_until(lambda: server.loop.telemetry["z"] < start["z"] - 0.01, what="the tool down")
    finally:
        lift()
    down = stopped(server)
    assert math.hypot(down["x"] - start["x"], down["y"] - start["y"]) < 0.002, (start, down)
    lift = touch_drag(page, p, "#slider-pitch", 0.0, -60.0)
    try:
        wait_until(
            lambda: abs(server.loop.telemetry["pitch"] - down["pitch"]) > math.radians(5.0),
            what="the pitch to turn",
        )
    finally:
        lift()
    turned = stopped(server)
    assert math.dist(tool(server), (down["x"], down["y"], down["z"])) < 0.002, (down, turned)
    lift = touch_drag(page, p, "#joystick", 0.0, -40.0)  # up the screen
    try:
        wait_until(
            lambda: (
                math.hypot(
                    server.loop.telemetry["x"] - turned["x"],
                    server.loop.telemetry["y"] - turned["y"],
                )
                > 0.01
            ),
            what="the tool to move in the plane",
        )
    finally:
        lift()
    moved = stopped(server)
    assert abs(moved["z"] - turned["z"]) < 0.002, (turned, moved)
