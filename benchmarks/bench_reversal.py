r"""Reversal: does the tip ever move back against a constant jog command?

Random constant-command segments near the limits, for several arms: each stream starts
at a random allowed pose near the stretched or folded pose or a joint limit, then holds
12 random commands (direction uniform, speed up to the arm's tip speed limit, 0.5 to
1.2 s each). From ``--settle`` s (0.3) after each change of command until the next, the
tip's progress along the command s(t) = (p(t) − p(t₀))·u (u the command's unit vector)
should never decrease: the tip moves with the command, slides along a wall, or stops
at a corner, but never goes back. A segment counts as a reversal when
max over t of (max_{t' ≤ t} s(t') − s(t)) exceeds 0.1 mm; the worst such drop is
printed too. ``--speed 0.05 --no-floor`` repeats it at a slow jog away from the floor.

It also counts the ticks on which a joint's acceleration went over its limit (the
controller gives the acceleration up where a position limit cannot be kept otherwise,
and reports the tick ``relaxed``): the issue's target is fewer than 1 tick in 2,300.
Column ``worst x`` is the largest such change of a joint's rate in one tick, as a
multiple of what its acceleration allows (a jump a servo feels, where the count does
not tell 1.01× from 60×).

Deterministic (seeded); run: ``python benchmarks/bench_reversal.py``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import random
import sys
import time
from pathlib import Path

import numpy as np

from armjog.config import ArmConfig, load_config
from armjog.control.controller import JogController

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from jog_support import BOXED, DESK, RELATIVE, config_from  # noqa: E402

#: Reversals smaller than this (m) are not counted.
THRESHOLD_M = 1e-4


def arms(no_floor: bool) -> dict[str, ArmConfig]:
    """The arms measured: the test configs and two example arms."""
    out = {
        "desk": config_from(DESK),
        "relative": RELATIVE,
        "boxed": BOXED,
        "so101": load_config(ROOT / "examples" / "so101_planar_feetech.toml"),
        "dynamixel": load_config(ROOT / "examples" / "dynamixel_arm.toml"),
    }
    if no_floor:
        out = {name: dataclasses.replace(cfg, floor=None) for name, cfg in out.items()}
    return out


def start_pose(cfg: ArmConfig, rng: random.Random) -> tuple[float, float]:
    """A random allowed pose near the stretched or folded pose or a joint limit."""
    ja, jb = cfg.joints["alpha"], cfg.joints["beta"]
    ctl = JogController(cfg, cfg.start["alpha"], cfg.start["beta"])
    for _ in range(10000):
        alpha = rng.uniform(ja.min_rad, ja.max_rad)
        kind = rng.randrange(3)
        if kind == 0:  # stretched: link angle near 0
            d = rng.uniform(-0.15, 0.15)
        elif kind == 1:  # folded: link angle near ±π
            d = math.pi + rng.uniform(-0.15, 0.15)
        else:  # near a limit of beta
            d = None
        if d is None:
            beta = rng.choice((jb.min_rad + 0.05, jb.max_rad - 0.05))
        else:
            beta = d if cfg.elbow == "relative" else alpha + d
            beta += 2.0 * math.pi * round((0.5 * (jb.min_rad + jb.max_rad) - beta) / (2 * math.pi))
        if not ctl.broken(np.array((alpha, beta))):
            return alpha, beta
    raise RuntimeError("no allowed start pose found")


def measure(
    cfg: ArmConfig, streams: int, segments: int, speed: float | None, settle_s: float, seed: int
) -> tuple[int, int, float, int, int, float]:
    """Returns (segments, reversals over the threshold, worst reversal m, ticks, ticks
    with an acceleration over its limit, the largest change of a joint's rate in one tick
    as a multiple of what its acceleration allows)."""
    rng = random.Random(seed)
    dt = cfg.dt
    settle = round(settle_s / dt)
    count = worst_n = 0
    worst = 0.0
    ticks = over = 0
    jump = 0.0
    accel_step = np.array([cfg.joints[j].max_accel for j in ("alpha", "beta")]) * dt
    jump_step = accel_step.copy()
    accel_step *= 1.0 + 1e-9
    for _ in range(streams):
        ctl = JogController(cfg, *start_pose(cfg, rng))
        rate = np.zeros(2)
        for _ in range(segments):
            phi = rng.uniform(0.0, 2.0 * math.pi)
            v = speed if speed is not None else rng.uniform(0.2, 1.0) * cfg.max_tip_speed
            ux, uy = math.cos(phi), math.sin(phi)
            n = round(rng.uniform(0.5, 1.2) / dt)
            best = -math.inf
            back = 0.0
            x0 = y0 = 0.0
            for i in range(n):
                t = ctl.step(v * ux, v * uy, dt)
                ticks += 1
                change = np.abs(t.rate - rate)
                if np.any(change > accel_step):
                    over += 1
                    jump = max(jump, float(np.max(change / jump_step)))
                rate = t.rate
                if i + 1 == settle:
                    x0, y0 = t.x, t.y
                if i + 1 >= settle:
                    s = (t.x - x0) * ux + (t.y - y0) * uy
                    best = max(best, s)
                    back = max(back, best - s)
            count += 1
            if back > THRESHOLD_M:
                worst_n += 1
            worst = max(worst, back)
    return count, worst_n, worst, ticks, over, jump


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--streams", type=int, default=60)
    parser.add_argument("--segments", type=int, default=12)
    parser.add_argument("--speed", type=float, default=None, help="m/s (default: random)")
    parser.add_argument("--no-floor", action="store_true", help="remove the floor")
    parser.add_argument("--settle", type=float, default=0.3, help="s after each change")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    print(
        f"{args.streams} streams x {args.segments} segments per arm, measured from "
        f"{args.settle} s after each change; speed "
        f"{'random' if args.speed is None else f'{args.speed} m/s'}"
        f"{', no floor' if args.no_floor else ''}"
    )
    print(
        f"{'arm':<10} {'segments':>8} {'> 0.1 mm':>9} {'worst mm':>9} {'us/tick':>8} "
        f"{'ticks':>8} {'accel over':>10} {'1 in':>8} {'worst x':>8}"
    )
    for i, (name, cfg) in enumerate(arms(args.no_floor).items()):
        t0 = time.process_time()
        n, bad, worst, ticks, over, jump = measure(
            cfg, args.streams, args.segments, args.speed, args.settle, args.seed + i
        )
        us = (time.process_time() - t0) / ticks * 1e6
        one_in = f"{ticks // over:>8}" if over else f"{'-':>8}"
        worst_x = f"{jump:>8.2f}" if over else f"{'-':>8}"
        print(
            f"{name:<10} {n:>8} {bad:>9} {worst * 1000:>9.2f} {us:>8.1f} "
            f"{ticks:>8} {over:>10} {one_in} {worst_x}"
        )


if __name__ == "__main__":
    main()
