"""A million random ticks: every limit holds on every tick, on every example arm (and
a million more on each cylindrical example).

Seeded streams of random commands (any direction, speeds up to twice the tip speed
limit, held 0.05 to 1.5 s, stops between) from random poses near the stretched and
folded poses and the joint stops. On every tick: joint angles, link angles, floor, box
and every calibrated motor range hold (within 1e-12); joint rates and the tip speed
hold; the acceleration limit holds except on a tick the controller reports as having
given it up (``Tick.relaxed``: a wall met at speed), and those ticks are counted.
Each stream's ticks are checked at its end, as arrays (a tick's checks one by one cost
about as much CPU as the tick), and the streams run in two processes.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import random
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from armjog.backends.calibration import read_calibration
from armjog.config import ArmConfig, load_config
from armjog.control.controller import JogController, Tick
from family_support import planar_examples, spatial_examples
from jog_support import BOXED, RELATIVE

#: The long families run once, on the main Python (.ci/run).
pytestmark = pytest.mark.families


def arms() -> dict[str, ArmConfig]:
    out = {p.stem: load_config(p) for p in planar_examples()}
    out["relative"] = RELATIVE
    out["boxed"] = BOXED
    return out


ARMS = arms()

#: Ticks per arm: over a million in all.
TICKS = 1_000_000 // len(ARMS) + 1

#: Processes the fuzz runs in: the planar arms' streams shared out, each cylindrical
#: example's from a seed of its own per process.
WORKERS = max(1, min(2, os.cpu_count() or 1))


def motor_ranges(cfg: ArmConfig) -> list[tuple[dict[str, float], float, float, str]]:
    """(coefficients by joint, lo, hi motor angle in rad, motor) for each calibrated
    motor of the pair; empty for an arm file without hardware keys."""
    kind = cfg.backend.get("kind")
    if kind in (None, "sim"):
        return []
    units = "us" if kind in ("firmata", "pca9685") else "ticks"
    cal, problems = read_calibration(cfg.joints, units, cfg.elbow)
    assert cal is not None, problems
    out = []
    for name in ("alpha", "beta"):
        jc = cal.joints[name]
        m_lo = jc.motor_angle_from_units(jc.lower)
        m_hi = jc.motor_angle_from_units(jc.upper)
        coef = {name: 1.0, **{k: float(c) for k, c in jc.coupling.items()}}
        out.append((coef, min(m_lo, m_hi), max(m_lo, m_hi), name))
    return out


def start_pose(cfg: ArmConfig, ctl: JogController, rng: random.Random) -> np.ndarray:
    """A random allowed pose near the stretched or folded pose or a joint stop."""
    ja, jb = cfg.joints["alpha"], cfg.joints["beta"]
    for _ in range(100_000):
        alpha = rng.uniform(ja.min_rad, ja.max_rad)
        kind = rng.randrange(4)
        if kind == 0:
            d = rng.uniform(-0.1, 0.1)
        elif kind == 1:
            d = math.pi + rng.uniform(-0.1, 0.1)
        elif kind == 2:
            d = rng.uniform(-math.pi, math.pi)
        else:
            d = None
        if d is None:
            beta = rng.choice(
                (jb.min_rad + rng.uniform(0, 0.05), jb.max_rad - rng.uniform(0, 0.05))
            )
        else:
            beta = d if cfg.elbow == "relative" else alpha + d
            mid = 0.5 * (jb.min_rad + jb.max_rad)
            beta += 2.0 * math.pi * round((mid - beta) / (2 * math.pi))
        q = np.array((alpha, beta))
        if not ctl.broken(q):
            return q
    raise AssertionError("no allowed start pose")


#: One random stream: the start pose, then each command with the ticks it is held.
Stream = tuple[tuple[float, ...], list[tuple[tuple[float, ...], int]]]


def planar_streams(name: str) -> list[Stream]:
    """The arm's random streams from its seed, until they hold :data:`TICKS` ticks in
    all. (They depend on the seed and the arm's limits alone, not on what the ticks do:
    drawn first, they can run in any process.)"""
    cfg = ARMS[name]
    rng = random.Random(f"fuzz-{name}")
    ctl = JogController(cfg, cfg.start["alpha"], cfg.start["beta"])  # (its broken())
    dt = cfg.dt
    streams: list[Stream] = []
    ticks = 0
    while ticks < TICKS:
        q0 = tuple(float(x) for x in start_pose(cfg, ctl, rng))
        segments = []
        for _ in range(rng.randint(5, 30)):
            if rng.random() < 0.2:
                v = (0.0, 0.0)
            else:
                phi = rng.uniform(0.0, 2.0 * math.pi)
                s = rng.uniform(0.0, 2.0) * cfg.max_tip_speed
                v = (s * math.cos(phi), s * math.sin(phi))
            n = max(1, round(rng.uniform(0.05, 1.5) / dt))
            segments.append((v, n))
            ticks += n
        streams.append((q0, segments))
    return streams


def first_false(ok: np.ndarray, what: str, ticks: list[Tick]) -> None:
    """Fail on the first tick where ``ok`` (one bool per tick) is False, naming it."""
    if not bool(np.all(ok)):
        i = int(np.argmin(ok))
        raise AssertionError(f"{what}: tick {i} of the stream: {ticks[i]!r}")


def planar_run(name: str, streams: list[Stream]) -> tuple[int, int]:
    """Run the streams on the arm, asserting every limit on every tick; (ticks, ticks
    with the acceleration given up)."""
    cfg = ARMS[name]
    motors = motor_ranges(cfg)
    ja, jb = cfg.joints["alpha"], cfg.joints["beta"]
    lo = np.array((ja.min_rad, jb.min_rad))
    hi = np.array((ja.max_rad, jb.max_rad))
    rate = np.array((ja.max_rate, jb.max_rate))
    accel = np.array((ja.max_accel, jb.max_accel))
    column = {"alpha": 0, "beta": 1}
    dt = cfg.dt
    eps = 1e-12
    ticks = relaxed = 0
    for q0, segments in streams:
        ctl = JogController(cfg, cfg.start["alpha"], cfg.start["beta"])
        ctl.reset(np.array(q0))
        tip0 = np.array(ctl.tip())
        ts = [ctl.step(*v, dt) for v, n in segments for _ in range(n)]
        ticks += len(ts)
        # Every tick's limits, checked on the stream's arrays at once.
        q = np.array([t.q for t in ts])
        r = np.array([t.rate for t in ts])
        tip = np.array([(t.x, t.y) for t in ts])
        first_false(np.all(q >= lo - eps, axis=1) & np.all(q <= hi + eps, axis=1), "joint", ts)
        d = q[:, 1] if cfg.elbow == "relative" else q[:, 1] - q[:, 0]
        if cfg.link_angle_min is not None:
            first_false(d >= cfg.link_angle_min - eps, "link angle min", ts)
        if cfg.link_angle_max is not None:
            first_false(d <= cfg.link_angle_max + eps, "link angle max", ts)
        x, y = tip[:, 0], tip[:, 1]
        if cfg.floor is not None:
            first_false(y >= cfg.floor - eps, "floor", ts)
        if cfg.box is not None:
            b = cfg.box
            first_false((b.x_min - eps <= x) & (x <= b.x_max + eps), "box x", ts)
            first_false((b.y_min - eps <= y) & (y <= b.y_max + eps), "box y", ts)
        for coef, m_lo, m_hi, motor in motors:
            m = sum(c * q[:, column[j]] for j, c in coef.items())
            first_false((m_lo - eps <= m) & (m <= m_hi + eps), f"motor {motor}", ts)
        first_false(np.all(np.abs(r) <= rate * (1 + 1e-9), axis=1), "joint rate", ts)
        speed = np.linalg.norm(np.diff(tip, axis=0, prepend=tip0[None]), axis=1) / dt
        first_false(speed <= cfg.max_tip_speed * (1 + 1e-6), "tip speed", ts)
        over = np.any(np.abs(np.diff(r, axis=0, prepend=0.0)) > accel * dt * (1 + 1e-9), axis=1)
        given_up = np.array([t.relaxed for t in ts])
        first_false(~over | given_up, "acceleration over its limit, not reported", ts)
        relaxed += int(np.count_nonzero(over))
        first_false(np.isfinite(x) & np.isfinite(y), "finite", ts)
    return ticks, relaxed


@pytest.mark.parametrize("name", list(ARMS))
def test_a_hundred_thousand_random_ticks_keep_every_limit(name: str) -> None:
    streams = planar_streams(name)
    shares = [streams[i::WORKERS] for i in range(WORKERS)]
    with ProcessPoolExecutor(WORKERS, mp_context=multiprocessing.get_context("fork")) as pool:
        parts = list(pool.map(planar_run, [name] * WORKERS, shares))
    ticks = sum(t for t, _ in parts)
    relaxed = sum(r for _, r in parts)
    assert ticks >= TICKS
    # The acceleration limit gives way on few ticks: where two limits braking at once
    # (each at half its own deceleration, a wall at half of what the joints can give
    # toward it) still ask the joints for more than they have, and the jog rule's giving
    # way (at most 0.6 mm/s back) is not enough, under commands up to twice the speed
    # limit. Measured: 12 of 144,783 ticks on the desk arm (1 in 12,065; 22 before the
    # reach braked at half the pair's deceleration and the reference's motion off the
    # command was braked after a limited tick), 23 of 143,279 on the boxed test arm
    # (21 before), 5 on the relative arm (4), 2 to 4 on each example arm.
    # The issue: fewer than 1 in 2,300.
    print(f"{name}: {ticks} ticks, acceleration given up on {relaxed}")
    assert relaxed * 2300 < ticks, (relaxed, ticks)


SPATIAL = {p.stem: load_config(p) for p in spatial_examples()}

#: Ticks per cylindrical example: a million each, in :data:`WORKERS` processes at once
#: (a tick of the cylindrical model costs about twice the planar pair's: about 500 µs
#: of CPU on the 2-vCPU machine, so a million on each of the three takes about 13 min
#: on its two cores).
SPATIAL_TICKS = 1_000_000


def spatial_start(cfg: ArmConfig, ctl: JogController, rng: random.Random) -> np.ndarray:
    """A random allowed pose: the pair near its stretched or folded pose or a joint
    stop, the yaw and the wrist anywhere in their ranges."""
    names = ctl.model.joint_names
    joints = [cfg.joints[n] for n in names]
    lo = np.array([j.min_rad for j in joints])
    hi = np.array([j.max_rad for j in joints])
    c = ctl.model.pair_angle
    for _ in range(100_000):
        q = np.array([rng.uniform(a, b) for a, b in zip(lo, hi, strict=True)])
        kind = rng.randrange(4)
        if kind < 2:  # the link angle d = c·q near 0 or π: move beta (index 2) to it
            want = (0.0 if kind == 0 else math.pi) + rng.uniform(-0.1, 0.1)
            q[2] += want - float(c @ q)
            mid = 0.5 * (lo[2] + hi[2])
            q[2] += 2.0 * math.pi * round((mid - q[2]) / (2 * math.pi))
        elif kind == 2:
            i = rng.randrange(len(q))
            q[i] = rng.choice((lo[i] + rng.uniform(0, 0.05), hi[i] - rng.uniform(0, 0.05)))
        if np.all(q >= lo) and np.all(q <= hi) and not ctl.broken(q):
            return q
    raise AssertionError("no allowed start pose")


def spatial_fuzz(name: str, part: int, n_ticks: int) -> tuple[int, int]:
    """``n_ticks`` random ticks on cylindrical example ``name`` from seed ``part``,
    asserting every limit on every tick; (ticks, ticks with the acceleration given up)."""
    cfg = SPATIAL[name]
    rng = random.Random(f"fuzz-spatial-{name}-{part}")
    model = cfg.spatial_model
    assert model is not None
    names = model.joint_names
    joints = [cfg.joints[n] for n in names]
    lo = np.array([j.min_rad for j in joints])
    hi = np.array([j.max_rad for j in joints])
    rate = np.array([j.max_rate for j in joints])
    accel = np.array([j.max_accel for j in joints])
    wrist = model.has_wrist
    dt = cfg.dt
    eps = 1e-12
    b = cfg.box
    ticks = relaxed = 0
    while ticks < n_ticks:
        ctl = JogController(cfg, [cfg.start[n] for n in names])
        ctl.reset(spatial_start(cfg, ctl, rng))
        tip0 = np.array(ctl.tip())
        ts: list[Tick] = []
        for _ in range(rng.randint(5, 30)):
            v = np.zeros(4 if wrist else 3)
            if rng.random() >= 0.2:
                u = np.array([rng.gauss(0.0, 1.0) for _ in range(3)])
                v[:3] = u / max(float(np.linalg.norm(u)), 1e-9)
                v[:3] *= rng.uniform(0.0, 2.0) * cfg.max_tip_speed
                if wrist and rng.random() < 0.5:
                    v[3] = rng.uniform(-2.0, 2.0) * joints[3].max_rate
            for _ in range(max(1, round(rng.uniform(0.05, 1.5) / dt))):
                ts.append(ctl.step(*v, dt=dt))
        ticks += len(ts)
        # Every tick's limits, checked on the stream's arrays at once.
        q = np.array([t.q for t in ts])
        r = np.array([t.rate for t in ts])
        p = np.array([t.p for t in ts])
        first_false(np.all(q >= lo - eps, axis=1) & np.all(q <= hi + eps, axis=1), "joint", ts)
        d = q @ model.pair_angle
        if cfg.link_angle_min is not None:
            first_false(d >= cfg.link_angle_min - eps, "link angle min", ts)
        if cfg.link_angle_max is not None:
            first_false(d <= cfg.link_angle_max + eps, "link angle max", ts)
        x, y, z = p[:, 0], p[:, 1], p[:, 2]
        if cfg.floor is not None:
            first_false(z >= cfg.floor - eps, "floor", ts)
        if b is not None:
            first_false((b.x_min - eps <= x) & (x <= b.x_max + eps), "box x", ts)
            first_false((b.y_min - eps <= y) & (y <= b.y_max + eps), "box y", ts)
            if b.z_min is not None and b.z_max is not None:
                first_false((b.z_min - eps <= z) & (z <= b.z_max + eps), "box z", ts)
        if cfg.keep_out_radius is not None:
            first_false(np.hypot(x, y) >= cfg.keep_out_radius - eps, "keep-out", ts)
        first_false(np.all(np.abs(r) <= rate * (1 + 1e-9), axis=1), "joint rate", ts)
        tip = p[:, :3]
        speed = np.linalg.norm(np.diff(tip, axis=0, prepend=tip0[None]), axis=1) / dt
        first_false(speed <= cfg.max_tip_speed * (1 + 1e-6), "tip speed", ts)
        # (within the solve's own tolerance on a row, 1e-12 rad per tick: met once, an
        # elbow braking onto the straight pose by 8.9e-13 rad)
        step = np.abs(np.diff(r, axis=0, prepend=0.0))
        over = np.any(step > accel * dt * (1 + 1e-9) + 1e-12 / dt, axis=1)
        given_up = np.array([t.relaxed for t in ts])
        first_false(~over | given_up, "acceleration over its limit, not reported", ts)
        relaxed += int(np.count_nonzero(over))
        first_false(np.all(np.isfinite(p), axis=1), "finite", ts)
    return ticks, relaxed


@pytest.mark.parametrize("name", list(SPATIAL))
def test_random_ticks_keep_every_limit_on_a_cylindrical_arm(name: str) -> None:
    share = SPATIAL_TICKS // WORKERS + 1
    with ProcessPoolExecutor(WORKERS, mp_context=multiprocessing.get_context("fork")) as pool:
        parts = list(pool.map(spatial_fuzz, [name] * WORKERS, range(WORKERS), [share] * WORKERS))
    ticks = sum(t for t, _ in parts)
    relaxed = sum(r for _, r in parts)
    assert ticks >= SPATIAL_TICKS
    # More often than on the planar arms (commands up to twice the speed limit and the
    # wrist's rate, the yaw near its axis). Measured: 1,565 of 1,001,227 ticks on the
    # PincherX 100 (1 in 639; 2,138 on the code before the reach braked at half the
    # pair's deceleration), 1,293 of 1,001,139 on the SO-101, 10 of 1,001,498 on the
    # MeArm (11).
    print(f"{name}: {ticks} ticks, acceleration given up on {relaxed}")
    assert relaxed <= ticks // 100, (relaxed, ticks)
