"""Moves from the page in a real browser (Playwright, Debian's Chromium by path): click to
set a target and go there, a program's path drawn before it runs, run, pause, resume and
stop it, problems shown by line, and keyframes marked while jogging saved as a program.

What the arm did is read in-process from the server, so the tests check the arm, not
only the page.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import pytest

from armjog.moves.program import parse_program
from armjog.server.runner import BackgroundServer
from browser_support import (
    BrowserPage,
    canvas_colours,
    new_page,
    running_server,
    screen_point,
    tip,
    wait_at_rest,
    wait_until,
)
from program_support import SHORT
from test_moves_support import GRIPPER_ARM, arm

HOME = (0.025, 0.3031)  # the desk arm's tip at its start pose, m

LAVENDER = (196, 181, 253)  # the program path's colour (view.js OVERLAYS.program)


def move_of(server: BackgroundServer) -> dict[str, Any]:
    return server.arm_server.moves.describe() or {}


def assert_stays_still(server: BackgroundServer, seconds: float = 0.25) -> None:
    before = tip(server)
    time.sleep(seconds)
    assert math.dist(tip(server), before) < 1e-9


def near(colour: tuple[int, int, int], target: tuple[int, int, int], tolerance: int = 50) -> bool:
    return all(abs(a - b) <= tolerance for a, b in zip(colour, target, strict=True))


# ---------------------------------------------------------------------- click to go
def test_click_sets_a_target_shows_the_path_then_goes_there(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    target = (-0.1, 0.2)
    p.keyboard.press("KeyG")  # the mode key: "Click to go"
    p.wait_for_selector("body[data-mode=go]")
    assert p.get_attribute("#mode-go", "aria-pressed") == "true"
    p.mouse.click(*screen_point(p, *target))
    p.wait_for_selector("#target-card[data-kind=ok]")
    text = p.text_content("#target-text") or ""
    assert "Target (-100, 200) mm" in text and "a straight line" in text
    path = p.evaluate("window.armjog.view.overlays.target.points")
    assert math.dist(path[0], HOME) < 1e-3 and math.dist(path[-1], target) < 1e-3
    assert_stays_still(server)  # a click only previews
    p.wait_for_selector("#target-go:not([disabled])")
    p.keyboard.press("Enter")  # Go
    p.wait_for_selector("body[data-move=running]")
    assert p.is_visible("#move-bar")
    assert "go to (-100, 200) mm" in (p.text_content("#move-name") or "")
    wait_until(lambda: math.dist(tip(server), target) < 1e-5, what="the tip to arrive")
    p.wait_for_selector("body[data-move=finished]")
    p.wait_for_selector("#target-card", state="hidden")  # arrived: the target is done with
    assert wait_at_rest(server)["status"] == "stopped"


def test_an_unreachable_target_is_refused_with_the_reason_and_hold_to_jog_stays(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    p.click("#mode-go")
    p.mouse.click(*screen_point(p, 0.2, -0.02))  # below the floor
    p.wait_for_selector("#target-card[data-kind=refused]")
    assert "below the floor" in (p.text_content("#target-text") or "")
    assert "workspace.floor_m" in (p.text_content("#target-detail-text") or "")  # the detail
    assert p.is_disabled("#target-go")
    assert_stays_still(server)
    # In "Click to go" a press and hold does not jog...
    x, y = screen_point(p, 0.1, 0.25)
    p.mouse.move(x, y)
    p.mouse.down()
    assert_stays_still(server, 0.3)
    p.mouse.up()
    p.click("#target-clear")
    p.wait_for_selector("#target-card", state="hidden")
    # ...and in "Hold to jog" it does, as before.
    p.click("#mode-jog")
    p.wait_for_selector("body[data-mode=jog]")
    assert "press & hold" in (p.text_content("#hint") or "")
    p.mouse.move(x, y)
    p.mouse.down()
    wait_until(lambda: math.dist(tip(server), (0.1, 0.25)) < 0.004, what="hold-to-go")
    p.mouse.up()
    assert wait_at_rest(server)["status"] == "stopped"
    assert move_of(server) == {}  # no planned move was made


# ---------------------------------------------------------------------- programs
def test_a_program_is_drawn_before_it_runs_then_paused_resumed_and_stopped(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    p.click("#tab-program")
    background = canvas_colours(p, [(-0.1, 0.15 + 0.01 * k) for k in range(11)])
    p.fill("#program-text", SHORT)
    p.wait_for_selector("#program-summary[data-kind=ok]")
    assert (p.text_content("#program-summary") or "").startswith("short · 3 steps · ")
    steps = p.locator("#program-steps li")
    assert steps.count() == 3
    assert steps.nth(1).get_attribute("data-line") == "8"
    assert "line_to (-0.1, 0.15)" in (steps.nth(1).text_content() or "")
    # The path is drawn (lavender, dashed) along x = -0.1 from y = 0.25 down to 0.15.
    path = p.evaluate("window.armjog.view.overlays.program.points")
    assert math.dist(path[0], HOME) < 1e-3 and math.dist(path[-1], (-0.1, 0.15)) < 1e-3
    drawn = canvas_colours(p, [(-0.1, 0.15 + 0.01 * k) for k in range(11)])
    assert sum(near(c, LAVENDER) for c in drawn) >= 4, drawn
    assert not any(near(c, LAVENDER) for c in background), background
    assert_stays_still(server)  # drawn, not run

    # Typing in the editor does not drive the arm: the keys are the text's.
    p.focus("#program-text")
    for key in ("ArrowLeft", "Space", "KeyM"):
        p.keyboard.press(key)
    assert_stays_still(server)
    assert p.locator("#keyframes li").count() == 0
    assert p.input_value("#program-text") == SHORT[:-1] + " m\n"
    p.fill("#program-text", SHORT)
    p.wait_for_selector("#program-summary[data-kind=ok]")

    p.click("#program-run")
    p.wait_for_selector("body[data-move=running]")
    assert "Program: short" in (p.text_content("#move-name") or "")
    wait_until(lambda: move_of(server).get("step") == 2, what="the line_to step")
    p.wait_for_selector("#move-detail:has-text('step 2 of 3')")
    p.click("#move-pause")
    p.wait_for_selector("body[data-move=paused]")
    assert p.text_content("#move-pause") == "Resume"
    here = (wait_at_rest(server)["x"], wait_at_rest(server)["y"])
    assert_stays_still(server)
    assert here[0] == pytest.approx(-0.1, abs=1e-5) and 0.15 < here[1] < 0.25
    p.click("#move-pause")  # Resume
    p.wait_for_selector("body[data-move=running]")
    wait_until(lambda: tip(server)[1] < here[1] - 0.005, what="the program to go on")
    p.click("#move-stop")
    p.wait_for_selector("body[data-move=stopped]")
    rest = wait_at_rest(server)
    assert rest["x"] == pytest.approx(-0.1, abs=1e-5) and rest["y"] > 0.15  # on the path
    assert "stopped on its path" in (p.text_content("#move-detail") or "")


def test_program_problems_are_shown_by_line_and_a_file_can_be_opened(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    p.click("#tab-program")
    p.fill("#program-text", "[[step]]\nwait_s = 0.1\n[[step]]\nline_to = [0.1]\n")
    p.wait_for_selector("#program-summary[data-kind=refused]")
    problem = p.locator("#program-problems li.problem")
    assert problem.count() == 1
    assert problem.get_attribute("data-line") == "4"
    assert "step 2: line_to" in (problem.text_content() or "")
    assert "must be a point [x, y] in m" in (problem.text_content() or "")
    assert p.is_disabled("#program-run")
    assert p.evaluate("window.armjog.view.overlays.program") is None
    problem.click()  # selects the line in the editor
    selected = p.evaluate(
        "(() => { const t = document.getElementById('program-text');"
        " return t.value.slice(t.selectionStart, t.selectionEnd); })()"
    )
    assert selected == "line_to = [0.1]"

    p.set_input_files(
        "#program-file",
        files=[{"name": "short.program.toml", "mimeType": "text/plain", "buffer": SHORT.encode()}],
    )
    p.wait_for_selector("#program-summary[data-kind=ok]")
    assert p.input_value("#program-text") == SHORT
    assert p.is_enabled("#program-run")


def test_a_viewer_sees_the_program_and_its_stop_stops_it(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    driver = new_page(browser, pages).open(server.url)
    viewer = new_page(browser, pages).open(server.url, role="viewer")
    viewer.click("#tab-program")
    viewer.fill("#program-text", SHORT)
    viewer.wait_for_selector("#program-summary[data-kind=ok]")  # anyone may preview
    assert viewer.is_disabled("#program-run")
    assert "only the driver" in (viewer.get_attribute("#program-run", "title") or "")
    driver.click("#tab-program")
    driver.fill("#program-text", SHORT)
    driver.wait_for_selector("#program-run:not([disabled])")
    driver.click("#program-run")
    viewer.wait_for_selector("body[data-move=running]")  # the viewer sees it, and its path
    assert viewer.evaluate("window.armjog.view.overlays.move.points.length") > 10
    assert viewer.is_disabled("#move-pause") and viewer.is_disabled("#move-stop")
    viewer.click("#stop")  # STOP is for everyone
    driver.wait_for_selector("body[data-move=cancelled]")
    assert wait_at_rest(server)["status"] == "stopped"
    assert driver.is_hidden("#move-pause") or driver.is_disabled("#move-pause")


def test_a_hidden_page_stops_a_paused_program(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    p.click("#tab-program")
    p.fill("#program-text", SHORT)
    p.wait_for_selector("#program-run:not([disabled])")
    p.click("#program-run")
    p.wait_for_selector("body[data-move=running]")
    p.click("#move-pause")
    p.wait_for_selector("body[data-move=paused]")
    p.evaluate(
        """() => {
            const hidden = { value: "hidden", configurable: true };
            Object.defineProperty(document, "visibilityState", hidden);
            document.dispatchEvent(new Event("visibilitychange"));
        }"""
    )
    wait_until(lambda: move_of(server).get("state") == "cancelled", what="the program to end")
    assert not server.loop.moving_on_path
    assert wait_at_rest(server)["status"] == "stopped"


# ---------------------------------------------------------------------- teach
def test_keyframes_marked_while_jogging_are_saved_as_a_program(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage], tmp_path: Path
) -> None:
    p = new_page(browser, pages, accept_downloads=True).open(server.url)
    p.click("#tab-teach")
    assert p.is_hidden("#mark-gripper-row")  # the desk arm has no gripper
    p.keyboard.press("KeyM")  # where the arm starts
    p.keyboard.down("ArrowLeft")
    wait_until(lambda: tip(server)[0] < HOME[0] - 0.03, what="jogging left")
    p.keyboard.up("ArrowLeft")
    first = wait_at_rest(server)
    p.fill("#mark-wait", "0.3")
    p.click("#mark")
    p.keyboard.down("ArrowDown")
    wait_until(lambda: tip(server)[1] < first["y"] - 0.03, what="jogging down")
    p.keyboard.up("ArrowDown")
    second = wait_at_rest(server)
    p.fill("#mark-wait", "")
    p.keyboard.press("KeyM")  # focus is in the wait field: M is typed there, not a mark
    assert p.locator("#keyframes li").count() == 2
    p.click("#mark")
    items = p.locator("#keyframes li")
    assert items.count() == 3
    assert "wait 0.3 s" in (items.nth(1).text_content() or "")
    assert p.text_content("#keyframe-count") == "3 keyframes"
    assert p.evaluate("window.armjog.view.overlays.marks.dots.length") == 3

    p.fill("#teach-name", "taught here")
    with p.expect_download() as download:
        p.click("#teach-save")
    assert download.value.suggested_filename == "taught_here.program.toml"
    saved = tmp_path / "taught.program.toml"
    download.value.save_as(saved)
    program = parse_program(saved.read_text(), str(saved))
    assert program.name == "taught here"
    assert program.speed_mps == pytest.approx(0.1)  # the speed slider
    assert [s.kind for s in program.steps] == ["move_to", "move_to", "wait_s", "move_to"]
    marks = [s.value for s in program.steps if s.kind == "move_to"]
    for mark, rest in zip(
        marks, (HOME, (first["x"], first["y"]), (second["x"], second["y"])), strict=True
    ):
        assert math.dist(mark, rest) < 2e-4

    p.click("#teach-edit")  # into the editor, and run from there
    p.wait_for_selector("#panel-program:not([hidden])")
    p.wait_for_selector("#program-summary[data-kind=ok]")
    assert "taught here · 4 steps" in (p.text_content("#program-summary") or "")
    p.click("#program-run")
    p.wait_for_selector("body[data-move=running]")
    p.wait_for_selector("body[data-move=finished]")
    assert math.dist(tip(server), (second["x"], second["y"])) < 2e-4
    p.click("#tab-teach")
    p.click("#keyframes li:nth-child(2) button")  # remove one
    assert p.locator("#keyframes li").count() == 2
    p.click("#teach-clear")
    assert p.locator("#keyframes li").count() == 0 and p.is_disabled("#teach-save")


def test_on_an_arm_with_a_gripper_keyframes_can_open_and_close_it(
    browser: Any, pages: list[BrowserPage]
) -> None:
    with running_server(config=arm(GRIPPER_ARM)) as server:
        p = new_page(browser, pages).open(server.url)
        p.click("#tab-teach")
        assert p.is_visible("#mark-gripper-row")
        p.select_option("#mark-gripper", "close")
        p.click("#mark")
        assert "gripper close" in (p.text_content("#keyframes li") or "")
        p.click("#teach-edit")
        p.wait_for_selector("#program-summary[data-kind=ok]")
        assert 'gripper = "close"' in p.input_value("#program-text")
        p.click("#program-run")
        p.wait_for_selector("body[data-move=finished]")
        assert server.loop.telemetry["joints"]["gripper"] == pytest.approx(0.0)
