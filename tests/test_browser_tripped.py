"""What a new user tripped on, each in a real browser (Playwright, Debian's Chromium by
path), against a real server on loopback: a held key timing out on a busy machine, limit
names without words, the target card over the drawing, refusals in the planner's words,
"send take_over", two tabs with one name, a finished program's bar and path that stay,
readouts that look live with the server gone, and a wait that sticks to every mark."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from armjog.server.runner import BackgroundServer
from browser_support import (
    BrowserPage,
    api_state,
    new_page,
    phone_page,
    running_server,
    screen_point,
    tip,
    wait_at_rest,
    wait_until,
)
from program_support import SHORT

SRC = Path(__file__).resolve().parents[1] / "src" / "armjog"


def hold_key(p: Any, server: BackgroundServer, key: str = "ArrowRight") -> None:
    start = tip(server)
    p.keyboard.down(key)
    wait_until(lambda: math.dist(tip(server), start) > 0.002, what="the tip to move")


def statuses(server: BackgroundServer) -> list[tuple[float, str]]:
    """(time.monotonic(), status) of every tick from now on (until the server goes)."""
    seen: list[tuple[float, str]] = []
    server.loop.add_listener(lambda t: seen.append((time.monotonic(), t["status"])))
    return seen


# ---------------------------------------------------------------------- the watchdog
def test_a_key_held_10_s_with_both_cores_busy_never_times_out(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    p.fill("#speed", "0.01")  # 10 mm/s: 100 mm in the 10 s
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        hold_key(p, server)
        seen = statuses(server)
        time.sleep(10.0)
        held = [status for _, status in seen]
        p.keyboard.up("ArrowRight")
    finally:
        for b in busy:
            b.kill()
            b.wait()
    assert len(held) > 500, len(held)
    assert "timeout" not in held, f"{held.count('timeout')} of {len(held)} ticks timed out"
    assert wait_at_rest(server)["status"] == "stopped"


def test_a_page_that_pauses_keeps_its_jog_and_a_hung_or_closed_one_stops_the_arm(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    info = api_state(server)
    lease = info["server"].get("jog_timeout_s") or info["arm"]["command_timeout_s"]
    page = new_page(browser, pages)
    p = page.open(server.url)
    p.fill("#speed", "0.02")
    hold_key(p, server)
    seen = statuses(server)
    # The page's main thread busy for 130 ms (a loaded machine was seen to pause it up to
    # 160 ms): longer than the arm's command_timeout_s of 0.1 s, well inside the lease.
    pause_ms = 1000 * info["arm"]["command_timeout_s"] + 30
    p.evaluate(
        "(ms) => { const end = performance.now() + ms; while (performance.now() < end); }",
        pause_ms,
    )
    time.sleep(0.2)
    assert "timeout" not in [s for _, s in seen]
    # Hung for 1.5 s with its socket open: the arm stops within the timeout.
    hung = time.monotonic()
    p.evaluate("() => { const end = performance.now() + 1500; while (performance.now() < end); }")
    first = next((at for at, s in seen if s == "timeout" and at > hung), None)
    assert first is not None and first - hung < lease + 0.1, (first, hung, lease)
    p.keyboard.up("ArrowRight")
    wait_at_rest(server)
    # Closed mid-jog: the socket closes and the arm stops at once, braking.
    hold_key(p, server)
    closed = time.monotonic()
    page.close()
    pages.remove(page)
    rest = wait_at_rest(server)
    stopped = next(at for at, s in seen if s in ("stopped", "timeout") and at > closed)
    assert stopped - closed < lease + 0.1 and rest["status"] in ("stopped", "timeout")


# ---------------------------------------------------------------------- limits in words
def limit_names() -> set[str]:
    """Every limit name the loop can report: the config keys written in control/ and
    moves/ (the joints' for the desk arm's), "reach", "joint_rate", "workspace"."""
    text = "\n".join(f.read_text() for d in ("control", "moves") for f in (SRC / d).rglob("*.py"))
    keys = set(re.findall(r'"((?:workspace|arm)\.[a-z_]+)"', text))
    keys |= {f"joints.{j}.{side}_deg" for j in ("alpha", "beta") for side in ("min", "max")}
    keys |= set(re.findall(r'"(reach|joint_rate|joint_accel|workspace|no_going_back)"', text))
    keys |= {
        f"joints.{j}.{what}"
        for j in ("alpha", "beta")
        for what in ("max_rate_dps", "max_accel_dps2", "raw_min", "raw_max", "pulse_min_us")
    }
    return keys


def test_every_limit_the_server_can_report_has_words_on_the_page(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    names = sorted(limit_names())
    assert {"reach", "workspace.floor_m", "joint_rate", "no_going_back"} <= set(names), names
    shown = p.evaluate(
        """(names) => {
            const panel = window.armjog.panel;
            const t0 = { x: 0, y: 0.3, alpha: 1, beta: 2, alpha_rate: 0, beta_rate: 0, scale: 1,
                         manipulability: 0.5, status: 'at_limit', joints: {}, mode: 'jog' };
            const out = {};
            for (const n of names) {
                panel.update({ ...t0, limit: n });
                out[n] = document.getElementById('limit').textContent;
            }
            panel.update({ ...t0, limit: 'reach', limits: ['reach', 'workspace.floor_m'] });
            out['*list'] = document.getElementById('limit').textContent;
            return out;
        }""",
        names,
    )
    for name in names:
        words = shown[name].removeprefix("limit: ")
        plain = name not in words if "." in name else len(words) > len(name) + 8
        assert plain and not words.startswith("a limit of the arm file"), f"{name}: {words!r}"
    assert "fully stretched" in shown["*list"] and "floor" in shown["*list"], shown["*list"]


# ---------------------------------------------------------------------- the target card
def test_the_target_card_never_covers_the_workspace_and_a_refusal_is_in_words(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    p.click("#mode-go")
    p.mouse.click(*screen_point(p, -0.1, 0.2))  # a target: the card shows
    p.wait_for_selector("#target-card[data-kind=ok]")
    x, y = screen_point(p, 0.3, 0.25)
    hit = p.evaluate("([x, y]) => document.elementFromPoint(x, y).id", [x, y])
    assert hit == "workspace", f"a click at (300, 250) mm lands on {hit!r}"
    p.mouse.click(x, y)  # out of reach
    p.wait_for_selector("#target-card[data-kind=refused]")
    text = p.text_content("#target-text") or ""
    assert "too far: the arm reaches 350 mm from its base" in text, text
    assert "segment" not in text and "unreachable" not in text, text
    assert p.is_hidden("#target-detail-text")
    p.click("#target-detail")
    assert "segment 1 of 1" in (p.text_content("#target-detail-text") or "")
    boxes = p.evaluate(
        """() => {
            const v = window.armjog.view;
            const c = v.canvas.getBoundingClientRect();
            const b = v.ws.bounds;
            const [x0, y1] = v.px(Math.min(b.x_min, 0), Math.max(b.y_max, 0));
            const [x1, y0] = v.px(Math.max(b.x_max, 0), Math.min(b.y_min, 0));
            const r = document.getElementById('target-card').getBoundingClientRect();
            return { ws: [c.left + x0, c.top + y1, c.left + x1, c.top + y0],
                     card: [r.left, r.top, r.right, r.bottom] };
        }"""
    )
    ws, card = boxes["ws"], boxes["card"]
    overlap = min(ws[2], card[2]) > max(ws[0], card[0]) and min(ws[3], card[3]) > max(
        ws[1], card[1]
    )
    assert not overlap, boxes


def test_on_a_320_px_phone_a_refusal_is_short_and_clear_of_stop(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = phone_page(browser, pages, (320, 568)).open(server.url)
    p.click("#mode-go")
    p.mouse.click(*screen_point(p, 0.3, 0.25))
    p.wait_for_selector("#target-card[data-kind=refused]")
    box = p.evaluate(
        """() => {
            const r = document.getElementById('target-card').getBoundingClientRect();
            const s = document.getElementById('stop').getBoundingClientRect();
            return { card: [r.top, r.bottom, r.height], stop: s.top };
        }"""
    )
    top, bottom, height = box["card"]
    assert height < 140, box
    assert top >= 0 and bottom <= box["stop"], f"the refusal runs under STOP: {box}"


# ---------------------------------------------------------------------- the session
def test_after_a_watchers_stop_the_driver_reads_the_buttons_word(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    driver = new_page(browser, pages).open(server.url)
    watcher = new_page(browser, pages).open(server.url, role="viewer")
    hold_key(driver, server)
    watcher.click("#stop")
    driver.wait_for_selector("body[data-role=viewer]")
    driver.keyboard.up("ArrowRight")
    # A jog that was on its way when the seat went (sent here on purpose).
    driver.evaluate("window.armjog.connection.send({type: 'jog', vx: 0.01, vy: 0})")
    driver.wait_for_selector(".toast.error")
    toasts = driver.eval_on_selector_all(".toast", "els => els.map(e => e.textContent)")
    assert not any("take_over" in t for t in toasts), toasts
    button = driver.text_content("#take-over")
    assert button == "Drive" and any(f"press {button} to drive" in t for t in toasts), toasts


def test_two_tabs_on_one_machine_are_told_apart(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    first = new_page(browser, pages).open(server.url)
    second = new_page(browser, pages).open(server.url, role="viewer")
    labels = [c.label for c in server.arm_server.session.clients]
    assert len(labels) == 2 and labels[0] != labels[1], labels
    names = [pg.evaluate("window.armjog.tab") for pg in (first, second)]
    assert names[0] != names[1]
    assert f"tab {names[0]}" in (first.text_content("#role") or "")
    assert f"tab {names[0]} drives" in (second.text_content("#role") or "")
    second.click("#take-over")
    first.wait_for_selector(".toast.role")
    assert f"tab {names[1]} took over" in (first.text_content(".toast.role") or "")


# ---------------------------------------------------------------------- a finished program
def test_a_finished_programs_bar_goes_and_its_path_with_it_and_a_reload_shows_neither(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    p.click("#tab-program")
    p.fill("#program-text", SHORT)
    p.wait_for_selector("#program-run:not([disabled])")
    p.click("#program-run")
    p.wait_for_selector("body[data-move=finished]", timeout=30_000)
    p.wait_for_selector("#move-bar", state="hidden", timeout=6_000)
    wait_at_rest(server)
    time.sleep(0.6)  # the editor plans again from where the arm rests: not drawn
    assert p.evaluate("Object.keys(window.armjog.view.overlays)") == []
    p.reload()
    p.wait_for_selector("body[data-conn=open][data-move=finished]")
    assert p.is_hidden("#move-bar")
    assert "move" not in p.evaluate("Object.keys(window.armjog.view.overlays)")


# ---------------------------------------------------------------------- the server gone
def test_with_the_server_gone_the_readouts_are_greyed_out(
    browser: Any, pages: list[BrowserPage]
) -> None:
    page = new_page(browser, pages)
    page.expected += ["WebSocket", "ERR_CONNECTION_REFUSED"]
    with running_server() as server:
        p = page.open(server.url)
        p.wait_for_function("document.getElementById('tip-x').textContent !== '—'")
        assert float(p.evaluate("getComputedStyle(document.getElementById('tip-x')).opacity")) == 1
    p.wait_for_selector("body[data-conn=closed]")
    opacity = float(p.evaluate("getComputedStyle(document.getElementById('tip-speed')).opacity"))
    assert opacity < 0.5, opacity
    assert "not connected" in (p.text_content("#status-text") or "")


# ---------------------------------------------------------------------- teach
def test_a_wait_set_for_one_mark_applies_to_that_mark_only(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    p.click("#tab-teach")
    p.fill("#mark-wait", "1.5")
    p.click("#mark")
    p.click("#mark")
    keyframes = p.evaluate("window.armjog.teach.keyframes")
    assert keyframes[0].get("wait_s") == 1.5 and "wait_s" not in keyframes[1], keyframes
    assert p.input_value("#mark-wait") == ""
