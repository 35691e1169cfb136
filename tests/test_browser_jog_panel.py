"""The controls hobby-arm apps have, in a real browser (Playwright, Debian's Chromium by
path) at 1280×800, 390×844 and 320×568: joint jog (± and a slider per joint), step jog
(1, 5, 10 mm a press, exact), a typed target, Home (the arm file's start pose) and the
gripper buttons and keys, each checked against what the arm did (``/api/state``)."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from typing import Any

import pytest

from armjog.server.runner import BackgroundServer
from browser_support import (
    BrowserPage,
    api_state,
    new_page,
    running_server,
    wait_at_rest,
    wait_until,
)
from test_moves_support import GRIPPER_ARM, arm

SIZES = {"desktop": (1280, 800), "phone": (390, 844), "small phone": (320, 568)}


@pytest.fixture
def gripper_server() -> Iterator[BackgroundServer]:
    with running_server(config=arm(GRIPPER_ARM)) as s:
        yield s


def state(server: BackgroundServer) -> dict[str, Any]:
    """The arm's telemetry as the page's server reports it."""
    return api_state(server)["telemetry"]


def deg(server: BackgroundServer, joint: str) -> float:
    return math.degrees(state(server)["joints"][joint])


def centre_of(p: Any, selector: str) -> tuple[float, float]:
    """Scroll ``selector`` to the middle of the screen (clear of a phone's pinned STOP);
    its centre, CSS px."""
    box = p.evaluate(
        """(selector) => {
            const e = document.querySelector(selector);
            e.scrollIntoView({ block: 'center', inline: 'nearest' });
            const r = e.getBoundingClientRect();
            return [r.left + r.width / 2, r.top + r.height / 2];
        }""",
        selector,
    )
    return float(box[0]), float(box[1])


def press(p: Any, selector: str) -> None:
    p.mouse.move(*centre_of(p, selector))
    p.mouse.down()


def tap(p: Any, selector: str) -> None:
    press(p, selector)
    p.mouse.up()


def finished_move(server: BackgroundServer, after_id: int) -> dict[str, Any]:
    def done() -> dict[str, Any] | None:
        move = server.arm_server.moves.describe() or {}
        return move if move.get("id", 0) > after_id and move.get("state") == "finished" else None

    return wait_until(done, what="the move to finish")


def move_id(server: BackgroundServer) -> int:
    return int((server.arm_server.moves.describe() or {}).get("id", 0))


@pytest.mark.parametrize("size", list(SIZES), ids=list(SIZES))
def test_joint_jog_steps_typed_target_home_and_gripper_do_what_they_say(
    browser: Any, gripper_server: BackgroundServer, pages: list[BrowserPage], size: str
) -> None:
    server = gripper_server
    width, height = SIZES[size]
    phone = width < 900
    page = new_page(
        browser,
        pages,
        viewport={"width": width, "height": height},
        has_touch=phone,
        is_mobile=phone,
    )
    p = page.open(server.url)
    tap(p, "#tab-jog")
    p.wait_for_selector("#panel-jog:not([hidden])")

    # Joint jog: hold + for β; β turns up, α stays; letting go stops it.
    before = state(server)
    press(p, '.btn-joint[data-joint="beta"][data-sign="1"]')
    wait_until(lambda: deg(server, "beta") > math.degrees(before["beta"]) + 5, what="β to turn")
    p.mouse.up()
    rest = wait_at_rest(server)
    assert rest["status"] == "stopped"
    assert math.degrees(rest["beta"] - before["beta"]) > 5
    assert abs(math.degrees(rest["alpha"] - before["alpha"])) < 0.5

    # The slider: press on α's track; α turns to the slider's angle and stays there.
    box = p.evaluate(
        """() => {
            const s = document.getElementById('joint-alpha');
            s.scrollIntoView({ block: 'center' });
            const r = s.getBoundingClientRect();
            return [r.left, r.top, r.width, r.height];
        }"""
    )
    p.mouse.move(box[0] + box[2] * 0.15, box[1] + box[3] / 2)  # off the thumb (at 1/3)
    p.mouse.down()
    goal = float(p.evaluate("Number(document.getElementById('joint-alpha').value)"))
    assert abs(goal - math.degrees(rest["alpha"])) > 5, goal
    wait_until(lambda: abs(deg(server, "alpha") - goal) < 0.2, what="α to reach the slider")
    p.mouse.up()
    assert wait_at_rest(server)["status"] == "stopped"
    assert abs(deg(server, "alpha") - goal) < 0.3

    # The gripper: the buttons and the keys, to its minimum (close) and maximum (open).
    tap(p, "#grip-close")
    wait_until(lambda: abs(deg(server, "gripper")) < 1e-6, what="the gripper to close")
    p.keyboard.press("KeyO")
    wait_until(lambda: abs(deg(server, "gripper") - 90) < 1e-6, what="the gripper to open")
    p.keyboard.press("KeyC")
    wait_until(lambda: abs(deg(server, "gripper")) < 1e-6, what="the gripper to close again")

    # Step jog: 5 mm a press, exactly; the arrow key and the step pad.
    tap(p, '.steps-seg [data-step="0.005"]')
    for key, pad, (ux, uy) in (("ArrowRight", "[data-dx='1']", (1, 0)), ("ArrowUp", "", (0, 1))):
        start = wait_at_rest(server)
        last = move_id(server)
        if pad:
            tap(p, f".btn-step{pad}")
        else:
            p.keyboard.press(key)
        finished_move(server, last)
        end = wait_at_rest(server)
        assert end["x"] - start["x"] == pytest.approx(0.005 * ux, abs=2e-5), key
        assert end["y"] - start["y"] == pytest.approx(0.005 * uy, abs=2e-5), key
    tap(p, '.steps-seg [data-step="0"]')

    # A typed target: previewed, then Go.
    p.fill("#typed-x", "-100")
    p.fill("#typed-y", "200")
    tap(p, "#typed-preview")
    p.wait_for_selector("#target-card[data-kind=ok]")
    assert "Target (-100, 200) mm" in (p.text_content("#target-text") or "")
    last = move_id(server)
    tap(p, "#target-go")
    finished_move(server, last)
    end = wait_at_rest(server)
    assert math.dist((end["x"], end["y"]), (-0.1, 0.2)) < 2e-5

    # Home: previewed like any move, Go; the joints end at the arm file's start pose.
    tap(p, "#home")
    p.wait_for_selector("#target-card[data-kind=ok]")
    assert "Home" in (p.text_content("#target-text") or "")
    last = move_id(server)
    time.sleep(0.05)
    tap(p, "#target-go")
    finished_move(server, last)
    wait_until(lambda: abs(deg(server, "gripper") - 10) < 1e-6, what="the gripper at its start")
    end = wait_at_rest(server)
    start_deg = api_state(server)["arm"]["start_deg"]
    assert math.degrees(end["alpha"]) == pytest.approx(start_deg["alpha"], abs=1e-4)
    assert math.degrees(end["beta"]) == pytest.approx(start_deg["beta"], abs=1e-4)
