"""STOP on the smallest phone (Playwright, Debian's Chromium by path), 320×568 with
touch: always on the screen without scrolling, in the states that used to push it below
the fold (a long refused target's reason, a watcher's taller header), and covering none
of the other controls: none on the first screen, each, scrolled to, is reached by a tap
at its centre, and with the page scrolled to its end nothing is left under STOP."""

from __future__ import annotations

from typing import Any

from armjog.server.runner import BackgroundServer
from browser_support import BrowserPage, phone_page, screen_point

SIZE = (320, 568)

#: The boxes of STOP and of every other control shown, with the page scrolled to its
#: top (``where`` 'top') or its end ('end'), as [left, top, right, bottom] CSS px.
BOXES = """(where) => {
  const root = document.scrollingElement;
  window.scrollTo(0, where === 'top' ? 0 : root.scrollHeight);
  const box = (e) => {
    const r = e.getBoundingClientRect();
    return [r.left, r.top, r.right, r.bottom];
  };
  const stop = document.getElementById('stop');
  const controls = [];
  const selector = 'button, input, select, textarea, [role=tab], #joystick';
  for (const e of document.querySelectorAll(selector)) {
    if (e === stop || e.closest('[hidden]') || e.getClientRects().length === 0) continue;
    const r = e.getBoundingClientRect();
    if (r.width === 0 || r.height === 0) continue;
    controls.push({ name: e.id ? '#' + e.id : e.outerHTML.slice(0, 60), box: box(e) });
  }
  const [l, t, r, b] = box(stop);
  const hit = document.elementFromPoint((l + r) / 2, (t + b) / 2);
  return {
    scrolled: window.scrollY,
    stop: box(stop),
    stopHit: hit !== null && hit.closest('#stop') !== null,
    controls,
    innerWidth: window.innerWidth,
    innerHeight: window.innerHeight,
  };
}"""

#: What a tap at the centre of a control scrolled to lands on: '' for the control (or,
#: for a watcher's joystick and speed, the note over them that says who drives).
TAP = """(name) => {
  const e = name.startsWith('#') ? document.querySelector(name) : null;
  if (e === null) return '';
  e.scrollIntoView({ block: 'center', inline: 'nearest' });
  const r = e.getBoundingClientRect();
  const hit = document.elementFromPoint(r.left + r.width / 2, r.top + r.height / 2);
  if (hit === null) return 'nothing';
  if (e.contains(hit)) return '';
  // a watcher's controls are under the note saying who drives, on purpose
  if (hit.closest('#viewing') && e.closest('.controls')) return '';
  return hit.closest('#stop') ? 'STOP' : hit.outerHTML.slice(0, 80);
}"""


def small_phone(browser: Any, pages: list[BrowserPage]) -> BrowserPage:
    return phone_page(browser, pages, SIZE)


def overlap(a: list[float], b: list[float]) -> bool:
    return min(a[2], b[2]) - max(a[0], b[0]) > 0.5 and min(a[3], b[3]) - max(a[1], b[1]) > 0.5


def assert_stop_pinned(p: Any, state: str, first_screen: bool = False) -> None:
    """STOP wholly on the screen, at the page's top and at its end, reached by a tap;
    no other control under it at the end (and with ``first_screen``, the page as it
    opened, at its top), and each control reached by a tap once scrolled to."""
    width, height = SIZE
    names: set[str] = set()
    for where in ("top", "end"):
        m = p.evaluate(BOXES, where)
        assert m["innerWidth"] == width and m["innerHeight"] == height, f"{state}: zoomed: {m}"
        left, top, right, bottom = m["stop"]
        assert left >= -0.5 and top >= -0.5 and right <= width + 0.5 and bottom <= height + 0.5, (
            f"{state}, page at its {where}: STOP is not wholly on the {width}×{height} screen: "
            f"{[round(v) for v in m['stop']]}"
        )
        assert m["stopHit"], f"{state}, page at its {where}: a tap on STOP lands elsewhere"
        if where == "top" and first_screen:
            under = [c["name"] for c in m["controls"] if overlap(c["box"], m["stop"])]
            assert not under, f"{state}: on the first screen STOP covers {under}"
        if where == "end":
            assert m["scrolled"] > 0, f"{state}: the page did not scroll (nothing tested)"
            under = [c["name"] for c in m["controls"] if overlap(c["box"], m["stop"])]
            assert not under, f"{state}: at the page's end STOP covers {under}"
        names |= {c["name"] for c in m["controls"]}
    assert len(names) >= 8, f"{state}: only {sorted(names)} found"
    for name in sorted(names):
        lands = p.evaluate(TAP, name)
        assert not lands, f"{state}: a tap on {name}, scrolled to, lands on {lands}"
    p.evaluate("window.scrollTo(0, 0)")


def test_stop_is_pinned_with_a_long_refused_target(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = small_phone(browser, pages).open(server.url)
    assert_stop_pinned(p, "idle", first_screen=True)
    p.click("#mode-go")
    p.wait_for_selector("body[data-mode=go]")
    p.mouse.click(*screen_point(p, 0.2, -0.02))  # below the floor
    p.wait_for_selector("#target-card[data-kind=refused]")
    text = p.text_content("#target-text") or ""
    assert "below the floor" in text, text
    p.click("#target-detail")  # the planner's message, long, behind the toggle
    detail = p.text_content("#target-detail-text") or ""
    assert "workspace.floor_m" in detail and len(detail) > 60, detail
    assert_stop_pinned(p, "a refused target")


def test_stop_is_pinned_for_a_watcher(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    small_phone(browser, pages).open(server.url)  # the driver
    watcher = small_phone(browser, pages).open(server.url, role="viewer")
    watcher.wait_for_selector("#take-over:not([hidden])")
    watcher.wait_for_selector("#viewing:not([hidden])")
    assert_stop_pinned(watcher, "watching", first_screen=True)
