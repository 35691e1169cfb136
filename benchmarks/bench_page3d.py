"""The page's 3D view: frames per second while jogging, in headless Chromium.

Runs an armjog server on loopback with the SO-101 example (simulated backend), opens the
page at 1280×800 in Debian's Chromium (WebGL through its software renderer: no GPU) and,
while a held key jogs the arm, counts requestAnimationFrame callbacks over 5 s, with the
view's resolution adapting to the frame rate (as for a user) and held at the screen's,
alternating, side by side, and adaptive with the reachable region's outline and arcs
hidden ("no region": what drawing the region costs). It also prints the view's own work
per drawn frame (its update and three.js's render call in the page's thread) and the
machine's load.

    python benchmarks/bench_page3d.py [--rounds N] [--seconds S]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from armjog.config import load_config  # noqa: E402
from armjog.server.runner import BackgroundServer  # noqa: E402
from browser_support import CHROMIUM_ARGS, wait_at_rest, wait_until  # noqa: E402
from page3d_support import MEASURE_FRAMES, open_3d  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium")
    if chromium is None:
        print("needs Debian's chromium (apt-get install chromium)", file=sys.stderr)
        return 1
    config = load_config(ROOT / "examples" / "so101_feetech.toml")
    results: dict[str, list[dict[str, float]]] = {"adaptive": [], "full": [], "no region": []}
    with BackgroundServer(config) as server, sync_playwright() as pw:
        wait_until(lambda: "tick" in server.loop.telemetry, what="the loop")
        browser = pw.chromium.launch(executable_path=chromium, headless=True, args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1280, "height": 800}, device_scale_factor=1)
        page.goto(server.url)
        page.wait_for_selector("body[data-conn=open][data-role=driver]")
        for i in range(args.rounds):
            for mode in ("adaptive", "full", "no region"):
                open_3d(page, adaptive=mode != "full")
                page.evaluate(
                    """(on) => { const v = window.armjog.view3d;
                        for (const o of [v.region, v.regionSweep]) if (o) o.visible = on; }""",
                    mode != "no region",
                )
                if mode == "full":
                    page.evaluate(
                        "() => { const v = window.armjog.view3d; v.resolution = 1; v.resize(); }"
                    )
                key = "ArrowLeft" if i % 2 == 0 else "ArrowRight"  # back and forth round the base
                page.keyboard.down("Shift")  # fine: 5 s of jog stays clear of the limits
                page.keyboard.down(key)
                result = page.evaluate(MEASURE_FRAMES, args.seconds)
                page.keyboard.up(key)
                page.keyboard.up("Shift")
                wait_at_rest(server)
                results[mode].append(result)
                print(
                    f"{mode:9s} {result['fps']:5.1f} frames/s, drew {result['drawn']}, "
                    f"work p95 {result['work']['p95']:.1f} ms, resolution "
                    f"{result['resolution']:.2f}, load {os.getloadavg()[0]:.1f}"
                )
        browser.close()
    adaptive = statistics.median(r["fps"] for r in results["adaptive"])
    full = statistics.median(r["fps"] for r in results["full"])
    bare = statistics.median(r["fps"] for r in results["no region"])
    print(
        f"median frames/s while jogging: adaptive {adaptive:.1f}, full resolution {full:.1f} "
        f"(x{adaptive / full:.2f}), adaptive without the region {bare:.1f} "
        f"(x{adaptive / bare:.2f}); {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
