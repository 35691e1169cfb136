"""The README's picture of the page in 3D and its GIF of a jog, made by
docs/make_page_media.py driving the real page (Playwright, Debian's Chromium) against a
real server running the SO-101 example. The test makes them from a short jog and checks
them; it writes docs/page3d.png and docs/page3d.gif when they are missing or
``ARMJOG_UPDATE_SCREENSHOT`` is set (else run the script: the full jog)."""

from __future__ import annotations

import importlib.util
import os
import shutil
from pathlib import Path
from typing import Any

from PIL import Image

from browser_support import require_chromium

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def media_script() -> Any:
    spec = importlib.util.spec_from_file_location("make_page_media", DOCS / "make_page_media.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_readmes_3d_screenshot_and_gif_come_from_the_real_page(
    browser: Any, tmp_path: Path
) -> None:
    require_chromium()
    script = media_script()
    png, gif = tmp_path / "page3d.png", tmp_path / "page3d.gif"
    jog = [(("ArrowLeft",), 0.8), (("KeyE",), 0.5)]
    frames = script.make(png, gif, jog, browser)
    assert frames >= 4
    assert png.stat().st_size > 30_000
    assert gif.stat().st_size < 1_000_000
    with Image.open(gif) as image:
        assert 4 <= image.n_frames <= frames  # (still frames merged)
        image.seek(0)
        first = image.convert("RGB")
        image.seek(image.n_frames - 1)
        last = image.convert("RGB")
    assert first.tobytes() != last.tobytes()  # the arm moved in it
    for name, made in (("page3d.png", png), ("page3d.gif", gif)):
        if os.environ.get("ARMJOG_UPDATE_SCREENSHOT") or not (DOCS / name).exists():
            shutil.copyfile(made, DOCS / name)
    for name in ("page3d.png", "page3d.gif"):
        assert f"docs/{name}" in (ROOT / "README.md").read_text()
    assert (DOCS / "page3d.gif").stat().st_size < 1_000_000
