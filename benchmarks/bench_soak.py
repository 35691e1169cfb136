"""Soak: ``armjog sim`` jogged for minutes; its memory and its state stream over time.

Starts the real ``armjog sim`` (uvicorn, the app, the jog loop, the simulated arm) in a
child process, on loopback, and talks to it over two WebSockets as pages do:

- a *driver* that jogs back and forth along x at 40 messages a second (the page's
  resend rate), turning every 2 s, and reads every message it is sent;
- a *watcher* (a second page, viewing) that notes when each state message arrives.

Every 10 s the server process's resident memory (``VmRSS`` in ``/proc/PID/status``,
Linux) is read. At the end it prints the RSS at the first sample after the warm-up
minute, at the last, the largest, its least-squares slope over the samples after the
warm-up, the watcher's states per second and its longest gap between two states.

    python benchmarks/bench_soak.py [--seconds 600] [--no-check]

The budget, checked unless ``--no-check``: RSS after the warm-up grows by at most
4 MiB, states arrive at 49.5 a second or more, no gap is longer than 100 ms. Exits 1
if it is not met.
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import json
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from machine_info import describe, load_average

#: RSS samples are this far apart, s.
SAMPLE_EVERY_S = 10.0

#: RSS before this is the server warming up (imports, the first plans), s.
WARM_UP_S = 60.0

#: The driver's jog messages per second and the time between its turns, s.
JOG_HZ = 40.0
TURN_EVERY_S = 2.0

#: The budget.
MAX_GROWTH_MIB = 4.0
MIN_STATES_PER_S = 49.5
MAX_GAP_S = 0.1


def rss_mib(pid: int) -> float:
    """The resident memory of process ``pid``, MiB (Linux)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError(f"no VmRSS for process {pid}")


def cpu_wait_s(pid: int) -> float:
    """How long the threads of process ``pid`` have waited for a CPU so far, s (Linux's
    schedstat: time runnable but not running; 0 where the kernel does not tell)."""
    total = 0
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            total += int((task / "schedstat").read_text().split()[1])
        except (OSError, IndexError, ValueError):
            continue
    return total / 1e9


def _slope_mib_per_min(samples: list[tuple[float, float]]) -> float:
    if len(samples) < 2:
        return 0.0
    ts = [t for t, _ in samples]
    vs = [v for _, v in samples]
    mt, mv = sum(ts) / len(ts), sum(vs) / len(vs)
    var = sum((t - mt) ** 2 for t in ts)
    return 60.0 * sum((t - mt) * (v - mv) for t, v in samples) / var if var else 0.0


def _start_sim() -> tuple[subprocess.Popen[str], str]:
    env = {k: v for k, v in os.environ.items() if k != "ARMJOG_TOKEN"}
    env["PYTHONUNBUFFERED"] = "1"
    process = subprocess.Popen(
        [sys.executable, "-m", "armjog.cli.main", "sim", "--no-browser", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )
    assert process.stdout is not None
    deadline = time.monotonic() + 60.0
    for line in process.stdout:
        m = re.search(r"open (http://\S+)", line)
        if m:
            # Keep reading its output, so a full pipe never blocks it.
            threading.Thread(target=process.stdout.read, daemon=True).start()
            return process, m.group(1)
        if time.monotonic() > deadline:
            break
    process.kill()
    raise RuntimeError("armjog sim did not print its URL")


class _Socket:
    """A page's WebSocket: a thread reads every message and notes the states' arrival."""

    def __init__(self, url: str) -> None:
        from websockets.sync.client import connect

        self._stack = contextlib.ExitStack()
        self.ws = self._stack.enter_context(connect(url, open_timeout=30, max_queue=None))
        self.states: list[float] = []
        self.role = ""
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        try:
            while True:
                message = json.loads(self.ws.recv())
                if message["type"] == "state":
                    self.states.append(time.monotonic())
                elif message["type"] == "welcome":
                    self.role = message["role"]
        except Exception:  # closed
            return

    def close(self) -> None:
        self._stack.close()
        self._thread.join(10.0)


def run(seconds: float) -> dict[str, Any]:
    process, url = _start_sim()
    ws_url = url.replace("http://", "ws://", 1).rstrip("/") + "/ws"
    rss: list[tuple[float, float]] = []
    load_start = load_average()
    try:
        driver = _Socket(ws_url)
        deadline = time.monotonic() + 30.0
        while driver.role != "driver":
            if time.monotonic() > deadline:
                raise RuntimeError("the driver's socket got no welcome as the driver")
            time.sleep(0.01)
        watcher = _Socket(ws_url)
        waited0 = cpu_wait_s(process.pid)
        start = time.monotonic()
        next_sample = start
        next_jog = start
        while (now := time.monotonic()) < start + seconds:
            if now >= next_sample:
                rss.append((now - start, rss_mib(process.pid)))
                next_sample += SAMPLE_EVERY_S
            sign = 1.0 if int((now - start) / TURN_EVERY_S) % 2 == 0 else -1.0
            driver.ws.send(json.dumps({"type": "jog", "vx": 0.03 * sign, "vy": 0.0}))
            next_jog += 1.0 / JOG_HZ
            time.sleep(max(0.0, next_jog - time.monotonic()))
        end = time.monotonic()
        rss.append((end - start, rss_mib(process.pid)))
        waited = cpu_wait_s(process.pid) - waited0
        driver.ws.send(json.dumps({"type": "stop"}))
        arrivals = [t for t in watcher.states if start <= t <= end]
        watcher.close()
        driver.close()
    finally:
        process.terminate()
        try:
            process.wait(20.0)
        except subprocess.TimeoutExpired:
            process.kill()
    edges = [start, *arrivals, end]
    gaps = sorted(b - a for a, b in itertools.pairwise(edges))
    warm = [(t, v) for t, v in rss if t >= min(WARM_UP_S, seconds / 2)]
    return {
        "seconds": end - start,
        "states": len(arrivals),
        "states_per_s": len(arrivals) / (end - start),
        "longest_gap_ms": gaps[-1] * 1e3,
        "gaps_over_45_ms": sum(g > 0.045 for g in gaps),
        "gaps_over_100_ms": sum(g > 0.1 for g in gaps),
        "server_cpu_wait_s": waited,
        "rss_mib": rss,
        "rss_after_warm_up_mib": warm[0][1],
        "rss_last_mib": rss[-1][1],
        "rss_max_mib": max(v for _, v in rss),
        "growth_after_warm_up_mib": warm[-1][1] - warm[0][1],
        "slope_mib_per_min": _slope_mib_per_min(warm),
        "machine": describe(),
        "load_start": load_start,
        "load_end": load_average(),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=600.0, help="how long to jog")
    parser.add_argument("--no-check", action="store_true", help="report only; exit 0")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args(argv)
    result = run(args.seconds)
    ok = (
        result["growth_after_warm_up_mib"] <= MAX_GROWTH_MIB
        and result["states_per_s"] >= MIN_STATES_PER_S
        and result["longest_gap_ms"] <= MAX_GAP_S * 1e3
    )
    if args.json:
        print(json.dumps({**result, "ok": ok}))
    else:
        print(f"machine: {result['machine']}")
        print(f"load average at the start {result['load_start']}, at the end {result['load_end']}")
        print(
            f"jogged {result['seconds']:.0f} s at {JOG_HZ:g} messages/s; the watcher got "
            f"{result['states']} states, {result['states_per_s']:.2f}/s; longest gap "
            f"{result['longest_gap_ms']:.1f} ms, {result['gaps_over_45_ms']} over 45 ms, "
            f"{result['gaps_over_100_ms']} over 100 ms; the server's threads waited "
            f"{result['server_cpu_wait_s']:.1f} s for a CPU in all"
        )
        print(
            f"server RSS: {result['rss_after_warm_up_mib']:.1f} MiB after the warm-up, "
            f"{result['rss_last_mib']:.1f} MiB at the end, {result['rss_max_mib']:.1f} MiB "
            f"at most; growth {result['growth_after_warm_up_mib']:+.2f} MiB, slope "
            f"{result['slope_mib_per_min']:+.3f} MiB/min"
        )
        print(
            "RSS samples (s, MiB): " + ", ".join(f"{t:.0f}: {v:.1f}" for t, v in result["rss_mib"])
        )
        print(
            f"budget: growth <= {MAX_GROWTH_MIB:g} MiB, >= {MIN_STATES_PER_S:g} states/s, no gap "
            f"over {MAX_GAP_S * 1e3:g} ms: " + ("met" if ok else "NOT met")
        )
    return 0 if ok or args.no_check else 1


if __name__ == "__main__":
    sys.exit(main())
