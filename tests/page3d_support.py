"""Reading the page's 3D view in a real browser: where it drew the tool point, the
pixels of its WebGL canvas, its camera, and its frame rate."""

from __future__ import annotations

from typing import Any

#: The tool point's colour when the arm is stopped (view3d.js STATUS_COLORS.stopped).
STOPPED_RGB = (0x94, 0xA3, 0xB8)


def open_3d(p: Any, adaptive: bool = False) -> None:
    """Show the 3D view (V on a planar arm's page) and wait for a drawn frame. Unless
    ``adaptive``, its resolution is held at the screen's (a test comparing pixels
    before and after a jog needs the same pixels)."""
    if p.evaluate("() => document.body.dataset.view") != "3d":
        p.keyboard.press("KeyV")
    p.wait_for_function(
        "() => window.armjog.view3d && window.armjog.view3d.frameWorkMs.length > 0"
        " && document.body.dataset.view === '3d'"
    )
    p.evaluate("(on) => { window.armjog.view3d.adaptive = on; }", adaptive)
    settle(p)


def settle(p: Any) -> None:
    """Wait until the latest change is drawn."""
    p.wait_for_function("() => window.armjog.view3d.points && !window.armjog.view3d.dirty")


def drawn_tip(p: Any) -> dict[str, Any]:
    """{world: [x, y, z] m, screen: [x, y] CSS px of the canvas}: where the tip is drawn."""
    settle(p)
    tip: dict[str, Any] = p.evaluate("() => window.armjog.view3d.drawnTip()")
    return tip


def pixels(p: Any, points: list[tuple[float, float]]) -> list[tuple[int, int, int]]:
    """The 3D canvas's colours at canvas points (CSS px), as drawn now."""
    settle(p)
    colours = p.evaluate(
        """(points) => {
            // Drawn again and copied in one task: the page's WebGL canvas keeps no
            // drawing buffer after a frame is shown (preserveDrawingBuffer false).
            window.armjog.view3d.draw(performance.now());
            const c = document.getElementById('workspace3d');
            const copy = document.createElement('canvas');
            copy.width = c.width;
            copy.height = c.height;
            const g = copy.getContext('2d');
            g.drawImage(c, 0, 0);
            const k = c.width / c.clientWidth;
            return points.map(([x, y]) => {
                const d = g.getImageData(Math.round(x * k), Math.round(y * k), 1, 1).data;
                return [d[0], d[1], d[2]];
            });
        }""",
        [list(q) for q in points],
    )
    return [tuple(c) for c in colours]


def snapshot(p: Any, step: int = 7) -> list[int]:
    """Every ``step``-th pixel of the 3D canvas as packed RGB, as drawn now."""
    settle(p)
    result: list[int] = p.evaluate(
        """(step) => {
            // Drawn again and copied in one task: the page's WebGL canvas keeps no
            // drawing buffer after a frame is shown (preserveDrawingBuffer false).
            window.armjog.view3d.draw(performance.now());
            const c = document.getElementById('workspace3d');
            const copy = document.createElement('canvas');
            copy.width = c.width;
            copy.height = c.height;
            const g = copy.getContext('2d');
            g.drawImage(c, 0, 0);
            const d = g.getImageData(0, 0, c.width, c.height).data;
            const out = [];
            for (let i = 0; i < d.length; i += 4 * step) {
                out.push((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
            }
            return out;
        }""",
        step,
    )
    return result


def near(colour: tuple[int, int, int], expected: tuple[int, int, int], tolerance: int = 6) -> bool:
    return all(abs(a - b) <= tolerance for a, b in zip(colour, expected, strict=True))


def camera_direction(p: Any) -> list[float]:
    """The unit vector from the orbit's target to the camera."""
    direction: list[float] = p.evaluate(
        """() => {
            const v = window.armjog.view3d;
            const d = v.camera.position.clone().sub(v.controls.target).normalize();
            return [d.x, d.y, d.z];
        }"""
    )
    return direction


#: Counts requestAnimationFrame callbacks and the 3D view's own frame work for
#: ``seconds``; resolves to {fps, frames, seconds, work: {count, median, p95, max}}.
MEASURE_FRAMES = """
(seconds) => new Promise((resolve) => {
    const view = window.armjog.view3d;
    view.frameWorkMs.length = 0; // from now on
    const stamps = [];
    const tick = (now) => {
        stamps.push(now);
        if (now - stamps[0] < seconds * 1000) requestAnimationFrame(tick);
        else {
            const samples = view.frameWorkMs.slice().sort((a, b) => a - b);
            const at = (q) => samples[Math.min(samples.length - 1, Math.floor(q * samples.length))];
            const gaps = stamps.slice(1).map((t, i) => t - stamps[i]).sort((a, b) => a - b);
            const span = (stamps[stamps.length - 1] - stamps[0]) / 1000;
            resolve({
                fps: (stamps.length - 1) / span,
                frames: stamps.length - 1,
                seconds: span,
                gap_p95_ms: gaps[Math.floor(0.95 * gaps.length)],
                drawn: samples.length,
                resolution: view.resolution,
                work: { median: at(0.5), p95: at(0.95), max: samples[samples.length - 1] },
            });
        }
    };
    requestAnimationFrame(tick);
})
"""
