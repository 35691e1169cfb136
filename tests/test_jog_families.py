"""The jog promises over seeded random families of histories, through ``armjog drive``.

Hand-picked poses miss what a history does (slide along the reach, then come back in).
Each test here draws its histories from a seeded generator, for every example arm file,
plans where each history's decisive command points from an in-process run of the same
loop (the same code on the same simulated clock, so it aims at the tip's real
position), then runs the whole script through the real ``armjog drive --clock sim``
and asserts on the telemetry it writes.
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
from family_support import (
    EXAMPLES,
    Segment,
    drive,
    landing_after_stop,
    planar_examples,
    tip,
    toward,
    window,
)

#: The long families run once, on the main Python (.ci/run).
pytestmark = pytest.mark.families


ARMS = planar_examples()
IDS = [p.stem for p in ARMS]

#: Histories per arm and kind of pose.
HISTORIES = 4


class Planner:
    """Runs a script in-process, segment by segment, to see where the tip is."""

    def __init__(self, arm_file: Path) -> None:
        self.cfg = load_config(arm_file)
        self.clock = SimClock(self.cfg.rate_hz)
        self.loop = JogLoop(self.cfg, make_sim_backend(self.cfg, self.clock.now), self.clock)
        self.loop.connect()
        self.t = 0.0
        self.segments: list[Segment] = []

    def add(self, seg: Segment) -> np.ndarray:
        """Apply the segment for its time; the tip at its end, m."""
        if seg.stop:
            self.loop.stop(at=self.t)
        else:
            self.loop.jog(seg.vx, seg.vy, hold=True, at=self.t)
        self.t = round(self.t + seg.seconds, 6)
        while self.clock.now() < self.t - 1e-12:
            self.clock.sleep()
            self.loop.tick()
        self.segments.append(seg)
        return np.array(self.loop.controller.tip())  # type: ignore[union-attr]


def _history(p: Planner, rng: random.Random, kind: str) -> None:
    """Push to the stretched (or folded) pose along a random direction, maybe slide
    along what stopped it, maybe stop; then the decisive command, tagged ``judge``."""
    cfg = p.cfg
    reach = cfg.arm.reach
    out_s = 1.5 * reach / cfg.max_tip_speed
    here = np.array(p.loop.controller.tip())  # type: ignore[union-attr]
    if kind == "stretched":
        phi = rng.uniform(-0.5, math.pi + 0.5)  # any direction, the floor's side too
    else:
        phi = math.atan2(-here[1], -here[0]) + rng.uniform(-0.3, 0.3)  # toward the base
    at = p.add(Segment(*toward(cfg, phi, 1.0), out_s))
    if rng.random() < 0.75:  # slide along the reach circle, a joint stop or the floor
        radial = math.atan2(at[1], at[0]) if kind == "stretched" else math.atan2(-at[1], -at[0])
        side = rng.choice((-1.0, 1.0))
        at = p.add(
            Segment(*toward(cfg, radial + side * rng.uniform(1.0, 1.4), 1.0), rng.uniform(0.3, 2.0))
        )
    if rng.random() < 0.5:
        at = p.add(Segment(0.0, 0.0, rng.uniform(0.2, 1.0), stop=True))
    # Inward within 40° of the base from the stretched pose, outward from the folded
    # one: which the pose is nearer, by its link angle d (cos d > 0: stretched, or as
    # stretched as a linkage's link-angle limit lets it be).
    q = p.loop.controller.q  # type: ignore[union-attr]
    d = q[1] if cfg.elbow == "relative" else q[1] - q[0]
    pose = "stretched" if math.cos(d) > 0.0 else "folded"
    base = math.atan2(-at[1], -at[0]) if pose == "stretched" else math.atan2(at[1], at[0])
    judge = base + math.radians(rng.uniform(-40.0, 40.0))
    p.add(Segment(*toward(cfg, judge, rng.uniform(0.5, 1.0)), 2.0, tag=f"judge-{pose}"))


#: The best cos θ (see the stuck family) at or under which a pose is a corner.
CORNER = 1e-3


@pytest.mark.parametrize("family", ["stuck-{}", "stuck-{}-sweepA"])
@pytest.mark.parametrize("arm_file", ARMS, ids=IDS)
def test_never_stuck_at_the_stretched_or_folded_pose(
    arm_file: Path, family: str, tmp_path: Path
) -> None:
    """From the stretched and the folded pose, reached by any history (pushed out along
    any direction, slid along the reach circle, a joint stop or the floor, stopped or
    not), a command inward within 40° of the base (outward from the folded pose) moves
    the tip at least 20 mm in 2 s — at least 5 mm where a joint stop binds as well.
    Two families of histories, each from a seed of its own (the second found a tip
    held by a joint a few ulps short of its stop at the folded pose)."""
    rng = random.Random(family.format(arm_file.stem))
    p = Planner(arm_file)
    for i in range(2 * HISTORIES):
        _history(p, rng, "stretched" if i % 2 == 0 else "folded")
    ticks, spans = drive(arm_file, p.segments, tmp_path)
    judged = 0
    for t0, t1, seg in spans:
        if not seg.tag.startswith("judge"):
            continue
        w = window(ticks, t0, t1)
        before = [k for k in ticks if k["t"] <= t0 + 1e-9][-1]
        moved = float(np.linalg.norm(tip(w[-1]) - tip(before)))
        stops = any(key.startswith("joints.") for k in w for key in k["limits"])
        need = 0.005 if stops else 0.020
        if moved < need:
            # Short of it only where the geometry allows no more: the tip slides with
            # what remains of the command (the projection of its step onto the allowed
            # motions, so along a wall at cos θ of the command it makes cos² θ of its
            # speed). Checked independently of the controller: the best cos θ over the
            # joint steps the arm file's limits allow at the final pose (brute force),
            # and the tip's progress over the window's last 0.2 s.
            u = np.array((seg.vx, seg.vy)) / math.hypot(seg.vx, seg.vy)
            best = best_direction(p.cfg, np.array((w[-1]["alpha"], w[-1]["beta"])), u)
            tail = [k for k in w if k["t"] >= w[-1]["t"] - 0.2]
            rate = float((tip(tail[-1]) - tip(tail[0])) @ u) / max(
                tail[-1]["t"] - tail[0]["t"], 1e-9
            )
            speed = math.hypot(seg.vx, seg.vy)
            # (best ≤ CORNER: no allowed motion goes forward by more than a thousandth
            # of its length; sliding with the command's part along it, the tip would
            # gain at most 1e-6 of the command's speed, under a µm in the 2 s)
            assert best <= CORNER or rate >= 0.5 * best * best * speed, (
                seg.tag,
                t0,
                moved,
                rate,
                best,
                w[-1],
            )
        judged += 1
    assert judged == 2 * HISTORIES


def best_direction(cfg: ArmConfig, q: np.ndarray, u: np.ndarray) -> float:
    """The largest cos θ between u and the tip's motion over joint steps of 1e-4 rad (any
    direction) that keep the file's joint, link-angle, floor and box limits and the
    elbow's side (a jog passes the stretched or folded pose only from rest there);
    ≤ 0 in a corner where no allowed step goes forward."""
    arm = cfg.arm
    x0, y0 = arm.tip(float(q[0]), float(q[1]))
    d0 = q[1] if cfg.elbow == "relative" else q[1] - q[0]
    side = math.sin(d0)
    ja, jb = cfg.joints["alpha"], cfg.joints["beta"]
    best = -1.0
    for theta in np.radians(np.arange(0.0, 360.0, 0.25)):
        dq = 1e-4 * np.array((math.cos(theta), math.sin(theta)))
        a, b = (q + dq).tolist()
        if not (ja.min_rad <= a <= ja.max_rad and jb.min_rad <= b <= jb.max_rad):
            continue
        d = b if cfg.elbow == "relative" else b - a
        if cfg.link_angle_min is not None and d < cfg.link_angle_min:
            continue
        if cfg.link_angle_max is not None and d > cfg.link_angle_max:
            continue
        if abs(side) > 1e-9 and math.sin(d) * side < 0.0:
            continue
        x, y = arm.tip(a, b)
        if cfg.floor is not None and y < cfg.floor:
            continue
        box = cfg.box
        if box is not None and not (box.x_min <= x <= box.x_max and box.y_min <= y <= box.y_max):
            continue
        step = math.hypot(x - x0, y - y0)
        if step > 0.0:
            best = max(best, ((x - x0) * u[0] + (y - y0) * u[1]) / step)
    return best


def _stop_history(p: Planner, rng: random.Random) -> None:
    """A random jog held at least 0.5 s, then STOP held 1.5 s (tagged ``stop``)."""
    cfg = p.cfg
    for _ in range(rng.randint(0, 2)):
        p.add(Segment(*toward(cfg, rng.uniform(0, 2 * math.pi), rng.uniform(0.2, 1.0)), 0.4))
    p.add(Segment(*toward(cfg, rng.uniform(0, 2 * math.pi), rng.uniform(0.3, 1.0)), 0.6))
    p.add(Segment(0.0, 0.0, 1.5, stop=True, tag="stop"))


#: The stop family's seeds: its own, one whose desk arm braked toward the stretched
#: pose (the joints' rates grew while the tip braked: at rest 0.34 s after STOP, past
#: the reference's 0.30 s), and one whose desk arm braked along beta's stop near the
#: folded pose (with the reference at rest the joints still turned, each braking at its
#: own acceleration: the tip's path turned 90° and went back by 18 nm).
STOP_SEEDS = ["stop-{}", "stop-{}-sweepG", "stop-{}-u2"]


def braking_s(cfg: ArmConfig, a_tip: float, peak_rates: np.ndarray) -> float:
    """The time the arm may take to rest after STOP: the reference's braking from the
    tip's top speed at its acceleration, then each joint's stop from the fastest it
    turned while braking, at its own acceleration (near the stretched pose a braking
    tip needs faster joints, and a joint at its acceleration lags the reference)."""
    accel = np.array([cfg.joints[n].max_accel for n in ("alpha", "beta")])
    return cfg.max_tip_speed / a_tip + float(np.max(peak_rates / accel))


@pytest.mark.parametrize("seed", STOP_SEEDS)
@pytest.mark.parametrize("arm_file", ARMS, ids=IDS)
def test_after_stop_the_arm_rests_onward_within_its_braking(
    arm_file: Path, seed: str, tmp_path: Path
) -> None:
    """After STOP the arm comes to rest within its braking time (:func:`braking_s`;
    for the defaults within 0.6 s, by the joints' rate limits) and distance, each step
    only onward along its last motion."""
    rng = random.Random(seed.format(arm_file.stem))
    p = Planner(arm_file)
    for _ in range(10):
        _stop_history(p, rng)
    ticks, spans = drive(arm_file, p.segments, tmp_path)
    a_tip = p.loop.controller.a_tip  # type: ignore[union-attr]
    cfg = p.cfg
    dt = cfg.dt
    top_rates = np.array([cfg.joints[n].max_rate for n in ("alpha", "beta")])
    for t0, t1, seg in spans:
        if seg.tag != "stop":
            continue
        before = [k for k in ticks if k["t"] <= t0 + 1e-9]
        v = (tip(before[-1]) - tip(before[-2])) / dt
        speed = float(np.linalg.norm(v))
        w = window(ticks, t0, t1)
        peak = np.max(np.abs([[k["alpha_rate"], k["beta_rate"]] for k in [before[-1], *w]]), 0)
        assert np.all(peak <= top_rates * (1 + 1e-9)), (t0, peak)
        brake_s = braking_s(cfg, a_tip, peak)
        prev = tip(before[-1])
        for k in w:
            step = tip(k) - prev
            assert float(step @ v) >= -1e-12 * max(speed, 1e-9), ("back", t0, k)
            if k["t"] > t0 + brake_s + 3 * dt:
                # at rest (within rounding: the last ulps of a landing settle to 0)
                assert float(np.linalg.norm(step)) <= 1e-12, ("still moving", t0, brake_s, k)
                assert abs(k["alpha_rate"]) <= 1e-9 and abs(k["beta_rate"]) <= 1e-9, k
            prev = tip(k)
        travelled = float(np.linalg.norm(tip(w[-1]) - tip(before[-1])))
        braking_m = max(speed**2 / (2 * a_tip), speed * brake_s) + speed * dt
        assert travelled <= braking_m + 1e-9, (t0, travelled, speed, brake_s)
        if cfg.max_tip_speed <= 0.25 and cfg.max_tip_accel is None:
            assert braking_s(cfg, a_tip, top_rates) <= 0.6  # the defaults' promise


def test_at_rest_after_a_stop_while_sliding_into_the_stretched_pose(tmp_path: Path) -> None:
    """A stop-family history (seed suffix -sw10) on the desk arm: jogs that end sliding
    along the reach circle, then STOP; the tip brakes onto the stretched pose (the link
    angle 3e-8 rad short of straight). From 0.5 s after STOP nothing moves.
    (The inverse kinematics of the tip's own point there bent the elbow by √ulps: the
    joints dithered at 1.5e-6 rad/s, the tip by under 1e-12 m, and never came to rest.)"""
    arm_file = next(a for a in ARMS if a.stem == "desk_arm")
    p = Planner(arm_file)
    _stop_history(p, random.Random("stop-desk_arm-sw10"))
    ticks, spans = drive(arm_file, p.segments, tmp_path)
    t0, t1, seg = spans[-1]
    assert seg.tag == "stop"
    w = window(ticks, t0 + 0.5, t1)
    assert len(w) > 100
    d = w[0]["beta"] - w[0]["alpha"]
    assert abs(d) < 1e-6  # the stretched pose, not exactly straight
    for a, b in itertools.pairwise(w):
        assert (a["alpha"], a["beta"]) == (b["alpha"], b["beta"]), ("moved", a, b)
        assert b["alpha_rate"] == 0.0 and b["beta_rate"] == 0.0, ("rates", b)


#: Zero-sum histories per arm (short ones: a joint's acceleration binds on some turns,
#: on the SO-101's relative elbow on most).
ZERO_SUM_HISTORIES = 16

#: Histories judged at least (no limit bound in them), in at most this many batches.
ZERO_SUM_JUDGED = 3
ZERO_SUM_BATCHES = 4


@pytest.mark.parametrize("arm_file", ARMS, ids=IDS)
def test_a_command_stream_that_sums_to_zero_comes_back(arm_file: Path, tmp_path: Path) -> None:
    """Random commands in whole ticks, one straight after the other (each change a
    direct turn, with no stop between), then the same in reverse order and sign: the
    tip comes back within 1e-6 of the reach wherever no limit bound on the way. The jog
    rule (no going back) is not such a limit: the reference turning round into a new
    command is not going back, and the rule must never give up the exact integral.
    Only where STOP leaves the start nearer ahead than the braking distance (during a
    turn) does the tip stop on its line of motion instead, onward."""
    rng = random.Random(f"zero-{arm_file.stem}")
    judged = 0
    # batches of histories until enough went by with no limit bound
    for batch in range(ZERO_SUM_BATCHES):
        judged += _zero_sum_batch(arm_file, rng, tmp_path, f"run{batch}")
        if judged >= ZERO_SUM_JUDGED:
            break
    assert judged >= ZERO_SUM_JUDGED, judged


def _zero_sum_batch(arm_file: Path, rng: random.Random, tmp_path: Path, name: str) -> int:
    """One drive of :data:`ZERO_SUM_HISTORIES` zero-sum histories (see the test); the
    number judged (those no limit bound in)."""
    p = Planner(arm_file)
    cfg = p.cfg
    p.add(Segment(0.0, 0.0, 0.1, stop=True, tag="back"))
    for _ in range(ZERO_SUM_HISTORIES):
        segs = [
            Segment(
                *toward(cfg, rng.uniform(0, 2 * math.pi), rng.uniform(0.05, 0.3)),
                rng.randint(10, 40) * cfg.dt,
            )
            for _ in range(rng.randint(1, 3))
        ]
        for seg in segs + [Segment(-s.vx, -s.vy, s.seconds) for s in reversed(segs)]:
            p.add(seg)
        p.add(Segment(0.0, 0.0, 0.7, stop=True, tag="back"))
    ticks, spans = drive(arm_file, p.segments, tmp_path, name)
    stops = [(t0, t1) for t0, t1, seg in spans if seg.tag == "back"]
    accel = p.loop.settings.tip_accel
    judged = 0
    for (_, a), (stop, b) in itertools.pairwise(stops):
        w = window(ticks, a, b)
        if any(key != "no_going_back" for k in w for key in k["limits"]):
            continue  # a limit bound (a joint's acceleration): the exact integral is given up
        judged += 1
        before = [k for k in ticks if k["t"] <= a + 1e-9][-1]
        assert before["status"] == "stopped" and w[-1]["status"] == "stopped", (before, w[-1])
        # STOP during a turn may leave the start nearer ahead than the braking distance:
        # the tip cannot land there without going back, and stops on its line instead.
        last_two = [tip(k) for k in ticks if k["t"] <= stop + 1e-9][-2:]
        aside = landing_after_stop(tip(before), last_two[1], last_two[0], accel, cfg.dt)
        end = tip(before) if aside is None else aside
        off = float(np.linalg.norm(tip(w[-1]) - end))
        assert off <= 1e-6 * cfg.arm.reach, (a, off, aside is not None, w[-1])
    return judged


@pytest.mark.parametrize("arm_file", ARMS, ids=IDS)
def test_telemetry_times_strictly_increase(arm_file: Path, tmp_path: Path) -> None:
    """A 20 s random stream ending in a stop: no two ticks share a time stamp."""
    rng = random.Random(f"times-{arm_file.stem}")
    cfg = load_config(arm_file)
    segments = [
        Segment(*toward(cfg, rng.uniform(0, 2 * math.pi), rng.uniform(0, 1)), 0.5)
        for _ in range(40)
    ]
    ticks, _ = drive(arm_file, segments, tmp_path)
    times = [k["t"] for k in ticks]
    assert all(b > a for a, b in itertools.pairwise(times)), "a time stamp repeats"
    assert times[-1] >= 20.0


#: Streams per arm for the reversal family: a push into whatever stops the tip, then
#: constant commands one straight after the other.
REVERSAL_STREAMS = 6


def _reversal_stream(p: Planner, rng: random.Random) -> None:
    """A push at top speed for 1–2 s (into a joint stop, the reach or the floor), then
    six constant commands of 0.5–1.2 s each, direct turns between (tagged ``judge``)."""
    cfg = p.cfg
    p.add(Segment(*toward(cfg, rng.uniform(0, 2 * math.pi), 1.0), rng.uniform(1.0, 2.0)))
    for _ in range(6):
        v = toward(cfg, rng.uniform(0, 2 * math.pi), rng.uniform(0.2, 1.0))
        p.add(Segment(*v, round(rng.uniform(0.5, 1.2), 3), tag="judge"))


@pytest.mark.parametrize("arm_file", ARMS, ids=IDS)
def test_under_a_constant_command_the_tip_never_goes_back(arm_file: Path, tmp_path: Path) -> None:
    """From 0.3 s after each change of command until the next, the tip's progress along
    the command s(t) = (p(t) − p(t₀))·û never falls more than 0.1 mm below its best so
    far: it moves with the command, slides along what stops it, or stops at a corner,
    but never goes back (the jog rule), near the stops, the reach and the floor alike."""
    rng = random.Random(f"reversal-{arm_file.stem}")
    p = Planner(arm_file)
    for _ in range(REVERSAL_STREAMS):
        _reversal_stream(p, rng)
    ticks, spans = drive(arm_file, p.segments, tmp_path)
    judged = 0
    for t0, t1, seg in spans:
        if seg.tag != "judge":
            continue
        back = _went_back(ticks, t0, t1, seg)
        if back is None:
            continue
        judged += 1
        assert back <= 1e-4, (t0, seg, back)
    assert judged == 6 * REVERSAL_STREAMS


def _went_back(ticks: list[dict], t0: float, t1: float, seg: Segment) -> float | None:
    """How far the tip's progress along the segment's command fell below its best so far,
    from 0.3 s after the segment's start (m; None: the segment is shorter)."""
    u = np.array((seg.vx, seg.vy)) / math.hypot(seg.vx, seg.vy)
    w = window(ticks, t0 + 0.3, t1)
    if not w:
        return None
    s = [float((tip(k) - tip(w[0])) @ u) for k in w]
    return max(b - x for b, x in zip(itertools.accumulate(s, max), s, strict=True))


def _desk_from(tmp_path: Path, alpha_deg: float, beta_deg: float, floor: bool = True) -> Path:
    """The desk arm's file with its start pose at (alpha_deg, beta_deg), and without
    its floor where ``floor`` is false."""
    text = (EXAMPLES / "desk_arm.toml").read_text()
    start = "[start]\nalpha_deg = 60.0\nbeta_deg = 120.0\n"
    assert start in text
    if not floor:
        line = next(x for x in text.splitlines(keepends=True) if x.startswith("floor_m ="))
        text = text.replace(line, "")
    arm_file = tmp_path / "desk_arm.toml"
    arm_file.write_text(
        text.replace(start, f"[start]\nalpha_deg = {alpha_deg!r}\nbeta_deg = {beta_deg!r}\n")
    )
    return arm_file


def _never_goes_back(arm_file: Path, commands: list[tuple[float, float, float]], tmp: Path) -> None:
    """Drive the constant commands (vx, vy, seconds) one straight after the other and
    check that in none the tip goes back more than 0.1 mm from 0.3 s after its start."""
    segments = [Segment(vx, vy, secs, tag="judge") for vx, vy, secs in commands]
    ticks, spans = drive(arm_file, segments, tmp)
    for t0, t1, seg in spans:
        back = _went_back(ticks, t0, t1, seg)
        assert back is not None and back <= 1e-4, (t0, seg, back)


def test_no_going_back_where_a_joint_stop_is_met_during_a_turn(tmp_path: Path) -> None:
    """The desk arm from a pose by the elbow's straight pose (alpha 82.5°, beta 90.4°):
    five commands, then a turn at 0.24 m/s whose new command points mostly into alpha's
    stop. Alpha meets its stop during the turn, and the tip slides on round the elbow;
    it must turn round along that circle within 0.3 s. (The reference turned toward a
    command mostly into the stop, its part along the circle at 0.6 of its acceleration:
    the tip went back 0.38 mm after the 0.3 s. bench_reversal's desk stream 22.)"""
    arm_file = _desk_from(tmp_path, 82.52166197562383, 90.4374516532506)
    commands = [
        (-0.05938495688579821, -0.16824264656950685, 0.88),
        (0.06654299121075237, -0.137214392866014, 1.195),
        (-0.08219298110463907, 0.18814369825389088, 0.95),
        (0.10642035393289451, -0.004153358867380655, 0.79),
        (0.21862608951003126, -0.08715484504046908, 0.865),
        (-0.13274801338085573, -0.10002179189720439, 0.815),
    ]
    _never_goes_back(arm_file, commands, tmp_path)


def test_no_going_back_after_sliding_along_the_floor_folded(tmp_path: Path) -> None:
    """The desk arm from by the folded pose: the tip slides along the floor with the
    elbow folded, where it follows its reference slowly (its motion along the links is
    second order there), and the command changes. The reference ran on at its own
    speed, 100 times the tip's; after the change it braked from there, and the tip,
    following, still went back 0.30 mm after the 0.3 s. bench_reversal's desk stream 55
    with ``--seed 9``."""
    arm_file = _desk_from(tmp_path, 20.64547361396884, 207.13521102434592)
    commands = [
        (0.03169614962637028, -0.12220175226588985, 0.88),
        (-0.20963199688645864, 0.08519218111017561, 1.04),
        (0.19141176666027207, -0.05404966847207728, 0.56),
        (-0.08729944733813737, -0.06678676179743841, 0.77),
    ]
    _never_goes_back(arm_file, commands, tmp_path)


def test_no_going_back_after_a_full_speed_reversal_at_the_stretched_pose(tmp_path: Path) -> None:
    """The desk arm slides along the reach circle at nearly top speed, stretched, and the
    command turns round (inward and back along the circle). At the stretched pose the
    tip lags its reference while the elbow starts to bend at alpha's acceleration, and
    the tip was still moving back 0.16 mm after the 0.3 s, when the reference itself
    no longer went back: the jog rule was off, the tip moving back. It holds from the
    reference's braking time from top speed on. bench_reversal's desk stream 50 with
    ``--seed 7``."""
    arm_file = _desk_from(tmp_path, 71.214025279049, 75.97370830388637)
    commands = [
        (-0.051794081839516004, 0.08328361597141662, 0.735),
        (-0.2263477745685929, 0.09696846074634329, 1.065),
        (0.18180885117713927, -0.1109874869919264, 1.095),
        (0.1448682116677863, 0.05067292992002232, 1.17),
    ]
    _never_goes_back(arm_file, commands, tmp_path)


def test_no_going_back_after_a_turn_while_folded_on_the_reach(tmp_path: Path) -> None:
    """The desk arm without its floor, folded: the tip slides round the inner reach
    circle, pushed into it, and the command turns (down along the circle). On every
    tick the reach binds, the reference is put where the tip went, and the commanded
    point where the reference would come to rest: it pulled the reference round by one
    tick's command alone, at about a third of its acceleration, and the tip, following,
    went on back up the circle 2.2 mm after the 0.3 s. bench_reversal's desk stream
    37 with ``--seed 14 --no-floor``."""
    arm_file = _desk_from(tmp_path, 155.42193462549798, -27.13521102434588, floor=False)
    commands = [
        (-0.0696641986568002, -0.17199211613778925, 0.58),
        (0.1513563128413122, -0.10392710700504619, 0.675),
        (-0.11798618796110967, 0.08756308427763235, 0.81),
        (-0.053782316844825, -0.05454126538802976, 0.99),
        (0.14332620065665025, 0.19675533581990406, 0.745),
        (0.0008957233518447096, -0.05904921328941296, 0.79),
    ]
    _never_goes_back(arm_file, commands, tmp_path)


def test_no_going_back_after_a_turn_mostly_into_the_folded_reach(tmp_path: Path) -> None:
    """As above, with a new command mostly into the inner reach circle, its part along
    the circle against the tip's motion there: the reference's velocity turned toward
    it as slowly, and the tip went on along the circle, against the command, 0.37 mm
    after the 0.3 s, until beta met its stop. bench_reversal's desk stream 12 with
    ``--seed 18 --no-floor``."""
    arm_file = _desk_from(tmp_path, 64.78419116295262, -27.13521102434588, floor=False)
    commands = [
        (-0.11189829303776787, 0.0022765262108278275, 1.17),
        (0.17480822741681165, 0.1565058068986312, 0.715),
        (0.05117276857461844, -0.029402012035360303, 0.985),
        (-0.1712116520644231, 0.023729202670039598, 0.56),
        (-0.08729534486658273, 0.08627852657950871, 0.89),
        (-0.0470605760058804, -0.23540220922971158, 0.705),
        (0.08300494328530486, 0.0246449845338664, 1.14),
        (-0.17471026224284356, -0.05584239180024829, 1.2),
        (0.04654884564690245, -0.16134708163437864, 1.045),
        (0.10616947488959481, 0.18591836207352866, 0.62),
        (0.16195753911808794, -0.14919121484357864, 0.9),
    ]
    _never_goes_back(arm_file, commands, tmp_path)
