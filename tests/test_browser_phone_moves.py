"""The page on a phone (Playwright, Debian's Chromium by path): at 390×844 and 320×568,
with touch, nothing is wider than the screen in any state: idle, watching, the Program
tab (with a program, and with a refused one), the Teach tab with keyframes, a refused
target, a program with a long name running and paused, the reason it ended, and a page
loaded while the server still shows that finished move (which it does not show). STOP
and, while the move bar is shown, its Pause and Stop are wholly on the screen, and a tap
there reaches them (not a toast above them).

A mobile browser does not scroll sideways a page wider than the screen: it zooms out, and
``window.innerWidth`` grows with the page (a 506 px page on a 390 px phone reports
``innerWidth`` 506). So the widths are checked against the phone's width, not against
``innerWidth`` alone.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from armjog.server.runner import BackgroundServer
from browser_support import (
    BrowserPage,
    phone_page,
    screen_point,
    wait_until,
)

ROOT = Path(__file__).resolve().parent.parent

LONG_NAME = "pick the red block and drop it in bin 2"

#: The example square, under a name longer than a phone's move bar.
LONG_PROGRAM = (
    (ROOT / "examples" / "square.program.toml")
    .read_text(encoding="utf-8")
    .replace('name = "square and circle"', f'name = "{LONG_NAME}"')
)

#: A program with problems (a long key path, a long message) for the problems list.
REFUSED_PROGRAM = """\
[program]
name = "refused on purpose, with a name long enough to wrap on a phone"

[[step]]
move_to = [0.9, 0.9]

[[step]]
arc = { center = [-0.14, 0.19], sweep_deg = 360, radius_that_is_not_a_key = 1 }
"""

PHONES = [
    pytest.param((390, 844), id="390x844"),
    pytest.param((320, 568), id="320x568"),
]

#: Phones tall enough that STOP (and the move bar) is on the screen without scrolling,
#: whatever is shown. On a 320×568 one a refused target's reason or a watcher's header
#: can push STOP below the bottom edge: there it must be wholly on the screen once
#: scrolled to.
TALL = {(390, 844)}

#: The move bar's buttons, checked whenever the bar is shown.
MOVE_BUTTONS = ("#move-pause", "#move-stop")

#: Everything that is laid out wider than the screen (elements with a size, with their
#: left and right edges), whether the page scrolls or the phone zooms out; and how the
#: readouts' numbers fit in their cells.
MEASURE = """(width) => {
  const el = document.documentElement;
  const wide = [];
  for (const e of document.body.querySelectorAll('*')) {
    const r = e.getBoundingClientRect();
    if (r.width > 0 && r.height > 0 && (r.left < -0.5 || r.right > width + 0.5)) {
      const name = e.id ? '#' + e.id : e.tagName.toLowerCase() + '.' + e.className;
      wide.push(`${name} ${Math.round(r.left)}..${Math.round(r.right)}`);
    }
  }
  const cut = [];
  if (!document.getElementById('panel-readouts').hidden) {
    for (const cell of document.querySelectorAll('#panel-readouts .cell')) {
      const [label, value, unit] = cell.children;
      const [l, v, u] = [label, value, unit].map((c) => c.getBoundingClientRect());
      const c = cell.getBoundingClientRect();
      if (value.scrollWidth > value.clientWidth + 1 || l.right > v.left + 0.5
          || v.right > u.left + 0.5 || u.right > c.right + 0.5) {
        cut.push(`${label.textContent} = ${value.textContent} ${unit.textContent}`);
      }
    }
  }
  return {
    innerWidth: window.innerWidth,
    scrollWidth: el.scrollWidth,
    bodyWidth: document.body.scrollWidth,
    wide: wide.slice(0, 20),
    cut,
  };
}"""


#: Where a control's box is, scrolled as asked, and what a tap at its centre lands on
#: ('' for the control itself or something inside it).
LOCATE = """([selector, centre]) => {
  const control = document.querySelector(selector);
  if (centre) control.scrollIntoView({ block: 'center', inline: 'nearest' });
  else window.scrollTo(0, 0);
  const r = control.getBoundingClientRect();
  const hit = document.elementFromPoint(r.left + r.width / 2, r.top + r.height / 2);
  const lands = hit === null ? 'nothing' : hit.closest(selector) ? '' : hit.outerHTML.slice(0, 80);
  return { box: [r.left, r.top, r.right, r.bottom], lands };
}"""


def assert_fits(p: Any, size: tuple[int, int], state: str, *controls: str) -> None:
    """Nothing in the page is wider than the phone; STOP (and, while the move bar is
    shown, its Pause and Stop) is wholly on the screen, with the page at its top on a
    :data:`TALL` phone, and ``controls`` (selectors) once scrolled to; a tap at the
    centre of each reaches it."""
    width, height = size
    m = p.evaluate(MEASURE, width)
    assert m["innerWidth"] == width, f"{state}: the phone zoomed out to {m['innerWidth']} px: {m}"
    assert m["scrollWidth"] <= width and m["bodyWidth"] <= width, f"{state}: {m}"
    assert not m["wide"], f"{state}: laid out past the screen's edge: {m['wide']}"
    assert not m["cut"], f"{state}: readouts cut off: {m['cut']}"
    on_top = ["#stop"]
    if p.is_visible("#move-bar"):
        on_top += MOVE_BUTTONS
    checks = [(s, size not in TALL) for s in on_top] + [(s, True) for s in controls]
    for selector, centre in checks:
        assert p.is_visible(selector), f"{state}: {selector} is not shown"
        where = p.evaluate(LOCATE, [selector, centre])
        left, top, right, bottom = where["box"]
        inside = left >= -0.5 and right <= width + 0.5 and top >= -0.5 and bottom <= height + 0.5
        scrolled = "scrolled to" if centre else "at the top of the page"
        assert inside, (
            f"{state}: {selector} is not wholly on the {width}×{height} screen ({scrolled}): "
            f"{[round(v) for v in where['box']]}"
        )
        assert not where["lands"], f"{state}: a tap on {selector} lands on {where['lands']}"
    p.evaluate("window.scrollTo(0, 0)")


def run_long_program(p: Any) -> None:
    p.click("#tab-program")
    p.fill("#program-text", LONG_PROGRAM)
    p.wait_for_selector("#program-summary[data-kind=ok]")
    p.wait_for_selector("#program-run:not([disabled])")
    p.click("#program-run")
    p.wait_for_selector("body[data-move=running]")
    p.wait_for_selector("#move-pause:not([disabled])")
    assert LONG_NAME in (p.text_content("#move-name") or "")


# ---------------------------------------------------------------------- tests
@pytest.mark.parametrize("size", PHONES)
def test_idle_tabs_and_a_refused_target_fit_the_phone(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage], size: tuple[int, int]
) -> None:
    p = phone_page(browser, pages, size).open(server.url)
    assert_fits(p, size, "idle")

    p.click("#tab-program")
    p.fill("#program-text", LONG_PROGRAM)
    p.wait_for_selector("#program-summary[data-kind=ok]")
    p.wait_for_selector("#program-steps li")
    assert_fits(p, size, "the Program tab with a program", "#program-run")
    p.fill("#program-text", REFUSED_PROGRAM)
    p.wait_for_selector("#program-summary[data-kind=refused]")
    p.wait_for_selector("#program-problems li")
    assert_fits(p, size, "the Program tab with a refused program", "#program-run")

    p.click("#tab-teach")
    for _ in range(3):
        p.click("#mark")
    p.fill("#mark-wait", "0.5")
    p.click("#mark")
    wait_until(lambda: p.locator("#keyframes li").count() == 4, what="four keyframes")
    p.fill("#teach-name", LONG_NAME + " and then come back to the start")
    assert_fits(p, size, "the Teach tab with keyframes", "#mark", "#teach-save", "#teach-edit")

    p.click("#tab-readouts")
    p.click("#mode-go")
    p.wait_for_selector("body[data-mode=go]")
    p.mouse.click(*screen_point(p, 0.2, -0.02))  # below the floor
    p.wait_for_selector("#target-card[data-kind=refused]")
    assert "below the floor" in (p.text_content("#target-text") or "")
    assert_fits(p, size, "a refused target", "#target-go", "#target-clear")
    p.click("#target-detail")  # the planner's long message, behind the toggle
    assert "workspace.floor_m" in (p.text_content("#target-detail-text") or "")
    assert_fits(p, size, "a refused target's details", "#target-go", "#target-clear")
    p.click("#target-clear")

    watcher = phone_page(browser, pages, size).open(server.url, role="viewer")
    watcher.wait_for_selector("#take-over:not([hidden])")
    assert_fits(watcher, size, "watching", "#take-over")


@pytest.mark.parametrize("size", PHONES)
def test_a_running_move_with_a_long_name_and_its_end_fit_the_phone(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage], size: tuple[int, int]
) -> None:
    p = phone_page(browser, pages, size).open(server.url)
    run_long_program(p)
    assert_fits(p, size, "a program running")
    p.click("#tab-readouts")
    assert_fits(p, size, "a program running, readouts shown")

    p.locator("#move-pause").tap()
    p.wait_for_selector("body[data-move=paused]")
    p.wait_for_selector("#move-pause:text('Resume')")
    assert_fits(p, size, "a program paused")

    p.locator("#stop").tap()
    p.wait_for_selector("body[data-move=cancelled]")
    assert "STOP from" in (p.text_content("#move-detail") or "")
    assert p.is_visible("#move-bar")
    assert_fits(p, size, "the reason a program ended")


@pytest.mark.parametrize("size", PHONES)
def test_a_page_loaded_after_a_move_ended_fits_the_phone(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage], size: tuple[int, int]
) -> None:
    first = phone_page(browser, pages, size).open(server.url)
    run_long_program(first)
    first.locator("#stop").tap()
    first.wait_for_selector("body[data-move=cancelled]")

    # The server still describes the finished move: a page loaded now does not show it.
    p = phone_page(browser, pages, size).open(server.url, role="viewer")
    p.wait_for_selector("body[data-move=cancelled]")
    assert p.is_hidden("#move-bar")
    assert_fits(p, size, "a page loaded after the move ended")

    first.reload()
    first.wait_for_selector("body[data-conn=open]")
    first.wait_for_selector("body[data-move=cancelled]")
    assert first.is_hidden("#move-bar")
    assert_fits(first, size, "the driver's page reloaded after the move ended")
