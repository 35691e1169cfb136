"""The page in 3D for the README: ``python docs/make_page_media.py`` writes
docs/page3d.png (a screenshot of the page driving the SO-101 example in 3D) and
docs/page3d.gif (a short jog in 3D: round the base, up, out and the tool's pitch).

It drives the real page: an armjog server on loopback with ``examples/so101_feetech.toml``
on the simulated backend, and Debian's Chromium through Playwright (``pip install
"armjog[test]"``, ``apt-get install chromium``), holding keys as a user does and saving a
PNG of the page every frame; Pillow makes the GIF from them (``armjog[plot]``).
"""

from __future__ import annotations

import io
import itertools
import shutil
import sys
import time
from pathlib import Path
from typing import Any

from PIL import Image

from armjog.config import load_config
from armjog.server.runner import BackgroundServer

ROOT = Path(__file__).resolve().parents[1]
ARM = ROOT / "examples" / "so101_feetech.toml"

#: The jog the GIF shows: (keys held, seconds).
JOG: list[tuple[tuple[str, ...], float]] = [
    (("ArrowLeft",), 1.6),
    (("KeyE",), 1.0),
    (("KeyT",), 0.0),  # the cylindrical frame: up is out from the base
    (("ArrowUp",), 1.0),
    (("KeyR",), 0.8),
    (("ArrowRight", "KeyQ"), 1.4),
]
#: The GIF: this many frames a second of the jog, this wide (px).
GIF_FPS = 8
GIF_WIDTH = 560

CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-dev-shm-usage",
    "--disable-background-timer-throttling",
    "--disable-renderer-backgrounding",
]


def _wait(condition: Any, timeout_s: float = 20.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise RuntimeError("timed out waiting for the arm")
        time.sleep(0.02)


def make(
    screenshot: Path,
    gif: Path,
    jog: list[tuple[tuple[str, ...], float]] = JOG,
    browser: Any = None,
) -> int:
    """Write the screenshot and the GIF; the number of the GIF's frames. ``browser``: a
    Playwright browser to use (else Chromium is launched)."""
    if browser is None:
        from playwright.sync_api import sync_playwright

        chromium = shutil.which("chromium") or shutil.which("chromium-browser")
        if chromium is None:
            raise RuntimeError("Debian's chromium is needed: apt-get install chromium")
        with sync_playwright() as pw:
            launched = pw.chromium.launch(
                executable_path=chromium, headless=True, args=CHROMIUM_ARGS
            )
            try:
                return make(screenshot, gif, jog, launched)
            finally:
                launched.close()
    frames: list[Image.Image] = []
    times: list[float] = []
    with BackgroundServer(load_config(ARM)) as server:
        _wait(lambda: "tick" in server.loop.telemetry)
        context = browser.new_context(
            viewport={"width": 1280, "height": 800}, device_scale_factor=1
        )
        page = context.new_page()
        page.goto(server.url)
        page.wait_for_selector("body[data-conn=open][data-role=driver][data-view='3d']")
        page.wait_for_function("() => window.armjog.view3d && window.armjog.view3d.points")
        clip = page.locator(".stage").bounding_box()

        def grab() -> None:
            shot = page.screenshot(clip=clip, type="jpeg", quality=90)
            times.append(time.monotonic())
            image = Image.open(io.BytesIO(shot)).convert("RGB")
            height = round(image.height * GIF_WIDTH / image.width)
            frames.append(image.resize((GIF_WIDTH, height), Image.Resampling.LANCZOS))

        grab()
        for keys, seconds in jog:
            for key in keys:
                page.keyboard.down(key)
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                next_at = time.monotonic() + 1.0 / GIF_FPS
                grab()
                time.sleep(max(0.0, next_at - time.monotonic()))
            for key in keys:
                page.keyboard.up(key)
        _wait(lambda: server.loop.telemetry["status"] == "stopped")
        for _ in range(3):
            grab()
        page.screenshot(path=str(screenshot))
        context.close()
    palette = frames[len(frames) // 2].quantize(colors=96, method=Image.Quantize.MEDIANCUT)
    gif_frames = [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    # Each frame shows for as long as it took to the next (the page's own pace), the
    # last one a second.
    durations = [max(20, round(1000 * (b - a))) for a, b in itertools.pairwise(times)] + [1000]
    gif_frames[0].save(
        gif,
        save_all=True,
        append_images=gif_frames[1:],
        duration=durations,
        loop=0,
        optimize=True,
    )
    return len(gif_frames)


if __name__ == "__main__":
    n = make(ROOT / "docs" / "page3d.png", ROOT / "docs" / "page3d.gif")
    gif = ROOT / "docs" / "page3d.gif"
    print(f"docs/page3d.png, docs/page3d.gif ({n} frames, {gif.stat().st_size // 1024} KiB)")
    sys.exit(0)
