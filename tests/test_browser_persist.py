"""The Teach keyframes and the Program editor's text survive a reload of the page (kept
in the browser's localStorage, per arm), in a real browser (Playwright, Debian's
Chromium by path); corrupt, old or foreign stored data and storage that is blocked or
full never break the page."""

from __future__ import annotations

import json
import math
from typing import Any

from armjog.server.runner import BackgroundServer
from browser_support import (
    BrowserPage,
    new_page,
    running_server,
    tip,
    wait_at_rest,
    wait_until,
)
from test_moves_support import GRIPPER_ARM, arm

HOME = (0.025, 0.3031)  # the desk arm's tip at its start pose, m

PROGRAM = """\
[program]
name = "kept"
speed_mps = 0.1

[[step]]
move_to = [-0.10, 0.25]

[[step]]
wait_s = 0.2
"""


def reload(p: Any) -> None:
    p.reload()
    p.wait_for_selector("body[data-conn=open][data-role=driver]")


def keyframe_texts(p: Any) -> list[str]:
    texts: list[str] = p.locator("#keyframes li span").all_text_contents()
    return texts


def stored(p: Any) -> dict[str, Any]:
    """Every armjog entry in the page's localStorage, parsed where it parses."""
    raw: dict[str, str] = p.evaluate(
        """() => Object.fromEntries(Object.keys(localStorage)
            .filter((k) => k.startsWith('armjog:')).map((k) => [k, localStorage.getItem(k)]))"""
    )
    out: dict[str, Any] = {}
    for key, value in raw.items():
        try:
            out[key] = json.loads(value)
        except ValueError:
            out[key] = value
    return out


def keys(p: Any) -> tuple[str, str]:
    """The storage keys of this page's keyframes and program text."""
    teach, program = p.evaluate("[window.armjog.saved.teach.key, window.armjog.saved.program.key]")
    return teach, program


def mark_two(p: Any, server: BackgroundServer) -> None:
    """Mark where the arm starts, jog left, mark there with a wait."""
    p.click("#tab-teach")
    p.keyboard.press("KeyM")
    p.keyboard.down("ArrowLeft")
    wait_until(lambda: tip(server)[0] < HOME[0] - 0.03, what="jogging left")
    p.keyboard.up("ArrowLeft")
    wait_at_rest(server)
    p.fill("#mark-wait", "0.5")
    p.click("#mark")
    p.fill("#mark-wait", "")
    assert p.locator("#keyframes li").count() == 2


# ---------------------------------------------------------------------- kept
def test_keyframes_and_the_program_text_come_back_after_a_reload(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    mark_two(p, server)
    p.fill("#teach-name", "round trip")
    marked = keyframe_texts(p)
    assert "wait 0.5 s" in marked[1]
    p.click("#tab-program")
    p.fill("#program-text", PROGRAM)
    p.wait_for_selector("#program-summary[data-kind=ok]")

    reload(p)
    p.click("#tab-teach")
    assert keyframe_texts(p) == marked
    assert p.text_content("#keyframe-count") == "2 keyframes"
    assert p.input_value("#teach-name") == "round trip"
    assert p.is_enabled("#teach-save") and p.is_enabled("#teach-clear")
    dots = p.evaluate("window.armjog.view.overlays.marks.dots")
    assert math.dist(dots[0], HOME) < 2e-4 and len(dots) == 2
    p.click("#tab-program")
    assert p.input_value("#program-text") == PROGRAM
    p.wait_for_selector("#program-summary[data-kind=ok]")  # checked again, from here
    assert (p.text_content("#program-summary") or "").startswith("kept · 2 steps")
    assert p.is_enabled("#program-run")

    # The restored keyframes are as good as marked ones: into the editor, which keeps it.
    p.click("#tab-teach")
    p.click("#teach-edit")
    p.wait_for_selector("#program-summary:has-text('round trip · 3 steps')")
    taught = p.input_value("#program-text")
    reload(p)
    assert p.input_value("#program-text") == taught
    p.click("#tab-program")
    p.wait_for_selector("#program-summary:has-text('round trip · 3 steps')")

    # Clearing the list and emptying the editor forget them.
    p.click("#tab-teach")
    p.click("#teach-clear")
    p.click("#tab-program")
    p.fill("#program-text", "")
    reload(p)
    assert p.locator("#keyframes li").count() == 0
    assert p.text_content("#keyframe-count") == "no keyframes yet"
    assert p.input_value("#program-text") == ""
    assert p.evaluate("window.armjog.view.overlays.marks") is None
    assert stored(p) == {}


def changed_state(change: dict[str, dict[str, Any]]) -> Any:
    """A route handler that answers /api/state with ``change`` made to the real one."""

    def handle(route: Any) -> None:
        state = route.fetch().json()
        for part, values in change.items():
            state[part].update(values)
        route.fulfill(json=state)

    return handle


def test_they_are_kept_per_arm(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    page = new_page(browser, pages)
    p = page.open(server.url)
    mark_two(p, server)
    p.click("#tab-program")
    p.fill("#program-text", PROGRAM)
    teach_key, program_key = keys(p)
    assert "built-in desk arm" in teach_key and "0.2" in teach_key and "0.15" in teach_key
    assert set(stored(p)) == {teach_key, program_key}

    # The same address now serving another arm (renamed, then with a longer forearm).
    for change in ({"server": {"arm_name": "other.toml"}}, {"arm": {"l2": 0.16}}):
        p.route("**/api/state", changed_state(change))
        reload(p)
        assert p.locator("#keyframes li").count() == 0
        assert p.input_value("#program-text") == ""
        assert keys(p) != (teach_key, program_key)
        p.unroute("**/api/state")
    assert set(stored(p)) == {teach_key, program_key}  # the other arm's page forgot nothing

    reload(p)
    assert p.locator("#keyframes li").count() == 2
    assert p.input_value("#program-text") == PROGRAM


def test_gripper_actions_are_kept_on_an_arm_with_a_gripper(
    browser: Any, pages: list[BrowserPage]
) -> None:
    with running_server(config=arm(GRIPPER_ARM)) as server:
        p = new_page(browser, pages).open(server.url)
        p.click("#tab-teach")
        p.select_option("#mark-gripper", "close")
        p.click("#mark")
        reload(p)
        assert "gripper close" in keyframe_texts(p)[0]


# ---------------------------------------------------------------------- robust
BAD_TEACH = [
    "{not json",
    "null",
    "42",
    "[]",
    '"text"',
    json.dumps({"keyframes": [{"x": 0.0, "y": 0.3}]}),  # from before versions
    json.dumps({"v": 0, "keyframes": [{"x": 0.0, "y": 0.3}]}),
    json.dumps({"v": 2, "keyframes": [{"x": 0.0, "y": 0.3}]}),  # a newer page's
    json.dumps({"v": 1}),
    json.dumps({"v": 1, "keyframes": "abc"}),
    json.dumps({"v": 1, "keyframes": [None]}),
    json.dumps({"v": 1, "keyframes": [{"x": "0", "y": 0.3}]}),
    json.dumps({"v": 1, "keyframes": [{"x": 0.0}]}),
    json.dumps({"v": 1, "keyframes": [{"x": 1e300, "y": 0.3}]}),
    json.dumps({"v": 1, "keyframes": [{"x": 0.0, "y": 0.3, "gripper": "open"}]}),  # no gripper
    json.dumps({"v": 1, "keyframes": [{"x": 0.0, "y": 0.3, "wait_s": -1}]}),
    json.dumps({"v": 1, "keyframes": [{"x": 0.0, "y": 0.3, "wait_s": "1"}]}),
    json.dumps({"v": 1, "keyframes": [{"x": 0.0, "y": 0.3}] * 501}),  # over the limit
    json.dumps({"v": 1, "keyframes": [{"x": 0.0, "y": 0.3}, {"x": 0.1, "y": None}]}),
]
BAD_PROGRAM = [
    "{not json",
    "null",
    "[]",
    json.dumps({"text": PROGRAM}),
    json.dumps({"v": 2, "text": PROGRAM}),
    json.dumps({"v": 1}),
    json.dumps({"v": 1, "text": 42}),
    json.dumps({"v": 1, "text": ""}),
    json.dumps({"v": 1, "text": "x" * (4 * 65536 + 1)}),
]


def test_corrupt_old_or_foreign_stored_data_is_ignored(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    teach_key, program_key = keys(p)
    for i in range(max(len(BAD_TEACH), len(BAD_PROGRAM))):
        teach, program = BAD_TEACH[i % len(BAD_TEACH)], BAD_PROGRAM[i % len(BAD_PROGRAM)]
        p.evaluate("([k, v]) => localStorage.setItem(k, v)", [teach_key, teach])
        p.evaluate("([k, v]) => localStorage.setItem(k, v)", [program_key, program])
        reload(p)
        assert p.locator("#keyframes li").count() == 0, teach
        assert p.text_content("#keyframe-count") == "no keyframes yet"
        assert p.input_value("#program-text") == "", program[:80]
        assert p.is_hidden("#fault")
    # Still a working page, which writes good data over the bad.
    p.click("#tab-teach")
    p.click("#mark")
    assert stored(p)[teach_key]["keyframes"] == [{"x": 0.025, "y": 0.3031}]
    reload(p)
    assert p.locator("#keyframes li").count() == 1

    # A stored name that is not one, or a file name with control characters: defaults.
    good = {"v": 1, "keyframes": [{"x": 0.025, "y": 0.3031}], "name": 7}
    p.evaluate("([k, v]) => localStorage.setItem(k, v)", [teach_key, json.dumps(good)])
    kept = {"v": 1, "text": PROGRAM, "source": "bad\u0001name"}
    p.evaluate("([k, v]) => localStorage.setItem(k, v)", [program_key, json.dumps(kept)])
    reload(p)
    assert p.input_value("#teach-name") == "keyframes"
    assert p.locator("#keyframes li").count() == 1
    assert p.input_value("#program-text") == PROGRAM
    assert p.evaluate("window.armjog.editor.source") == "program"
    p.wait_for_selector("#program-summary[data-kind=ok]", state="attached")


#: localStorage throws on every use, as where the browser blocks site data.
BLOCKED = """
Object.defineProperty(window, "localStorage", {
  configurable: true,
  get() { throw new DOMException("The operation is insecure.", "SecurityError"); },
});
"""

#: Writes fail, as in a full storage (or an old Safari's private mode); reads work.
FULL = """
Storage.prototype.setItem = function () {
  throw new DOMException("The quota has been exceeded.", "QuotaExceededError");
};
"""


#: Counts the toasts saying that nothing is kept (they vanish after a few seconds).
COUNT_TOASTS = """
window.__notKept = 0;
new MutationObserver((records) => {
  for (const r of records) {
    for (const n of r.addedNodes) {
      if (n.classList && n.classList.contains("toast") && n.textContent.includes("does not keep")) {
        window.__notKept += 1;
      }
    }
  }
}).observe(document, { childList: true, subtree: true });
"""


def test_blocked_storage_only_means_nothing_is_kept(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    page = new_page(browser, pages)
    page.context.add_init_script(BLOCKED)
    page.context.add_init_script(COUNT_TOASTS)
    p = page.open(server.url)
    blocked = "(() => { try { localStorage; return 'open'; } catch { return 'blocked'; } })()"
    assert p.evaluate(blocked) == "blocked"
    p.click("#tab-teach")
    p.click("#mark")
    p.click("#mark")
    assert p.locator("#keyframes li").count() == 2  # the page works
    p.click("#tab-program")
    p.fill("#program-text", PROGRAM)
    p.wait_for_selector("#program-summary[data-kind=ok]")
    assert p.evaluate("window.__notKept") == 1  # said once
    p.evaluate("document.activeElement.blur()")  # the keys are the arm's again
    start = tip(server)
    p.keyboard.down("ArrowRight")
    wait_until(lambda: tip(server)[0] > start[0] + 0.01, what="jogging")
    p.keyboard.up("ArrowRight")
    wait_at_rest(server)
    reload(p)
    assert p.locator("#keyframes li").count() == 0
    assert p.input_value("#program-text") == ""


def test_full_storage_forgets_rather_than_bring_back_old_data(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    page = new_page(browser, pages)
    p = page.open(server.url)
    p.click("#tab-teach")
    p.click("#mark")
    p.click("#tab-program")
    p.fill("#program-text", PROGRAM)
    page.context.add_init_script(FULL)
    page.context.add_init_script(COUNT_TOASTS)
    reload(p)
    assert p.locator("#keyframes li").count() == 1  # read back; writes fail from here
    assert p.input_value("#program-text") == PROGRAM
    p.click("#tab-teach")
    assert p.evaluate("window.__notKept") == 0  # nothing written yet
    p.click("#mark")
    assert p.evaluate("window.__notKept") == 1
    assert p.locator("#keyframes li").count() == 2
    reload(p)
    # Not the one keyframe of before: that would look like the list was restored.
    assert p.locator("#keyframes li").count() == 0
    assert p.input_value("#program-text") == PROGRAM  # its text did not change since
