"""Jog loop speed: CPU time per controller tick, and tick lateness on the real clock.

Targets: at most 60 µs of CPU per controller tick (median) with a limit active, printed
beside the tick where nothing binds (the closed form alone), measured in the same run;
and at 500 Hz on the real clock a p99 lateness of at most 1 ms
on an otherwise idle machine. Run: ``python benchmarks/bench_loop.py``.

``--against SRC`` measures the controller tick of another version of the package too (a
source directory holding ``armjog``, run in child processes), in rounds alternating with
this one (``--rounds``, 4 unless given), and prints both with their ratios.

``--realtime PRIORITY`` also measures the lateness with the ticking thread under
SCHED_FIFO (what ``control.realtime_priority`` does; Linux, needs the permission), in
rounds interleaved with normal-priority ones, and prints both side by side.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from armjog.backends.sim import make_sim_backend
from armjog.config import default_config
from armjog.control.clock import RateLimiter, SimClock, set_realtime_priority
from armjog.control.controller import JogController
from armjog.control.loop import JogLoop


def command(i: int) -> tuple[float, float]:
    """A busy, deterministic command stream that visits limits and the floor."""
    return 0.2 * math.cos(i / 300.0), 0.15 * math.sin(i / 170.0) - 0.05


def controller_tick_us(n: int) -> tuple[float, float, float, float]:
    """Median CPU time of a controller tick with a position limit active (the solve)
    and of one where nothing binds (the closed form alone), the mean over all ticks,
    and the whole loop's tick, µs."""
    cfg = default_config()
    ctl = JogController(cfg, cfg.start["alpha"], cfg.start["beta"])
    cmds = [command(i) for i in range(n)]
    limited, free = [], []
    clock_ns = time.thread_time_ns
    t0 = time.process_time()
    for vx, vy in cmds:
        a = clock_ns()
        t = ctl.step(vx, vy, cfg.dt)
        b = clock_ns()
        (limited if t.status == "at_limit" else free).append(b - a)
    mean = (time.process_time() - t0) / n * 1e6
    # The whole loop tick: mailbox, controller, simulated servos, telemetry dict.
    clock = SimClock(cfg.rate_hz)
    loop = JogLoop(cfg, make_sim_backend(cfg, clock.now), clock)
    loop.connect()
    t0 = time.process_time()
    for i, (vx, vy) in enumerate(cmds):
        if i % 4 == 0:
            loop.jog(vx, vy)
        clock.sleep()
        loop.tick()
    whole = (time.process_time() - t0) / n * 1e6
    limited_us = statistics.median(limited) / 1e3 if limited else math.nan
    free_us = statistics.median(free) / 1e3 if free else math.nan
    return limited_us, free_us, mean, whole


def real_clock_lateness(rate_hz: float, seconds: float) -> tuple[np.ndarray, int, float]:
    cfg = default_config()
    clock = RateLimiter(rate_hz)
    loop = JogLoop(cfg, make_sim_backend(cfg, clock.now), clock)
    loop.connect()
    late = []
    n = int(seconds * rate_hz)
    cpu0 = time.process_time()
    for i in range(n):
        if i % 10 == 0:
            loop.jog(*command(i))
        clock.sleep()
        late.append(clock.lateness)
        loop.tick()
    cpu = (time.process_time() - cpu0) / seconds
    return np.asarray(late), clock.late_ticks, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=20000)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument(
        "--realtime",
        type=int,
        metavar="PRIORITY",
        help="also measure under SCHED_FIFO at this priority (1..99), side by side",
    )
    parser.add_argument(
        "--against",
        type=Path,
        metavar="SRC",
        help="also measure the controller tick of the package under SRC, alternately",
    )
    parser.add_argument(
        "--rounds",
        type=int,
        default=4,
        help="alternating rounds of each version with --against (more: steadier medians "
        "on a shared machine)",
    )
    parser.add_argument("--controller-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.controller_only:  # a child of --against: one round, as JSON
        print(json.dumps(controller_tick_us(args.ticks)))
        return
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} CPUs, python {platform.python_version()}"
    )
    if args.against is not None:
        side_by_side(args.against, args.ticks, args.rounds)
        return
    runs = [controller_tick_us(args.ticks) for _ in range(3)]
    limited_us = statistics.median(r[0] for r in runs)
    free_us = statistics.median(r[1] for r in runs)
    mean_us = statistics.median(r[2] for r in runs)
    loop_us = statistics.median(r[3] for r in runs)
    print(
        f"controller tick CPU time, median: {limited_us:6.1f} us with a limit active "
        f"(target <= 60 us: ratio {limited_us / 60:.2f}), {free_us:6.1f} us where nothing "
        f"binds (the closed form alone): ratio {limited_us / free_us:.2f}; mean {mean_us:.1f} us"
    )
    print(
        f"whole loop tick CPU time: {loop_us:6.1f} us  (at 1 kHz: {loop_us / 10:.1f} % of a core)"
    )
    print(f"load average at start: {os.getloadavg()[0]:.2f}")
    if args.realtime is None:
        late, late_ticks, cpu = real_clock_lateness(500.0, args.seconds)
        report("500 Hz real clock", late, late_ticks, cpu)
        return
    why = set_realtime_priority(args.realtime)
    if why is not None:
        raise SystemExit(f"--realtime {args.realtime}: {why}")
    normal_policy()
    # Interleaved rounds, so both see the same load on a shared machine.
    rounds = 4
    runs: dict[str, list[tuple[np.ndarray, int, float]]] = {"normal": [], "SCHED_FIFO": []}
    for _ in range(rounds):
        for name in runs:
            if name == "SCHED_FIFO":
                set_realtime_priority(args.realtime)
            runs[name].append(real_clock_lateness(500.0, args.seconds / (2 * rounds)))
            normal_policy()
    p99 = {}
    for name, parts in runs.items():
        late = np.concatenate([p[0] for p in parts])
        cpu = statistics.mean(p[2] for p in parts)
        p99[name] = report(f"500 Hz, {name:10s}", late, sum(p[1] for p in parts), cpu)
    print(f"p99 lateness, SCHED_FIFO / normal: {p99['SCHED_FIFO'] / p99['normal']:.3f}")
    print(f"load average at end: {os.getloadavg()[0]:.2f}")


def side_by_side(src: Path, ticks: int, rounds: int = 4) -> None:
    """The controller tick of this package and of the one under ``src``, each round run
    in a fresh child process, alternately; medians of the rounds and their ratios."""
    here = str(Path(__file__).resolve().parents[1] / "src")
    trees = {"this": here, "other": str(src.resolve())}
    runs: dict[str, list[list[float]]] = {name: [] for name in trees}
    load = [os.getloadavg()[0]]
    for _ in range(rounds):
        for name, tree in trees.items():
            env = {**os.environ, "PYTHONPATH": tree}
            cmd = [sys.executable, __file__, "--controller-only", "--ticks", str(ticks)]
            out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True)
            runs[name].append(json.loads(out.stdout))
    load.append(os.getloadavg()[0])
    labels = ("with a limit", "where nothing binds", "mean", "whole loop tick")
    med = {
        name: [statistics.median(r[i] for r in rs) for i in range(4)] for name, rs in runs.items()
    }
    for i, label in enumerate(labels):
        a, b = med["this"][i], med["other"][i]
        print(f"{label:20s} this {a:6.1f} us, other {b:6.1f} us: ratio this/other {a / b:.3f}")
    print(
        f"(medians of {rounds} alternating rounds of {ticks} ticks; "
        f"load {load[0]:.2f} -> {load[1]:.2f})"
    )


def normal_policy() -> None:
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def report(label: str, late: np.ndarray, late_ticks: int, cpu: float) -> float:
    """Print the lateness figures of one run; return its p99 (ms)."""
    p50, p99, worst = np.percentile(late, 50) * 1e3, np.percentile(late, 99) * 1e3, late.max() * 1e3
    print(
        f"{label}, {len(late)} ticks: lateness p50 {p50:.3f} ms, p99 {p99:.3f} ms, "
        f"max {worst:.3f} ms (target p99 <= 1 ms: ratio {p99 / 1.0:.2f}); "
        f"late ticks {late_ticks}; CPU {cpu * 100:.0f} % of a core"
    )
    return float(p99)


if __name__ == "__main__":
    main()
