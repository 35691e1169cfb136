"""SIGTERM to ``armjog sim`` and ``armjog serve`` (the real entry point in a subprocess),
50 tries each: every one exits 0, stops the arm and prints no traceback. The signal comes
at a seeded random moment in the first half second after the page's URL is printed (the
server ready, its worker and the loop starting up); every other try sends it twice 50 ms
apart, as ``timeout`` does (to the process, then to its group). Three processes run at
once, so the tries also meet a loaded machine."""

from __future__ import annotations

import random
import signal
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from cli_support import armjog

ROOT = Path(__file__).resolve().parents[1]
TRIES = 50
#: Starting takes about 1.5 s on an idle core, over 15 s on a VM loaded 7 times over.
START_S = 120.0
COMMANDS = {
    "sim": ("sim", "--no-browser", "--port", "0"),
    "serve": (
        "serve",
        "--config",
        str(ROOT / "examples" / "desk_arm.toml"),
        "--backend",
        "sim",
        "--no-browser",
        "--port",
        "0",
    ),
}


def one_try(args: tuple[str, ...], delay_s: float, twice: bool) -> str | None:
    """None if the command stopped cleanly, else what went wrong with its output."""
    with armjog(*args) as running:
        running.wait_for(r"open https?://\S+", timeout_s=START_S)
        time.sleep(delay_s)
        running.process.send_signal(signal.SIGTERM)
        if twice:
            time.sleep(0.05)
            if running.process.poll() is None:
                running.process.send_signal(signal.SIGTERM)
        rc = running.finish(timeout_s=START_S)
    out = running.output
    if rc != 0 or "Traceback" in out or "Error" in out or "arm stopped at" not in out:
        return f"exit {rc} after SIGTERM{' twice' if twice else ''} at +{delay_s:.3f} s:\n{out}"
    return None


@pytest.mark.families
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_sigterm_exits_cleanly_every_time(command: str) -> None:
    rng = random.Random(f"sigterm-{command}")
    tries = [(rng.uniform(0.0, 0.5), i % 2 == 1) for i in range(TRIES)]
    with ThreadPoolExecutor(max_workers=3) as pool:
        results = list(pool.map(lambda t: one_try(COMMANDS[command], *t), tries))
    bad = [r for r in results if r is not None]
    assert not bad, f"{len(bad)} of {TRIES} tries went wrong; the first:\n{bad[0]}"
