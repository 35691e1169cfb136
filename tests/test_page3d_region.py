"""A spatial arm's reachable region in the page's 3D view, in a real browser (Playwright,
Debian's Chromium by path) against a real server running ``examples/so101_feetech.toml``
on the simulated backend: the view outlines the region of the arm's vertical plane, its
vertices on the edge of where the arm's own model allows the tool point, the outline
turns with the base as the arm is jogged round it, and the legend names it."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from armjog.config import load_config
from armjog.moves.reach import allowed
from armjog.server.region import plane_point, plane_settings
from armjog.server.runner import BackgroundServer
from browser_support import (
    BrowserPage,
    api_state,
    new_page,
    running_server,
    wait_at_rest,
    wait_until,
)
from page3d_support import open_3d, snapshot

SO101 = Path(__file__).resolve().parents[1] / "examples" / "so101_feetech.toml"


@pytest.fixture
def server() -> Iterator[BackgroundServer]:
    with running_server(config=load_config(SO101)) as s:
        yield s


def _region(p: Any) -> np.ndarray:
    points = p.evaluate("() => window.armjog.view3d.regionPoints()")
    return np.array(points, dtype=float).reshape(-1, 3)


def _on_the_edge(server: BackgroundServer, grid: dict[str, Any], yaw: float, points: Any) -> None:
    """Each world point, taken into the arm's plane at ``yaw``, lies halfway between two
    neighbouring cell centres of which the model allows exactly one (from the point's
    own side of the yaw axis)."""
    settings = plane_settings(server.loop.config)
    c, s, cell = math.cos(yaw), math.sin(yaw), grid["cell"]
    for x, y, z in points:
        u = x * c + y * s
        assert -x * s + y * c == pytest.approx(grid["lateral"], abs=1e-6)  # in the plane
        fu = (u - grid["x_min"]) / cell - 0.5
        if abs(fu - round(fu)) < 1e-3:  # at a cell centre in u: between two cells in z
            ends = [(u, z - cell / 2), (u, z + cell / 2)]
        else:
            ends = [(u - cell / 2, z), (u + cell / 2, z)]
        got = [
            allowed(settings, plane_point(grid, a, b, yaw), -1.0 if a < 0.0 else 1.0)
            for a, b in ends
        ]
        assert got[0] != got[1], (x, y, z, ends, got)


def test_the_3d_view_outlines_a_spatial_arms_region_turning_with_the_base(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    p = new_page(browser, pages).open(server.url)
    open_3d(p)
    assert p.is_visible("#legend-region-3d")
    assert "reachable in the arm's plane at pitch" in p.text_content("#legend-region-3d")
    grid = api_state(server)["workspace"]["grid"]
    assert grid["axes"] == ["u", "z"]
    rest = wait_at_rest(server)
    before = _region(p)
    assert len(before) > 100 and len(before) % 2 == 0
    rng = np.random.default_rng(1212)
    _on_the_edge(server, grid, rest["yaw"], before[rng.choice(len(before), 60, replace=False)])
    # The outline reaches out to the tool stretched level (the start pitch) in front.
    g = server.loop.config
    assert g.spatial is not None
    reach = g.spatial.shoulder_radial + g.l1 + g.l2 + (g.spatial.tool_length or 0.0)
    farthest = float(np.hypot(before[:, 0], before[:, 1]).max())
    assert reach - 2 * grid["cell"] < farthest <= reach + grid["cell"], (farthest, reach)
    # Drawn: hidden, the picture changes.
    shot = snapshot(p, step=3)
    p.evaluate("() => { const v = window.armjog.view3d; v.region.visible = false; v.dirty = 1; }")
    changed = sum(a != b for a, b in zip(shot, snapshot(p, step=3), strict=True))
    assert changed > 100, changed
    p.evaluate("() => { const v = window.armjog.view3d; v.region.visible = true; v.dirty = 1; }")

    # Round the base: the outline turns with the yaw, onto the edge at the new yaw.
    p.keyboard.down("ArrowLeft")
    try:
        wait_until(
            lambda: server.loop.telemetry["yaw"] > rest["yaw"] + 0.25, what="the base to turn"
        )
    finally:
        p.keyboard.up("ArrowLeft")
    wait_until(lambda: server.loop.telemetry["status"] == "stopped", what="the page's stop")
    turned = wait_at_rest(server)
    p.wait_for_function("() => !window.armjog.view3d.dirty")
    after = _region(p)
    turn = turned["yaw"] - rest["yaw"]
    assert turn > 0.25
    c, s = math.cos(turn), math.sin(turn)
    rotated = before @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    assert np.abs(after - rotated).max() < 1e-5
    _on_the_edge(server, grid, turned["yaw"], after[rng.choice(len(after), 60, replace=False)])


def test_a_wrist_arms_region_follows_the_pitch_it_rests_at(
    browser: Any, server: BackgroundServer, pages: list[BrowserPage]
) -> None:
    """The region is at one pitch of the tool: once the arm rests at another, the page
    asks for the region there and draws it, and the legend says the new pitch."""
    p = new_page(browser, pages).open(server.url)
    open_3d(p)
    start = wait_at_rest(server)
    first = p.evaluate("() => window.armjog.view3d.regionGrid")
    assert first["pitch"] == pytest.approx(start["pitch"], abs=math.radians(0.5))
    before = _region(p)
    p.keyboard.down("KeyR")
    try:
        wait_until(
            lambda: server.loop.telemetry["pitch"] > start["pitch"] + math.radians(20),
            what="the pitch to turn up",
        )
    finally:
        p.keyboard.up("KeyR")
    wait_until(lambda: server.loop.telemetry["status"] == "stopped", what="the page's stop")
    rest = wait_at_rest(server)
    p.wait_for_function(
        "(pitch) => Math.abs(window.armjog.view3d.regionGrid.pitch - pitch) < 0.009",
        arg=rest["pitch"],
    )
    grid = p.evaluate("() => window.armjog.view3d.regionGrid")
    words = f"at pitch {math.degrees(grid['pitch']):.0f}°"
    p.wait_for_function(
        "(w) => document.getElementById('legend-region-3d').textContent.includes(w)", arg=words
    )
    p.wait_for_function("() => !window.armjog.view3d.dirty")
    after = _region(p)
    assert after.shape != before.shape or np.abs(after - before).max() > 0.005
    rng = np.random.default_rng(1213)
    _on_the_edge(server, grid, rest["yaw"], after[rng.choice(len(after), 60, replace=False)])
