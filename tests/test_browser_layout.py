"""Nothing is drawn under the mode toggle or the legend (Playwright, Debian's Chromium
by path). On a phone the toggle's buttons stack and the legend wraps onto two lines;
the drawing keeps clear of both (view.js measures them), at every size, and still
fills the width of the screen."""

from __future__ import annotations

from typing import Any

import pytest

from armjog.server.runner import BackgroundServer
from browser_support import BrowserPage, new_page

#: The box of the world (the reach, floor and box bounds the page draws), of the mode
#: toggle and of the legend, in CSS px of the page, as [left, top, right, bottom].
BOXES = """() => {
  const view = window.armjog.view;
  const c = view.canvas.getBoundingClientRect();
  const b = view.ws.bounds;
  const [x0, x1] = [Math.min(b.x_min, 0), Math.max(b.x_max, 0)];
  const [y0, y1] = [Math.min(b.y_min, 0), Math.max(b.y_max, 0)];
  const [l, t] = view.px(x0, y1);
  const [r, btm] = view.px(x1, y0);
  const box = (sel) => {
    const e = document.querySelector(sel).getBoundingClientRect();
    return [e.left, e.top, e.right, e.bottom];
  };
  return {
    world: [c.left + l, c.top + t, c.left + r, c.top + btm],
    canvas: [c.left, c.top, c.right, c.bottom],
    mode: box('.mode'),
    legend: box('.legend'),
  };
}"""


def overlap(a: list[float], b: list[float]) -> bool:
    return min(a[2], b[2]) - max(a[0], b[0]) > 0.5 and min(a[3], b[3]) - max(a[1], b[1]) > 0.5


@pytest.mark.parametrize("size", [(320, 568), (390, 844), (800, 1000), (1280, 800)])
def test_the_drawing_keeps_clear_of_the_toggle_and_the_legend(
    size: tuple[int, int], browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    width, height = size
    phone = width <= 420
    p = new_page(
        browser,
        pages,
        viewport={"width": width, "height": height},
        has_touch=phone,
        is_mobile=phone,
    ).open(server.url)
    p.wait_for_function("window.armjog && window.armjog.view && !window.armjog.view.dirty")
    m = p.evaluate(BOXES)
    for name in ("mode", "legend"):
        assert not overlap(m["world"], m[name]), (
            f"{width}×{height}: the drawing {[round(v) for v in m['world']]} runs under the "
            f"{name} {[round(v) for v in m[name]]}"
        )
    world_w = m["world"][2] - m["world"][0]
    canvas_w = m["canvas"][2] - m["canvas"][0]
    if width <= 900:  # a phone's or tablet's drawing is as wide as it can be
        assert world_w >= 0.8 * canvas_w, (
            f"{width}×{height}: drawing {world_w:.0f} of {canvas_w:.0f} px"
        )
