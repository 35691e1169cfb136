"""Latency from a jog message on the WebSocket to its joint target at the backend.

Runs the real server (uvicorn, the app, the jog loop at the config's rate on the real
clock, the simulated arm) in this process, and a client in a child process that sends
jog messages over loopback at irregular intervals (15-35 ms, so they do not lock to the
loop's phase), each with a velocity no other message has. Two times are recorded per
message, both with ``time.perf_counter``:

- *arrival*: when the server's socket handler hands the message to the loop (the frame
  has been read and validated), via a ``JogLoop.jog`` that notes the time;
- *at backend*: when ``write_targets`` receives the first joint targets computed from
  that command (the tick whose telemetry has that velocity as ``cmd_vx``).

The budget is one control period plus 2 ms for the 99th percentile of arrival → backend.
On Linux, where perf_counter is CLOCK_MONOTONIC for every process, the client's send
time gives the end-to-end figure (send → backend, through the kernel and uvicorn) too.

    python benchmarks/bench_latency.py [--samples 1000] [--no-check]

Exits 1 if the budget is not met (unless --no-check).
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Mapping
from typing import Any

from machine_info import describe, load_average

#: Extra time allowed beyond one control period, s.
SLACK_S = 0.002


def _client(url: str, samples: int, seed: int) -> None:
    """The child process: send jogs with distinct velocities, print the send times."""
    from websockets.sync.client import connect

    rng = random.Random(seed)
    sent: list[tuple[float, float]] = []
    with connect(url, open_timeout=30, max_queue=None) as ws:
        for _ in range(200):  # wait for the welcome: this client drives
            if json.loads(ws.recv(timeout=30))["type"] == "welcome":
                break
        for i in range(samples):
            # Back and forth in blocks of 20, so the arm stays near its start.
            sign = 1.0 if (i // 20) % 2 == 0 else -1.0
            vx = sign * (0.02 + i * 1e-7)
            text = json.dumps({"type": "jog", "vx": vx, "vy": 0.0})
            t = time.perf_counter()
            ws.send(text)
            sent.append((vx, t))
            time.sleep(rng.uniform(0.015, 0.035))
        ws.send(json.dumps({"type": "stop"}))
    json.dump(sent, sys.stdout)


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    k = min(len(ordered) - 1, max(0, round(q / 100.0 * (len(ordered) - 1))))
    return ordered[k]


def _machine() -> str:
    return f"{describe()}, load average {load_average()}"


def run(samples: int, seed: int) -> dict[str, Any]:
    from armjog.backends.base import Backend
    from armjog.backends.sim import make_sim_backend
    from armjog.config import default_config
    from armjog.control.clock import RateLimiter
    from armjog.control.loop import JogLoop, Telemetry
    from armjog.server.runner import BackgroundServer

    config = default_config()
    clock = RateLimiter(config.rate_hz)

    class TimedBackend(Backend):
        """The simulated arm, noting when each write arrives."""

        def __init__(self, inner: Backend) -> None:
            super().__init__(inner.joint_names)
            self.inner = inner
            self.kind = inner.kind
            self.last_write = 0.0

        @property
        def can_read(self) -> bool:
            return self.inner.can_read

        def connect(self) -> None:
            self.inner.connect()

        def read_positions(self) -> dict[str, float] | None:
            return self.inner.read_positions()

        def write_targets(self, targets_rad: Mapping[str, float]) -> None:
            self.last_write = time.perf_counter()
            self.inner.write_targets(targets_rad)

        def stop(self) -> None:
            self.inner.stop()

        def close(self) -> None:
            self.inner.close()

    arrivals: dict[float, float] = {}
    at_backend: dict[float, float] = {}

    class TimedLoop(JogLoop):
        def jog(self, vx: Any, vy: Any, *axes: Any, **kwargs: Any) -> int:
            arrivals[vx] = time.perf_counter()
            return super().jog(vx, vy, *axes, **kwargs)

    backend = TimedBackend(make_sim_backend(config, clock.now))
    loop = TimedLoop(config, backend, clock)
    last_vx = [0.0]

    def listener(telemetry: Telemetry) -> None:  # in the loop's thread, after the write
        vx = telemetry["cmd_vx"]
        if vx != last_vx[0]:
            last_vx[0] = vx
            if vx in arrivals and vx not in at_backend:
                at_backend[vx] = backend.last_write

    loop.add_listener(listener)
    with BackgroundServer(config, loop) as server:
        # The program worker starts beside the server (a fresh interpreter importing
        # numpy and planning once): wait for it, or its start-up shares the CPUs with
        # the first seconds of the measurement.
        server.arm_server.moves.worker.start()
        url = server.base.replace("http://", "ws://", 1) + "/ws"
        child = subprocess.run(
            [
                sys.executable,
                __file__,
                "--client",
                url,
                "--samples",
                str(samples),
                "--seed",
                str(seed),
            ],
            capture_output=True,
            text=True,
            timeout=120 + samples * 0.1,
            check=False,
        )
        if child.returncode != 0:
            raise RuntimeError(f"the client failed:\n{child.stderr}")
        sent = {vx: t for vx, t in json.loads(child.stdout)}
        threading.Event().wait(0.1)  # let the last command reach the backend
        late_ticks = loop.telemetry.get("late_ticks", 0)
        ticks = loop.telemetry.get("tick", 0)

    matched = [vx for vx in sent if vx in at_backend and vx in arrivals]
    server_ms = [(at_backend[vx] - arrivals[vx]) * 1e3 for vx in matched]
    shared_clock = "CLOCK_MONOTONIC" in time.get_clock_info("perf_counter").implementation
    e2e_ms = [(at_backend[vx] - sent[vx]) * 1e3 for vx in matched] if shared_clock else []
    period_ms = 1e3 / config.rate_hz
    return {
        "samples": len(sent),
        "matched": len(matched),
        "rate_hz": config.rate_hz,
        "period_ms": period_ms,
        "budget_ms": period_ms + SLACK_S * 1e3,
        "server_ms": server_ms,
        "e2e_ms": e2e_ms,
        "late_ticks": late_ticks,
        "ticks": ticks,
        "machine": _machine(),
    }


def _summary(name: str, values: list[float]) -> str:
    if not values:
        return f"{name}: no samples"
    return (
        f"{name}: p50 {_percentile(values, 50):.2f} ms, p90 {_percentile(values, 90):.2f} ms, "
        f"p99 {_percentile(values, 99):.2f} ms, max {max(values):.2f} ms, "
        f"mean {statistics.fmean(values):.2f} ms"
    )


def _compare_switch_interval(samples: int, seed: int, lowered_ms: float) -> int:
    """The latency at the default switch interval and at ``lowered_ms``, alternating
    (default, lowered, default, lowered) so that a change of the machine's load falls on
    both alike; the figures of each, and the ratios."""
    default_s = sys.getswitchinterval()
    pooled: dict[float, list[float]] = {default_s: [], lowered_ms / 1e3: []}
    late: dict[float, int] = dict.fromkeys(pooled, 0)
    for round_ in range(2):
        for interval in pooled:
            sys.setswitchinterval(interval)
            try:
                result = run(samples, seed + round_)
            finally:
                sys.setswitchinterval(default_s)
            pooled[interval] += result["server_ms"]
            late[interval] += result["late_ticks"]
    print(f"machine: {_machine()}")
    for interval, values in pooled.items():
        name = f"switch interval {interval * 1e3:g} ms: arrival -> backend"
        print(_summary(name, values) + f"; {late[interval]} late ticks")
    (base, low) = pooled.values()
    if base and low:
        for q in (50, 99):
            ratio = _percentile(low, q) / _percentile(base, q)
            print(f"p{q} at {lowered_ms:g} ms / at {default_s * 1e3:g} ms: {ratio:.2f}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1000, help="jog messages to send")
    parser.add_argument("--seed", type=int, default=2345, help="seed of the send intervals")
    parser.add_argument("--no-check", action="store_true", help="report only; exit 0")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument(
        "--compare-switch-interval",
        metavar="MS",
        type=float,
        help="measure with Python's thread switch interval (sys.setswitchinterval, 5 ms by "
        "default) at its default and at MS, alternating, two runs of --samples each, and "
        "print the figures side by side",
    )
    parser.add_argument("--client", metavar="URL", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.client:
        _client(args.client, args.samples, args.seed)
        return 0
    if args.compare_switch_interval is not None:
        return _compare_switch_interval(args.samples, args.seed, args.compare_switch_interval)

    result = run(args.samples, args.seed)
    server_p99 = _percentile(result["server_ms"], 99) if result["server_ms"] else float("inf")
    ok = server_p99 <= result["budget_ms"] and result["matched"] >= 0.95 * result["samples"]
    if args.json:
        print(json.dumps({**result, "server_p99_ms": server_p99, "ok": ok}))
    else:
        print(f"machine: {result['machine']}")
        print(
            f"loop: {result['rate_hz']:g} Hz (period {result['period_ms']:.2f} ms), "
            f"{result['late_ticks']} late ticks of {result['ticks']}"
        )
        print(f"messages: {result['matched']} of {result['samples']} matched at the backend")
        print(_summary("arrival on the socket -> joint target at the backend", result["server_ms"]))
        if result["e2e_ms"]:
            print(
                _summary(
                    "client send -> joint target at the backend (end to end)", result["e2e_ms"]
                )
            )
        print(
            f"budget: p99 <= one period + {SLACK_S * 1e3:g} ms = {result['budget_ms']:.2f} ms: "
            + ("met" if ok else "NOT met")
        )
    return 0 if ok or args.no_check else 1


if __name__ == "__main__":
    sys.exit(main())
