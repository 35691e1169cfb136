"""A million random ticks: every limit holds on every tick, on every example arm (and
a million more on each cylindrical example).

Seeded streams of random commands (any direction, speeds up to twice the tip speed
limit, held 0.05 to 1.5 s, stops between) from random poses near the stretched and
folded poses and the joint stops. On every tick: joint angles, link angles, floor, box
and every calibrated motor range hold (within 1e-12); joint rates and the tip speed
hold; the acceleration limit holds except on a tick the controller reports as having
given it up (``Tick.relaxed``: a wall met at speed), and those ticks are counted.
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
from armjog.control.controller import JogController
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


@pytest.mark.parametrize("name", list(ARMS))
def test_a_hundred_thousand_random_ticks_keep_every_limit(name: str) -> None:
    cfg = ARMS[name]
    rng = random.Random(f"fuzz-{name}")
    motors = motor_ranges(cfg)
    ja, jb = cfg.joints["alpha"], cfg.joints["beta"]
    lo = np.array((ja.min_rad, jb.min_rad))
    hi = np.array((ja.max_rad, jb.max_rad))
    rate = np.array((ja.max_rate, jb.max_rate))
    accel = np.array((ja.max_accel, jb.max_accel))
    dt = cfg.dt
    eps = 1e-12
    ticks = relaxed = 0
    while ticks < TICKS:
        ctl = JogController(cfg, cfg.start["alpha"], cfg.start["beta"])
        ctl.reset(start_pose(cfg, ctl, rng))
        prev_rate = np.zeros(2)
        prev_tip = np.array(ctl.tip())
        for _ in range(rng.randint(5, 30)):
            if rng.random() < 0.2:
                v = (0.0, 0.0)
            else:
                phi = rng.uniform(0.0, 2.0 * math.pi)
                s = rng.uniform(0.0, 2.0) * cfg.max_tip_speed
                v = (s * math.cos(phi), s * math.sin(phi))
            for _ in range(max(1, round(rng.uniform(0.05, 1.5) / dt))):
                t = ctl.step(*v, dt)
                ticks += 1
                q = t.q
                assert np.all(q >= lo - eps) and np.all(q <= hi + eps), t
                d = q[1] if cfg.elbow == "relative" else q[1] - q[0]
                if cfg.link_angle_min is not None:
                    assert d >= cfg.link_angle_min - eps, t
                if cfg.link_angle_max is not None:
                    assert d <= cfg.link_angle_max + eps, t
                if cfg.floor is not None:
                    assert t.y >= cfg.floor - eps, t
                if cfg.box is not None:
                    b = cfg.box
                    assert b.x_min - eps <= t.x <= b.x_max + eps, t
                    assert b.y_min - eps <= t.y <= b.y_max + eps, t
                joints = {"alpha": float(q[0]), "beta": float(q[1])}
                for coef, m_lo, m_hi, motor in motors:
                    m = sum(c * joints[j] for j, c in coef.items())
                    assert m_lo - eps <= m <= m_hi + eps, (motor, m, m_lo, m_hi, t)
                assert np.all(np.abs(t.rate) <= rate * (1 + 1e-9)), t
                tip = np.array((t.x, t.y))
                speed = float(np.linalg.norm(tip - prev_tip)) / dt
                assert speed <= cfg.max_tip_speed * (1 + 1e-6), (speed, t)
                if np.any(np.abs(t.rate - prev_rate) > accel * dt * (1 + 1e-9)):
                    assert t.relaxed, ("acceleration over its limit, not reported", t)
                    relaxed += 1
                prev_rate, prev_tip = t.rate, tip
                assert math.isfinite(t.x) and math.isfinite(t.y)
    # The acceleration limit gives way on few ticks: where two limits braking at once
    # (each at half its own deceleration, a wall at half of what the joints can give
    # toward it) still ask the joints for more than they have, under commands up to
    # twice the speed limit. Measured: 33 of 143,279 ticks on the boxed test arm (1 in
    # 4,341; 108 before the walls braked within the joints' push), 42 of 144,783 on the
    # desk arm, 8 on the relative arm, 1 or 2 on each example arm.
    # The issue: fewer than 1 in 2,300.
    print(f"{name}: {ticks} ticks, acceleration given up on {relaxed}")
    assert relaxed * 2300 < ticks, (relaxed, ticks)


SPATIAL = {p.stem: load_config(p) for p in spatial_examples()}

#: Ticks per cylindrical example: a million each, in :data:`WORKERS` processes at once
#: (a tick of the cylindrical model costs about twice the planar pair's: about 500 µs
#: of CPU on the 2-vCPU machine, so a million on each of the three takes about 13 min
#: on its two cores).
SPATIAL_TICKS = 1_000_000

#: Processes the cylindrical fuzz runs in, each with a seed of its own.
WORKERS = max(1, min(2, os.cpu_count() or 1))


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
        prev_rate = np.zeros(len(names))
        prev_tip = np.array(ctl.tip())
        for _ in range(rng.randint(5, 30)):
            v = np.zeros(4 if wrist else 3)
            if rng.random() >= 0.2:
                u = np.array([rng.gauss(0.0, 1.0) for _ in range(3)])
                v[:3] = u / max(float(np.linalg.norm(u)), 1e-9)
                v[:3] *= rng.uniform(0.0, 2.0) * cfg.max_tip_speed
                if wrist and rng.random() < 0.5:
                    v[3] = rng.uniform(-2.0, 2.0) * joints[3].max_rate
            for _ in range(max(1, round(rng.uniform(0.05, 1.5) / dt))):
                t = ctl.step(*v, dt=dt)
                ticks += 1
                q = t.q
                assert np.all(q >= lo - eps) and np.all(q <= hi + eps), t
                d = float(model.pair_angle @ q)
                if cfg.link_angle_min is not None:
                    assert d >= cfg.link_angle_min - eps, t
                if cfg.link_angle_max is not None:
                    assert d <= cfg.link_angle_max + eps, t
                x, y, z = (float(c) for c in t.p[:3])
                if cfg.floor is not None:
                    assert z >= cfg.floor - eps, t
                if b is not None:
                    assert b.x_min - eps <= x <= b.x_max + eps, t
                    assert b.y_min - eps <= y <= b.y_max + eps, t
                    if b.z_min is not None and b.z_max is not None:
                        assert b.z_min - eps <= z <= b.z_max + eps, t
                if cfg.keep_out_radius is not None:
                    assert math.hypot(x, y) >= cfg.keep_out_radius - eps, t
                assert np.all(np.abs(t.rate) <= rate * (1 + 1e-9)), t
                tip = t.p[:3]
                speed = float(np.linalg.norm(tip - prev_tip)) / dt
                assert speed <= cfg.max_tip_speed * (1 + 1e-6), (speed, t)
                # (within the solve's own tolerance on a row, 1e-12 rad per tick: met
                # once, an elbow braking onto the straight pose by 8.9e-13 rad)
                if np.any(np.abs(t.rate - prev_rate) > accel * dt * (1 + 1e-9) + 1e-12 / dt):
                    assert t.relaxed, ("acceleration over its limit, not reported", t)
                    relaxed += 1
                prev_rate, prev_tip = t.rate, tip
                assert np.all(np.isfinite(t.p)), t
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
    # wrist's rate, the yaw near its axis).
    print(f"{name}: {ticks} ticks, acceleration given up on {relaxed}")
    assert relaxed <= ticks // 100, (relaxed, ticks)
