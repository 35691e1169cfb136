"""Which status a tick's telemetry shows when the command's state and the motion's
differ. An arm outside its limits (here its elbow powered up at 215 deg, 5 past
joints.beta.max_deg) is at_limit on every tick until it is back inside; the watchdog
stopping it, or a refused command, must still be visible ("timeout", "rejected"), with
the limit field still naming the broken limit. A plain stop gives way to at_limit."""

from __future__ import annotations

import math

from armjog.backends.sim import SimBackend
from armjog.control.clock import SimClock
from armjog.control.loop import JogLoop
from armjog.errors import CommandError
from jog_support import DESK, config_from, run_ticks, sim_loop

CFG = config_from(DESK)
LIMIT = "joints.beta.max_deg"
#: Where β's turning down takes the tip at β = 215 deg (d tip / d β, reversed), m/s.
INWARD = (0.02 * math.sin(math.radians(215)), -0.02 * math.cos(math.radians(215)))


def outside_loop() -> tuple[JogLoop, SimClock]:
    clock = SimClock(CFG.rate_hz)
    rates = {name: 2.0 * j.max_rate for name, j in CFG.joints.items()}
    pose = {"alpha": math.radians(60.0), "beta": math.radians(215.0)}
    loop = JogLoop(CFG, SimBackend(pose, rates, clock.now), clock)
    loop.connect()
    assert loop.controller is not None and loop.controller.outside == LIMIT
    return loop, clock


def test_outside_the_limits_a_stop_shows_the_limit() -> None:
    loop, clock = outside_loop()
    assert all(
        t["status"] == "at_limit" and t["limit"] == LIMIT for t in run_ticks(loop, clock, 10)
    )
    loop.stop()
    assert all(
        t["status"] == "at_limit" and t["limit"] == LIMIT for t in run_ticks(loop, clock, 10)
    )


def test_outside_the_limits_the_watchdog_is_still_seen() -> None:
    """A live jog inward, never refreshed: it moves the elbow in a little, then the
    watchdog stops it. Before the fix every tick said at_limit, the timeout unseen."""
    loop, clock = outside_loop()
    loop.jog(*INWARD)
    seen = run_ticks(loop, clock, round(0.5 / CFG.dt))
    live = [t for t in seen if t["status"] != "timeout"]
    stale = seen[len(live) :]
    assert live and all(t["status"] == "at_limit" and t["limit"] == LIMIT for t in live)
    assert len(live) * CFG.dt <= CFG.command_timeout + 2 * CFG.dt
    assert stale and all(t["status"] == "timeout" and t["limit"] == LIMIT for t in stale)
    assert stale[-1]["alpha_rate"] == 0.0 and stale[-1]["beta_rate"] == 0.0
    assert math.radians(210.0) < stale[-1]["beta"] < math.radians(215.0)  # it came in a bit
    assert loop.controller is not None and loop.controller.outside == LIMIT


def test_outside_the_limits_a_rejected_command_is_still_seen() -> None:
    loop, clock = outside_loop()
    loop.jog(*INWARD, hold=True)
    run_ticks(loop, clock, 5)
    try:
        loop.jog(float("nan"), 0.0)
    except CommandError:
        pass
    else:  # pragma: no cover - the loop must refuse it
        raise AssertionError("a NaN velocity was accepted")
    seen = run_ticks(loop, clock, 60)
    assert all(t["status"] == "rejected" and t["limit"] == LIMIT for t in seen)
    assert seen[-1]["rejected"] == 1
    assert seen[-1]["alpha_rate"] == 0.0 and seen[-1]["beta_rate"] == 0.0


def test_inside_the_limits_the_watchdog_wins_over_a_wall_too() -> None:
    """Jogged into the floor and held there by a live jog that goes stale: the ticks
    after the watchdog fires say timeout, not at_limit, while the arm brakes."""
    loop, clock = sim_loop(CFG, SimClock(CFG.rate_hz)), None
    clock = loop.clock
    assert isinstance(clock, SimClock)
    loop.connect()
    walled = []
    for _ in range(round(3.0 / CFG.dt)):
        loop.jog(0.0, -0.25)
        walled = run_ticks(loop, clock, 1)
        if walled[0]["status"] == "at_limit":
            break
    assert walled[0]["status"] == "at_limit", walled[0]
    seen = run_ticks(loop, clock, round(0.5 / CFG.dt))
    assert seen[-1]["status"] == "timeout"
    assert "at_limit" not in {t["status"] for t in seen[round(CFG.command_timeout / CFG.dt) + 2 :]}
