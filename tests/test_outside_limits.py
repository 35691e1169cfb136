"""An arm that starts outside its limits (bus servos powered up just past a soft limit, a
tip resting on the table below the floor) is not stuck: it says which limit it breaks,
and it may be jogged back in — every step that does not make a broken limit worse and
breaks no satisfied one is taken, the rest is cut as at a wall; nothing moves without a
command; once inside, everything is as for an arm that started there."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from armjog.backends.sim import SimBackend
from armjog.config import ArmConfig
from armjog.control.clock import SimClock
from armjog.control.controller import JogController
from armjog.control.loop import JogLoop
from jog_support import (
    BOXED,
    DESK,
    RELATIVE,
    OutsideChecker,
    broken,
    config_from,
    excesses,
    reported_name,
)

DESK_CFG = config_from(DESK)
RELATIVE_CFG = RELATIVE
#: A parallel-linkage desk arm: motors at the base, the link angle β − α limited.
PARALLEL_CFG = config_from(
    arm={"link_angle_min_deg": 20.0, "link_angle_max_deg": 160.0},
    start={"alpha_deg": 60.0, "beta_deg": 120.0},
)
#: An SO-101-like serial arm whose elbow's soft limit is at -10 degrees.
SO101_CFG = config_from(
    arm={"elbow": "relative", "link_angle_min_deg": -170.0, "link_angle_max_deg": -10.0},
    joints={
        "alpha": {"min_deg": -10.0, "max_deg": 190.0, "max_rate_dps": 120.0},
        "beta": {"min_deg": -170.0, "max_deg": -10.0, "max_rate_dps": 120.0},
    },
    workspace={
        "floor_m": 0.02,
        "box": {"x_min_m": -0.25, "x_max_m": 0.3, "y_min_m": 0.0, "y_max_m": 0.3},
    },
    start={"alpha_deg": 80.0, "beta_deg": -90.0},
)


def _floor_beta(cfg: ArmConfig, alpha_deg: float, y: float) -> float:
    """β (degrees, the config's convention) putting the tip at height y with α given."""
    a = math.radians(alpha_deg)
    b_abs = math.asin((y - cfg.l1 * math.sin(a)) / cfg.l2)
    return math.degrees(b_abs - a if cfg.elbow == "relative" else b_abs)


@dataclass(frozen=True)
class Case:
    id: str
    cfg: ArmConfig
    alpha_deg: float
    beta_deg: float
    #: Every limit the pose breaks (box sides by name), in the controller's order.
    breaks: tuple[str, ...]

    @property
    def pose(self) -> tuple[float, float]:
        return math.radians(self.alpha_deg), math.radians(self.beta_deg)


CASES = [
    Case("abs-alpha-min", DESK_CFG, -1.0, 100.0, ("joints.alpha.min_deg",)),
    Case("abs-alpha-max", DESK_CFG, 182.0, 80.0, ("joints.alpha.max_deg",)),
    Case("abs-beta-min", DESK_CFG, 60.0, -33.0, ("joints.beta.min_deg",)),
    Case("abs-beta-max", DESK_CFG, 100.0, 213.0, ("joints.beta.max_deg",)),
    # The tip 1.7 cm below the floor, resting on the table.
    Case("abs-floor", DESK_CFG, 10.0, _floor_beta(DESK_CFG, 10.0, -0.017), ("workspace.floor_m",)),
    Case(
        "abs-alpha-min-and-floor",
        DESK_CFG,
        -2.0,
        -10.0,
        ("joints.alpha.min_deg", "workspace.floor_m"),
    ),
    Case("rel-alpha-min", RELATIVE_CFG, -2.0, 60.0, ("joints.alpha.min_deg",)),
    Case("rel-alpha-max", RELATIVE_CFG, 183.0, -60.0, ("joints.alpha.max_deg",)),
    Case("rel-beta-min", RELATIVE_CFG, 90.0, -153.0, ("joints.beta.min_deg",)),
    Case("rel-beta-max", RELATIVE_CFG, 60.0, 155.0, ("joints.beta.max_deg",)),
    Case(
        "rel-floor",
        RELATIVE_CFG,
        5.0,
        _floor_beta(RELATIVE_CFG, 5.0, -0.017),
        ("workspace.floor_m",),
    ),
    Case("link-angle-min", PARALLEL_CFG, 60.0, 75.0, ("arm.link_angle_min_deg",)),
    Case("link-angle-max", PARALLEL_CFG, 30.0, 195.0, ("arm.link_angle_max_deg",)),
    # The brief's SO-101: the elbow measured at -5 degrees, its soft limit at -10.
    Case(
        "so101-elbow",
        SO101_CFG,
        55.0,
        -5.0,
        ("joints.beta.max_deg", "arm.link_angle_max_deg"),
    ),
    Case("box-x-max", BOXED, 25.0, -30.0, ("workspace.box.x_max_m",)),
    Case("box-y-max", BOXED, 100.0, -30.0, ("workspace.box.y_max_m",)),
    Case("boxed-floor", BOXED, 40.0, -90.0, ("workspace.floor_m",)),
]
IDS = [c.id for c in CASES]


def inward(case: Case, ctl: JogController, speed: float = 0.05) -> tuple[float, float]:
    """A tip velocity toward the inside from the controller's pose: the sum of the
    directions that most directly mend each limit still broken."""
    cfg = case.cfg
    a, b = ctl.alpha, ctl.beta
    j = cfg.arm.jacobian(a, b)
    x, y = ctl.tip()
    vx = vy = 0.0
    for key in broken(cfg, a, b):
        if key.startswith("joints.") or key.startswith("arm.link_angle"):
            # Turn the joint that mends it (for the link angle: β, in either convention).
            col = 0 if key.startswith("joints.alpha") else 1
            sign = 1.0 if key.endswith("min_deg") else -1.0
            ux, uy = sign * j[0, col], sign * j[1, col]
        elif key == "workspace.floor_m":
            ux, uy = 0.0, 1.0
        else:  # a side of the box: toward its middle
            box = cfg.box
            assert box is not None
            ux, uy = 0.5 * (box.x_min + box.x_max) - x, 0.5 * (box.y_min + box.y_max) - y
        n = math.hypot(ux, uy)
        vx, vy = vx + ux / n, vy + uy / n
    n = math.hypot(vx, vy)
    return (speed * vx / n, speed * vy / n) if n > 0.0 else (0.0, 0.0)


def _controller(case: Case) -> JogController:
    return JogController(case.cfg, *case.pose)


# ---------------------------------------------------------------------- the cases
@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_the_case_breaks_what_it_says(case: Case) -> None:
    assert tuple(broken(case.cfg, *case.pose)) == case.breaks


# ---------------------------------------------------------------------- reporting
@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_the_broken_limit_is_reported_and_nothing_moves_without_a_command(case: Case) -> None:
    ctl = _controller(case)
    assert ctl.outside == reported_name(case.breaks[0])
    for _ in range(50):
        t = ctl.step(0.0, 0.0, case.cfg.dt)
        assert (t.alpha, t.beta) == case.pose  # exactly: no automatic motion
        assert (t.alpha_rate, t.beta_rate) == (0.0, 0.0)
        assert t.status == "at_limit" and t.limit == ctl.outside


def test_a_pose_inside_is_not_outside_and_keeps_the_configured_limits() -> None:
    for cfg in (DESK_CFG, RELATIVE_CFG, PARALLEL_CFG, SO101_CFG, BOXED):
        ctl = JogController(cfg, cfg.start["alpha"], cfg.start["beta"])
        assert ctl.outside is None
        assert ctl.broken() == [] and ctl.describe_broken() == []


def test_every_broken_limit_is_said_in_words() -> None:
    ctl = _controller(CASES[IDS.index("so101-elbow")])
    words = ctl.describe_broken()
    assert words == [
        "beta = -5.00° is above joints.beta.max_deg = -10.00°",
        "the link angle -5.00° is above arm.link_angle_max_deg = -10.00°",
    ]
    ctl = _controller(CASES[IDS.index("abs-floor")])
    assert ctl.describe_broken() == ["the tip is at y = -17.0 mm, below workspace.floor_m = 0.0 mm"]


# ---------------------------------------------------------------------- jogging back
@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_a_command_toward_the_inside_brings_the_pose_inside(case: Case) -> None:
    """At 5 cm/s toward the inside, the pose is inside within 1.5 s (all these poses are
    within 2 cm or 3° of their limits), stays within every limit on the way, and then
    is an ordinary arm: every invariant holds and a zero command brings it to rest."""
    cfg = case.cfg
    ctl = _controller(case)
    checker = OutsideChecker(ctl)
    ticks = 0
    while checker.check(ctl.step(*inward(case, ctl), cfg.dt), cfg.dt):
        ticks += 1
        assert ticks * cfg.dt <= 1.5, (ticks, excesses(cfg, ctl.alpha, ctl.beta))
    assert ctl.outside is None
    assert checker.accel_over == 0
    assert ctl.broken() == []
    v = inward(case, ctl)  # the last inward direction, a little further in
    for _ in range(20):
        checker.check(ctl.step(*v, cfg.dt), cfg.dt)
    for _ in range(2000):
        checker.check(ctl.step(0.0, 0.0, cfg.dt), cfg.dt)
        if ctl.at_rest():
            break
    assert ctl.at_rest()
    t = ctl.step(0.0, 0.0, cfg.dt)
    assert t.status == "stopped" and t.limit is None


velocity = st.floats(-0.4, 0.4, allow_nan=False)
segment = st.tuples(velocity, velocity, st.integers(1, 200))


@pytest.mark.parametrize("case", CASES, ids=IDS)
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(segments=st.lists(segment, min_size=3, max_size=10))
def test_random_streams_from_outside_never_make_it_worse(case: Case, segments: list) -> None:
    """Random commands from a pose outside: no broken limit's excess ever grows past the
    best it reached, no satisfied limit is broken, rates and the tip speed stay within
    their limits, the acceleration too except on a wall (widened or not) or at the tip
    speed limit, as inside; the telemetry names the broken limit until the pose is
    inside; and a zero command brings the arm to rest, then holds it."""
    cfg = case.cfg
    ctl = _controller(case)
    checker = OutsideChecker(ctl)
    for vx, vy, n in segments:
        for _ in range(n):
            checker.check(ctl.step(vx, vy, cfg.dt), cfg.dt)
    for _ in range(2000):
        checker.check(ctl.step(0.0, 0.0, cfg.dt), cfg.dt)
        if ctl.at_rest():
            break
    assert ctl.at_rest()
    pose = (ctl.alpha, ctl.beta)
    for _ in range(5):
        t = ctl.step(0.0, 0.0, cfg.dt)
        assert (t.alpha, t.beta) == pose


# ---------------------------------------------------------------------- through the loop
def _loop_from(case: Case) -> tuple[JogLoop, SimClock]:
    """A jog loop whose simulated servos report the case's pose on connect."""
    cfg = case.cfg
    clock = SimClock(cfg.rate_hz)
    a, b = case.pose
    rates = {name: 2.0 * j.max_rate for name, j in cfg.joints.items()}
    backend = SimBackend({"alpha": a, "beta": b}, rates, clock.now)
    return JogLoop(cfg, backend, clock), clock


@pytest.mark.parametrize("case_id", ["so101-elbow", "abs-floor", "box-x-max"])
def test_the_loop_warns_reports_and_lets_the_arm_be_jogged_back(
    case_id: str, caplog: pytest.LogCaptureFixture
) -> None:
    case = CASES[IDS.index(case_id)]
    cfg = case.cfg
    name = reported_name(case.breaks[0])
    loop, clock = _loop_from(case)
    with caplog.at_level(logging.WARNING, logger="armjog.control.loop"):
        loop.connect()
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and "outside its limits" in warnings[0]
    assert all(reported_name(key) in warnings[0] for key in case.breaks)

    # Nothing moves by itself, and every tick says which limit the pose breaks.
    before = loop.backend.targets()
    for _ in range(20):
        clock.sleep()
        t = loop.tick()
        assert t["status"] == "at_limit" and t["limit"] == name
    assert loop.backend.targets() == before

    # A jog held outward (scripted, so the watchdog leaves it) moves nothing outward.
    ctl = loop.controller
    assert ctl is not None
    vx, vy = inward(case, ctl)
    loop.jog(-vx, -vy, hold=True)
    worst = excesses(cfg, *case.pose)
    for _ in range(40):
        clock.sleep()
        t = loop.tick()
        assert t["status"] == "at_limit" and t["limit"] == name
        now = excesses(cfg, t["alpha"], t["beta"])
        assert all(now[k] <= max(worst[k], 0.0) + 2e-12 for k in now)

    # A live jog toward the inside, resent every tick: inside, then ordinary telemetry.
    ticks = []
    for _ in range(round(1.5 / cfg.dt)):
        loop.jog(*inward(case, ctl))
        clock.sleep()
        ticks.append(loop.tick())
        if ctl.outside is None:
            break
    assert ctl.outside is None, excesses(cfg, ctl.alpha, ctl.beta)
    assert all(t["limit"] == name for t in ticks[:-1])
    assert ticks[-1]["status"] != "at_limit" or ticks[-1]["limit"] != name
    assert broken(cfg, ticks[-1]["alpha"], ticks[-1]["beta"]) == []
    loop.stop()
    for _ in range(200):
        clock.sleep()
        t = loop.tick()
    assert t["status"] == "stopped" and t["limit"] is None


def test_the_watchdog_still_stops_an_arm_outside(caplog: pytest.LogCaptureFixture) -> None:
    """A live jog that goes stale while the pose is still outside: the arm decelerates
    to rest. The status says at_limit while the jog is live, then timeout (the
    watchdog's stop is news); the limit field names the limit throughout, since the pose
    is still out."""
    case = CASES[IDS.index("so101-elbow")]
    cfg = case.cfg
    loop, clock = _loop_from(case)
    loop.connect()
    ctl = loop.controller
    assert ctl is not None
    loop.jog(*inward(case, ctl, speed=0.005))  # once, never refreshed
    ticks = []
    for _ in range(100):
        clock.sleep()
        ticks.append(loop.tick())
    assert ticks[-1]["alpha_rate"] == 0.0 and ticks[-1]["beta_rate"] == 0.0
    assert ctl.outside is not None  # 0.1 s at 5 mm/s does not bring it in
    assert all(t["limit"] == ctl.outside for t in ticks)
    live = [t for t in ticks if t["status"] != "timeout"]
    assert live and all(t["status"] == "at_limit" for t in live)
    assert all(t["status"] == "timeout" for t in ticks[len(live) :])
    assert len(live) * cfg.dt <= cfg.command_timeout + 2 * cfg.dt
    moved = excesses(cfg, ctl.alpha, ctl.beta)["joints.beta.max_deg"]
    assert 0.0 < moved < excesses(cfg, *case.pose)["joints.beta.max_deg"]  # it came in a bit
