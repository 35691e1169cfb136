"""The jog controller's promises, over random command streams and at the hard poses."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from armjog.config import ArmConfig, default_config, load_config
from armjog.control.controller import JogController, Tick, braking_speed
from family_support import landing_after_stop
from jog_support import BOXED, DESK, RELATIVE, InvariantChecker, config_from

DESK_CFG = config_from(DESK)
RELATIVE_CFG = RELATIVE

velocity = st.floats(-0.4, 0.4, allow_nan=False)
segment = st.tuples(velocity, velocity, st.integers(1, 300))


def _run(cfg: ArmConfig, segments: list[tuple[float, float, int]]) -> InvariantChecker:
    ctl = JogController(cfg, cfg.start["alpha"], cfg.start["beta"])
    checker = InvariantChecker(ctl)
    for vx, vy, n in segments:
        for _ in range(n):
            checker.check(ctl.step(vx, vy, cfg.dt), cfg.dt)
    # A zero command brings everything to rest, within the limits, and then nothing moves.
    for _ in range(2000):
        t = ctl.step(0.0, 0.0, cfg.dt)
        checker.check(t, cfg.dt)
        if ctl.at_rest():
            break
    assert ctl.at_rest(), (
        f"no rest on a zero command: rate={ctl.rate} v={ctl.v} ref={ctl.ref} cmd={ctl.cmd} "
        f"q={(ctl.alpha, ctl.beta)}"
    )
    pose = (ctl.alpha, ctl.beta)
    for _ in range(5):
        t = ctl.step(0.0, 0.0, cfg.dt)
        assert (t.alpha, t.beta) == pose and t.status == "stopped"
    return checker


@pytest.mark.parametrize("cfg", [DESK_CFG, RELATIVE_CFG, BOXED], ids=["desk", "relative", "boxed"])
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(segments=st.lists(segment, min_size=5, max_size=15))
def test_random_streams_keep_every_limit(cfg: ArmConfig, segments: list) -> None:
    """Thousands of ticks of random commands: joint, link-angle, rate and tip-speed
    limits, floor and box always hold; acceleration holds except where a workspace
    position limit must win; everything is finite; a zero command brings rest."""
    checker = _run(cfg, segments)
    total = sum(n for _, _, n in segments)
    # Rare in general (about 1 tick in 1,500 over long random streams) but dense while
    # the tip creeps into the corner of the floor and the folded pose: see the README.
    assert checker.accel_yields <= 10 + total // 10


small = st.floats(-0.05, 0.05, allow_nan=False)


@settings(max_examples=30, deadline=None)
@given(steps=st.lists(st.tuples(small, small, st.integers(1, 60)), min_size=1, max_size=6))
def test_commands_summing_to_zero_return_to_start(steps: list) -> None:
    """No drift: a command sequence whose integral is zero, inside the free workspace,
    brings the tip back to its start within 1e-6 of the reach. (Unless STOP at its end
    leaves the start nearer ahead than the braking distance, the tip still turning:
    then it stops on its line of motion, onward. A stop within the sequence may do so
    too, so the commands here are all moving.)"""
    assume(all(vx or vy for vx, vy, _ in steps))
    cfg = DESK_CFG
    ctl = JogController(cfg, math.radians(80.0), math.radians(10.0))
    start = np.array(ctl.tip())
    sequence = steps + [(-vx, -vy, n) for vx, vy, n in reversed(steps)]
    statuses, limits = set(), set()
    for vx, vy, n in sequence:
        for _ in range(n):
            t = ctl.step(vx, vy, cfg.dt)
            statuses.add(t.status)
            limits.update(t.limits)
    # A limit that changed a step (a joint's acceleration on a direct turn, say) gives
    # the exact integral up: such a sequence says nothing here.
    assume(not limits)
    at_stop = np.array(ctl.tip())
    end = landing_after_stop(start, at_stop, at_stop - ctl.last_step, ctl.a_tip, cfg.dt)
    for _ in range(3000):
        ctl.step(0.0, 0.0, cfg.dt)
        if ctl.at_rest():
            break
    assert "at_limit" not in statuses  # the sequence stayed clear of every limit
    off = np.array(ctl.tip()) - (start if end is None else end)
    assert float(np.linalg.norm(off)) <= 1e-6 * ctl.arm.reach


def test_jog_moves_the_tip_the_commanded_way_and_straight() -> None:
    cfg = DESK_CFG
    ctl = JogController(cfg, math.radians(80.0), math.radians(10.0))
    x0, y0 = ctl.tip()
    for _ in range(200):  # 1 s at 0.03 m/s along +x
        t = ctl.step(0.03, 0.0, cfg.dt)
        assert abs(t.y - y0) < 1e-4 * cfg.arm.reach  # the path stays straight
    assert t.status == "ok"
    assert t.x - x0 == pytest.approx(0.03 * 1.0, abs=0.002)  # less the ramp-up lag


def test_stretched_pose_bends_toward_preference_within_a_tenth_of_a_second() -> None:
    for preference, sign in (("up", -1.0), ("down", 1.0)):
        cfg = config_from(arm={"elbow_preference": preference})
        ctl = JogController(cfg, math.radians(30.0), math.radians(30.0))  # straight out
        r0 = math.hypot(*ctl.tip())
        assert r0 == pytest.approx(cfg.arm.reach)
        ux, uy = math.cos(math.radians(30)), math.sin(math.radians(30))
        for _ in range(round(0.1 / cfg.dt)):
            t = ctl.step(-0.05 * ux, -0.05 * uy, cfg.dt)
        r1 = math.hypot(t.x, t.y)
        assert r1 < r0 - 1e-6, "the tip is not moving inward after 0.1 s"
        # ... and is still moving inward at that moment, not just bent once.
        j = ctl.arm.jacobian(t.alpha, t.beta)
        vx = j[0, 0] * t.alpha_rate + j[0, 1] * t.beta_rate
        vy = j[1, 0] * t.alpha_rate + j[1, 1] * t.beta_rate
        assert (vx * t.x + vy * t.y) / r1 < 0
        s = math.sin(t.beta - t.alpha)
        assert math.copysign(1.0, s) == sign  # "up" puts the elbow above the line


def test_folded_pose_unfolds() -> None:
    cfg = DESK_CFG
    ctl = JogController(cfg, math.radians(20.0), math.radians(200.0))  # folded back
    r0 = math.hypot(*ctl.tip())
    assert r0 == pytest.approx(cfg.arm.inner_reach)
    ux, uy = math.cos(math.radians(20)), math.sin(math.radians(20))
    for _ in range(round(0.1 / cfg.dt)):
        t = ctl.step(0.05 * ux, 0.05 * uy, cfg.dt)
    assert math.hypot(t.x, t.y) > r0 + 1e-6


def test_passing_near_the_singularity_is_smooth() -> None:
    """Sweep tangentially past the stretched pose: the scale and speed never jump."""
    cfg = config_from(workspace={"floor_m": -1.0})
    ctl = JogController(cfg, math.radians(90.0), math.radians(88.0))
    r0 = math.hypot(*ctl.tip())
    prev = None
    statuses = set()
    for _ in range(600):
        x, y = ctl.tip()
        r = math.hypot(x, y)
        t = ctl.step(0.05 * y / r, -0.05 * x / r, cfg.dt)  # clockwise, tangential
        statuses.add(t.status)
        speed = math.hypot(t.alpha_rate, t.beta_rate)
        if prev is not None:
            assert abs(t.scale - prev[0]) < 0.05
            assert abs(speed - prev[1]) < 0.05
        prev = (t.scale, speed)
    assert "near_singular" in statuses  # the sweep really ran inside the damping band
    assert math.hypot(t.x, t.y) == pytest.approx(r0, rel=1e-3)  # and stayed tangential


def test_joint_limit_slows_smoothly_then_slides() -> None:
    cfg = DESK_CFG
    # Link 1 points left, near alpha's upper limit (180): moving the tip down needs alpha
    # to grow, until it stops at the limit and beta alone carries what it can.
    ctl = JogController(cfg, math.radians(170.0), math.radians(100.0))
    checker = InvariantChecker(ctl)
    statuses = []
    for _ in range(400):
        t = ctl.step(0.0, -0.05, cfg.dt)
        checker.check(t, cfg.dt)
        statuses.append((t.status, t.limit))
    assert ("at_limit", "joints.alpha.max_deg") in statuses
    assert ctl.alpha <= math.radians(180.0) + 1e-12
    assert abs(t.alpha_rate) < 1e-9 and abs(t.beta_rate) > 0.01  # sliding on beta


def test_floor_stops_the_tip_and_it_slides_along() -> None:
    cfg = DESK_CFG
    ctl = JogController(cfg, math.radians(45.0), math.radians(-20.0))
    checker = InvariantChecker(ctl)
    for _ in range(320):
        t = ctl.step(0.02, -0.1, cfg.dt)
        checker.check(t, cfg.dt)
    assert t.y == pytest.approx(0.0, abs=1e-7)  # on the floor (the jog rule's slack)
    assert t.status == "at_limit" and t.limit == "workspace.floor_m"
    x_before = t.x
    for _ in range(100):
        t = ctl.step(0.02, -0.1, cfg.dt)
        checker.check(t, cfg.dt)
    assert t.x > x_before + 0.001  # sliding right along the floor


def test_speed_limit_scales_uniformly() -> None:
    cfg = DESK_CFG
    ctl = JogController(cfg, math.radians(80.0), math.radians(10.0))
    for _ in range(400):
        t = ctl.step(3.0, 4.0, cfg.dt)  # 5 m/s, far over the limit, direction (0.6, 0.8)
        if t.status == "at_limit":
            break
        assert t.vx / t.vy == pytest.approx(0.75)
        assert math.hypot(t.vx, t.vy) <= cfg.max_tip_speed * (1 + 1e-12)
    assert t.status in ("scaled", "at_limit")


def test_braking_speed_lands_exactly() -> None:
    accel, dt = 6.0, 0.005
    for distance in (1e-9, 1e-4, 0.01, 0.5, 3.0):
        d, v = distance, braking_speed(distance, accel, dt)
        for _ in range(100000):
            d -= v * dt
            new_v = braking_speed(d, accel, dt)
            assert v - new_v <= accel * dt * (1 + 1e-9)
            v = new_v
            if v == 0.0:
                break
        assert d == pytest.approx(0.0, abs=1e-12)
    assert braking_speed(1.0, 2.0, 1e-6) == pytest.approx(math.sqrt(2 * 2.0 * 1.0), rel=1e-3)


def test_default_config_is_the_shipped_example() -> None:
    cfg = default_config()
    assert cfg.to_dict() == config_from(DESK).to_dict() | {"backend": "sim"}


@pytest.mark.parametrize("direction_deg", [15.0, 285.0])
def test_zero_command_brings_rest_along_the_folded_pose(direction_deg: float) -> None:
    """Sliding along the inner reach (folded), the commanded point lies on the reach
    circle, where projecting it again can move it by an ulp: the reference, projected
    after snapping, never landed on it and the arm never came to rest."""
    cfg = DESK_CFG
    ctl = JogController(cfg, math.radians(173.0), math.radians(-4.0))
    assert ctl.broken() == []
    u = math.radians(direction_deg)
    for _ in range(40):
        ctl.step(0.2 * math.cos(u), 0.2 * math.sin(u), cfg.dt)
    for _ in range(2000):
        ctl.step(0.0, 0.0, cfg.dt)
        if ctl.at_rest():
            break
    assert ctl.at_rest(), (ctl.cmd, ctl.p)
    assert ctl.step(0.0, 0.0, cfg.dt).status == "stopped"


def test_stop_after_a_full_speed_reversal_rests_within_the_braking_time() -> None:
    """Reversed at full speed, the reference lags the command's integral by more than it
    can make up at the speed limit; after STOP it still comes to rest within the time
    braking from the speed limit takes, moving only onward along its last motion."""
    cfg = DESK_CFG
    ctl = JogController(cfg, math.radians(80.0), math.radians(10.0))
    top = cfg.max_tip_speed
    for vx, n in ((top, 40), (-top, 60)):  # 0.2 s out along +x, 0.3 s back
        for _ in range(n):
            t = ctl.step(vx, 0.0, cfg.dt)
            assert t.status != "at_limit", t  # clear of every wall: the reference's own doing
    motion = (ctl.last_step[0], ctl.last_step[1])
    moving = 0
    for i in range(round(1.0 / cfg.dt)):
        x0, y0 = ctl.tip()
        ctl.step(0.0, 0.0, cfg.dt)
        x1, y1 = ctl.tip()
        onward = (x1 - x0) * motion[0] + (y1 - y0) * motion[1]
        assert onward >= -1e-12 * math.hypot(*motion), i  # only onward (but for ulps)
        if math.hypot(x1 - x0, y1 - y0) > 1e-12:
            moving = i + 1
    assert (
        max(abs(t.alpha_rate), abs(t.beta_rate))
        / min(cfg.joints[n].max_accel for n in ("alpha", "beta"))
        <= top / ctl.a_tip
    )  # the tip's braking is the longer
    assert moving * cfg.dt <= top / ctl.a_tip + 3 * cfg.dt, moving


def test_stop_while_sliding_along_a_wall_brakes_from_the_tips_own_motion() -> None:
    """Sliding along the dynamixel arm's link-angle stop, the reference's velocity runs
    on into the wall (1.7 times the tip's speed here: the commanded point presses on
    into it by a tenth of the command's part into it). After STOP the tip brakes from
    its own motion, at the tip's acceleration or its joints' (whichever takes longer),
    onward: it does not wait for the reference to brake from its speed into the wall."""
    cfg = load_config(Path(__file__).resolve().parents[1] / "examples" / "dynamixel_arm.toml")
    names = ("alpha", "beta")
    ctl = JogController(cfg, *[cfg.start[n] for n in names])
    dt = cfg.dt

    def hold(vx: float, vy: float, seconds: float) -> Tick:
        for _ in range(round(seconds / dt)):
            t = ctl.step(vx, vy, dt)
        return t

    hold(-0.116, 0.0426, 0.4)
    hold(-0.113, 0.0489, 0.4)
    hold(0.108, 0.0075, 0.6)
    hold(0.0, 0.0, 1.5)
    t = hold(0.0433, 0.1308, 0.6)  # up along the link-angle stop
    assert t.limits == ("arm.link_angle_max_deg",), t
    tip_speed = float(np.linalg.norm(ctl.last_step)) / dt
    assert float(np.linalg.norm(ctl.v)) > 1.5 * tip_speed  # the reference runs on into it
    accel = np.array([cfg.joints[n].max_accel for n in names])
    brake_s = max(tip_speed / ctl.a_tip, float(np.max(np.abs(t.rate) / accel)))
    motion = ctl.last_step.copy()
    moving = 0
    for i in range(round(1.0 / dt)):
        before = ctl.p.copy()
        ctl.step(0.0, 0.0, dt)
        step = ctl.p - before
        assert float(step @ motion) >= -1e-12 * float(np.linalg.norm(motion)), i  # onward
        if float(np.linalg.norm(step)) > 1e-12:
            moving = i + 1
    assert moving * dt <= brake_s + 3 * dt, (moving, brake_s)
