"""The jog promises on cylindrical arms over seeded random families of histories,
through the real ``armjog drive --clock sim`` on every cylindrical example arm file.

Each test draws its histories from a seeded generator, plans where a decisive command
points from an in-process run of the same loop (the same code on the same simulated
clock), runs the whole script through ``armjog drive`` and asserts on the telemetry it
writes. Every run's every tick is checked as well: time stamps strictly increase, and
no joint, floor, box or keep-out limit is broken and no yaw rate exceeds its limit.
"""

from __future__ import annotations

import itertools
import math
import random
from pathlib import Path

import numpy as np
import pytest

from armjog.backends.sim import make_sim_backend
from armjog.config import ArmConfig, load_config
from armjog.control.clock import SimClock
from armjog.control.loop import JogLoop
from armjog.control.settings import jog_settings
from family_support import Segment, drive, landing_after_stop, spatial_examples, window

#: The long families run once, on the main Python (.ci/run).
pytestmark = pytest.mark.families

ARMS = spatial_examples()
IDS = [p.stem for p in ARMS]

#: Histories per arm.
HISTORIES = 6

#: Zero-sum histories per arm.
ZERO_SUM_HISTORIES = 12

EPS = 1e-12


def xyz(tick: dict) -> np.ndarray:
    return np.array((tick["x"], tick["y"], tick["z"]))


class Planner:
    """Runs a script in-process, segment by segment, to see where the tip is."""

    def __init__(self, arm_file: Path) -> None:
        self.file = arm_file
        self.cfg = load_config(arm_file)
        self.clock = SimClock(self.cfg.rate_hz)
        self.loop = JogLoop(self.cfg, make_sim_backend(self.cfg, self.clock.now), self.clock)
        self.loop.connect()
        self.t = 0.0
        self.segments: list[Segment] = []

    @property
    def wrist(self) -> bool:
        return "pitch" in self.loop.settings.model.task_names

    def add(self, seg: Segment) -> np.ndarray:
        """Apply the segment for its time; the tool point at its end, m."""
        if seg.stop:
            self.loop.stop(at=self.t)
        else:
            self.loop.jog(seg.vx, seg.vy, seg.vz, seg.pitch_dps, hold=True, at=self.t)
        self.t = round(self.t + seg.seconds, 6)
        while self.clock.now() < self.t - 1e-12:
            self.clock.sleep()
            self.loop.tick()
        self.segments.append(seg)
        return np.array(self.loop.controller.tip())  # type: ignore[union-attr]

    def run(self, tmp: Path, name: str = "run") -> tuple[list[dict], list]:
        ticks, spans = drive(self.file, self.segments, tmp, name)
        check_every_tick(self.cfg, ticks)
        return ticks, spans


def check_every_tick(cfg: ArmConfig, ticks: list[dict]) -> None:
    """Times strictly increase; every joint within its range; the tool point above the
    floor, inside the box and outside the keep-out radius; the yaw within its rate."""
    model = jog_settings(cfg).model
    yaw = model.joint_names[0]
    times = [k["t"] for k in ticks]
    assert all(b > a for a, b in itertools.pairwise(times)), "a time stamp repeats"
    for k in ticks:
        for name, angle in k["joints"].items():
            j = cfg.joints[name]
            assert j.min_rad - EPS <= angle <= j.max_rad + EPS, (name, k)
        if cfg.floor is not None:
            assert k["z"] >= cfg.floor - EPS, k
        b = cfg.box
        if b is not None:
            assert b.x_min - EPS <= k["x"] <= b.x_max + EPS, k
            assert b.y_min - EPS <= k["y"] <= b.y_max + EPS, k
            if b.z_min is not None and b.z_max is not None:
                assert b.z_min - EPS <= k["z"] <= b.z_max + EPS, k
        if cfg.keep_out_radius is not None:
            assert math.hypot(k["x"], k["y"]) >= cfg.keep_out_radius - EPS, k
    top = cfg.joints[yaw].max_rate * cfg.dt * (1 + 1e-9)
    for a, b in itertools.pairwise(ticks):
        assert abs(b["joints"][yaw] - a["joints"][yaw]) <= top, (a, b)


def direction(rng: random.Random) -> np.ndarray:
    """A random unit vector in 3D."""
    while True:
        u = np.array([rng.gauss(0.0, 1.0) for _ in range(3)])
        n = float(np.linalg.norm(u))
        if n > 1e-3:
            return u / n


def line(cfg: ArmConfig, u: np.ndarray, share: float, seconds: float, tag: str = "") -> Segment:
    v = share * cfg.max_tip_speed * u
    return Segment(float(v[0]), float(v[1]), seconds, tag=tag, vz=float(v[2]))


@pytest.mark.parametrize("arm_file", ARMS, ids=IDS)
def test_a_constant_command_moves_on_a_straight_line_and_holds_the_pitch(
    arm_file: Path, tmp_path: Path
) -> None:
    """From rest anywhere a history leaves the arm, a constant (vx, vy, vz) moves the
    tool point along a straight line (within 1e-3 of the reach) and the tool's pitch
    stays within 0.1° of where it started, until a limit binds."""
    rng = random.Random(f"line-{arm_file.stem}")
    p = Planner(arm_file)
    p.add(Segment(0.0, 0.0, 0.1, stop=True))
    for _ in range(4 * HISTORIES):
        p.add(line(p.cfg, direction(rng), rng.uniform(0.2, 0.7), rng.uniform(0.5, 1.5), "line"))
        p.add(Segment(0.0, 0.0, 0.6, stop=True))
    ticks, spans = p.run(tmp_path)
    reach = p.loop.settings.model.reach
    judged = total = 0
    for t0, t1, seg in spans:
        if seg.tag != "line":
            continue
        start = [k for k in ticks if k["t"] <= t0 + 1e-9][-1]
        assert start["status"] == "stopped", start  # from rest
        u = np.array((seg.vx, seg.vy, seg.vz))
        u /= np.linalg.norm(u)
        w = window(ticks, t0, t1)
        # until a limit binds: a wall, or a joint's rate or acceleration (the solve
        # then takes the step nearest the line, and the exact integral is given up)
        free = list(itertools.takewhile(lambda k: not k["limits"], w))
        total += len(w)
        judged += len(free)
        for k in free:
            d = xyz(k) - xyz(start)
            off = float(np.linalg.norm(d - float(d @ u) * u))
            assert off <= 1e-3 * reach, (t0, off, k)
            assert float(d @ u) >= -EPS, (t0, "back", k)
            if p.wrist:
                assert abs(k["pitch"] - start["pitch"]) <= math.radians(0.1), (t0, k)
    assert judged >= total // 4, (judged, total)  # many lines run free of any limit


@pytest.mark.parametrize("arm_file", ARMS, ids=IDS)
def test_a_command_stream_that_sums_to_zero_comes_back(arm_file: Path, tmp_path: Path) -> None:
    """Random commands (pitch rates too, on a wrist arm) in whole ticks, one straight
    after the other (each change a direct turn, with no stop between), then the same in
    reverse order and sign: the tool point comes back within 1e-6 of the reach, the
    pitch within 1e-6 rad — wherever no limit bound on the way. The jog rule (no going
    back) is not such a limit: the reference turning round into a new command is not
    going back, and the rule must never give up the exact integral. Only where STOP
    leaves the start nearer ahead than the braking distance (during a turn) does the
    tool point (the pitch) stop on its line of motion instead, onward."""
    rng = random.Random(f"zero-{arm_file.stem}")
    p = Planner(arm_file)
    reach = p.loop.settings.model.reach
    dt = p.cfg.dt
    p.add(Segment(0.0, 0.0, 0.1, stop=True, tag="back"))
    for _ in range(ZERO_SUM_HISTORIES):
        segs = []
        for _ in range(rng.randint(3, 6)):
            seg = line(p.cfg, direction(rng), rng.uniform(0.05, 0.3), rng.randint(10, 40) * dt)
            if p.wrist:
                seg = Segment(seg.vx, seg.vy, seg.seconds, vz=seg.vz, pitch_dps=rng.uniform(-8, 8))
            segs.append(seg)
        back = [
            Segment(-s.vx, -s.vy, s.seconds, vz=-s.vz, pitch_dps=-s.pitch_dps)
            for s in reversed(segs)
        ]
        for seg in segs + back:
            p.add(seg)
        p.add(Segment(0.0, 0.0, 0.7, stop=True, tag="back"))
    ticks, spans = p.run(tmp_path)
    stops = [(t0, t1) for t0, t1, seg in spans if seg.tag == "back"]
    s = p.loop.settings
    judged = 0
    for (_, a), (stop, b) in itertools.pairwise(stops):
        w = window(ticks, a, b)
        if any(key != "no_going_back" for k in w for key in k["limits"]):
            continue  # a limit bound (a joint's acceleration): the exact integral is given up
        judged += 1
        first, last = w[0], w[-1]
        before = [k for k in ticks if k["t"] <= a + 1e-9][-1]
        assert before["status"] == "stopped" and last["status"] == "stopped", (before, last)
        # STOP during a turn may leave the start nearer ahead than the braking distance:
        # the tool point (the pitch) cannot land there without going back, and stops on
        # its line instead.
        k0, k1 = [k for k in ticks if k["t"] <= stop + 1e-9][-2:]
        aside = landing_after_stop(xyz(before), xyz(k1), xyz(k0), s.tip_accel, dt)
        end = xyz(before) if aside is None else aside
        assert float(np.linalg.norm(xyz(last) - end)) <= 1e-6 * reach, (first, last, aside)
        if p.wrist:
            assert s.pitch_accel is not None
            pitch = [np.array([k["pitch"]]) for k in (before, k1, k0)]
            aside = landing_after_stop(*pitch, s.pitch_accel, dt)
            end = pitch[0] if aside is None else aside
            assert abs(last["pitch"] - float(end[0])) <= 1e-6, (before, last, aside)
    # Enough histories run free of every limit to judge: a quarter. (A joint's
    # acceleration binds on direct turns near the folded pose: over five seeds 4 to 7
    # of 12 ran free on the PincherX, 3 to 11 on the SO-101, all 12 on the MeArm.)
    assert judged >= ZERO_SUM_HISTORIES // 4, judged


def _no_keep_out(arm_file: Path, tmp: Path) -> Path:
    """A copy of the arm file without its keep-out radius."""
    text = arm_file.read_text()
    out = "\n".join(x for x in text.splitlines() if not x.startswith("keep_out_radius_m"))
    path = tmp / f"{arm_file.stem}_no_keep_out.toml"
    path.write_text(out + "\n")
    assert load_config(path).keep_out_radius is None
    return path


def _to_the_axis(p: Planner, rng: random.Random) -> tuple[Segment, np.ndarray]:
    """Turn and lift the arm at random, stop, then head straight at the yaw axis."""
    cfg = p.cfg
    turn = rng.uniform(-1.0, 1.0)
    here = p.add(Segment(0.0, 0.0, 0.01, stop=True))
    side = np.array((-here[1], here[0], 0.0)) / max(math.hypot(here[0], here[1]), 1e-9)
    p.add(line(cfg, side * math.copysign(1.0, turn), 0.6, abs(turn)))
    p.add(line(cfg, np.array((0.0, 0.0, rng.choice((-1.0, 1.0)))), 0.5, rng.uniform(0.0, 0.6)))
    here = p.add(Segment(0.0, 0.0, 0.6, stop=True))
    r = math.hypot(here[0], here[1])
    u = np.array((-here[0], -here[1], 0.0)) / r
    share = rng.uniform(0.4, 1.0)
    seconds = r / (share * cfg.max_tip_speed) + 0.5
    seg = line(cfg, u, share, seconds, "axis")
    p.add(seg)
    return seg, u


@pytest.mark.parametrize("arm_file", ARMS, ids=IDS)
def test_straight_at_the_axis_with_a_keep_out(arm_file: Path, tmp_path: Path) -> None:
    """A command straight at the yaw axis stops at the keep-out radius (or where a joint
    stop holds it first), never inside it, within the yaw's rate limit; a command in and
    to the side then slides the tool point round it (until the yaw's stop)."""
    rng = random.Random(f"keep-out-{arm_file.stem}")
    p = Planner(arm_file)
    radius = p.cfg.keep_out_radius
    assert radius is not None
    sides = []
    for _ in range(HISTORIES):
        seg, u = _to_the_axis(p, rng)
        side = rng.choice((-1.0, 1.0)) * np.array((-u[1], u[0], 0.0))
        sides.append(line(p.cfg, (u + side) / math.sqrt(2.0), 0.8, 1.5, "slide"))
        p.add(sides[-1])
        p.add(Segment(0.0, 0.0, 0.6, stop=True))
    ticks, spans = p.run(tmp_path)
    yaw = p.loop.settings.model.joint_names[0]
    stopped_at = 0
    for t0, t1, seg in spans:
        if seg.tag not in ("axis", "slide"):
            continue  # (the history's own segments, some shorter than a tick)
        w = window(ticks, t0, t1)
        last = w[-1]
        r = math.hypot(last["x"], last["y"])
        if seg.tag == "axis":
            joint_stop = any(key.startswith("joints.") for key in last["limits"])
            assert r <= radius + 1e-3 or joint_stop, (t0, r, last)
            stopped_at += r <= radius + 1e-3
        if seg.tag == "slide":
            first = [k for k in ticks if k["t"] <= t0 + 1e-9][-1]
            turned = math.remainder(
                math.atan2(last["y"], last["x"]) - math.atan2(first["y"], first["x"]), math.tau
            )
            at_yaw_stop = any(key.startswith(f"joints.{yaw}.") for k in w for key in k["limits"])
            assert abs(turned) >= math.radians(20.0) or at_yaw_stop, (t0, turned, last)
    assert stopped_at >= HISTORIES // 2, stopped_at


@pytest.mark.parametrize("arm_file", ARMS, ids=IDS)
def test_straight_at_the_axis_without_a_keep_out(arm_file: Path, tmp_path: Path) -> None:
    """Without a keep-out, a command straight at the yaw axis (and on, past it) takes
    the tool point over or round the axis within the yaw's rate limit, or leaves it
    where a joint stop holds it; never stuck: the way back then moves it (once the
    yaw has turned the arm's plane round, if need be)."""
    rng = random.Random(f"axis-{arm_file.stem}")
    path = _no_keep_out(arm_file, tmp_path)
    p = Planner(path)
    for _ in range(HISTORIES):
        seg, u = _to_the_axis(p, rng)
        p.add(Segment(seg.vx, seg.vy, 2.0, vz=seg.vz, tag="on"))  # and on, past the axis
        p.add(line(p.cfg, -u, 0.6, 4.5, "away"))
        p.add(Segment(0.0, 0.0, 0.6, stop=True))
    ticks, spans = p.run(tmp_path)
    yaw_rate = p.cfg.joints[p.loop.settings.model.joint_names[0]].max_rate
    passed = 0
    for t0, t1, seg in spans:
        if seg.tag not in ("on", "away"):
            continue
        w = window(ticks, t0, t1)
        before = [k for k in ticks if k["t"] <= t0 + 1e-9][-1]
        if seg.tag == "on":
            u = np.array((seg.vx, seg.vy)) / math.hypot(seg.vx, seg.vy)
            beyond = float(np.array((w[-1]["x"], w[-1]["y"])) @ u)
            joint_stop = any(key.startswith("joints.") for key in w[-1]["limits"])
            # A tool point slowed on the way (sliding along joint stops) may reach the
            # axis late in the window, and then the yaw has up to π to turn the arm's
            # plane round (at its rate) before it goes on past
            at_axis = [k["t"] for k in w if np.array((k["x"], k["y"])) @ u >= -1e-3]
            turning = bool(at_axis) and t1 - at_axis[0] < math.pi / yaw_rate
            assert beyond > 0.0 or joint_stop or turning, (t0, beyond, w[-1])
            passed += beyond > 0.0
        if seg.tag == "away":
            # near the axis the arm's plane may have to turn round first (at most π at
            # the yaw's rate) before the tool point can go the way it is sent
            moved = float(np.linalg.norm(xyz(w[-1]) - xyz(before)))
            free_s = seg.seconds - math.pi / yaw_rate
            assert moved >= 0.2 * math.hypot(seg.vx, seg.vy) * free_s, (t0, moved, w[-1])
    if arm_file.stem != "mearm_pca9685":  # (its joint ranges keep the hand 50 mm out)
        assert passed >= HISTORIES // 2, passed


@pytest.mark.parametrize("arm_file", ARMS, ids=IDS)
def test_after_stop_the_arm_rests_onward_within_its_braking(arm_file: Path, tmp_path: Path) -> None:
    """After STOP the arm comes to rest within its braking time and distance, each step
    of the tool point only onward along its last motion."""
    rng = random.Random(f"stop-{arm_file.stem}")
    p = Planner(arm_file)
    cfg = p.cfg
    for _ in range(2 * HISTORIES):
        for _ in range(rng.randint(0, 2)):
            p.add(line(cfg, direction(rng), rng.uniform(0.2, 1.0), 0.4))
        p.add(line(cfg, direction(rng), rng.uniform(0.3, 1.0), 0.6))
        p.add(Segment(0.0, 0.0, 1.5, stop=True, tag="stop"))
    ticks, spans = p.run(tmp_path)
    s = p.loop.settings
    names = s.model.joint_names
    dt = cfg.dt
    for t0, t1, seg in spans:
        if seg.tag != "stop":
            continue
        before = [k for k in ticks if k["t"] <= t0 + 1e-9]
        v = (xyz(before[-1]) - xyz(before[-2])) / dt
        speed = float(np.linalg.norm(v))
        q1 = np.array([before[-1]["joints"][n] for n in names])
        q0 = np.array([before[-2]["joints"][n] for n in names])
        rates = np.abs(q1 - q0) / dt
        brake_s = max(cfg.max_tip_speed / s.tip_accel, float(np.max(rates / s.max_accel)))
        if s.max_pitch_rate is not None and s.pitch_accel is not None:
            brake_s = max(brake_s, s.max_pitch_rate / s.pitch_accel)
        w = window(ticks, t0, t1)
        prev = xyz(before[-1])
        for k in w:
            step = xyz(k) - prev
            assert float(step @ v) >= -1e-12 * max(speed, 1e-9), ("back", t0, k)
            if k["t"] > t0 + brake_s + 3 * dt:
                assert float(np.linalg.norm(step)) <= 1e-12, ("still moving", t0, brake_s, k)
            prev = xyz(k)
        assert w[-1]["status"] == "stopped", w[-1]
        travelled = float(np.linalg.norm(xyz(w[-1]) - xyz(before[-1])))
        braking_m = max(speed**2 / (2 * s.tip_accel), speed * brake_s) + speed * dt
        assert travelled <= braking_m + 1e-9, (t0, travelled, speed, brake_s)
