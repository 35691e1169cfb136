"""The jog loop on the simulated clock: watchdog, stop, rejected commands, faults."""

from __future__ import annotations

import itertools
import logging
import math
import os
import threading
import time
from typing import Any

import numpy as np
import pytest

from armjog.backends.sim import SimBackend
from armjog.config import ArmConfig
from armjog.control import clock as clock_module
from armjog.control.clock import RateLimiter, SimClock
from armjog.control.controller import Tick
from armjog.control.loop import JogLoop
from armjog.errors import BackendError, BackendIOError, CommandError
from jog_support import DESK, InvariantChecker, config_from, run_ticks, sim_loop

CFG = config_from(DESK)


def make_loop(cfg=CFG, backend=None):
    clock = SimClock(cfg.rate_hz)
    loop = JogLoop(cfg, backend, clock) if backend is not None else sim_loop(cfg, clock)
    loop.connect()
    return loop, clock


def speed(t: dict) -> float:
    return math.hypot(t["alpha_rate"], t["beta_rate"])


def test_watchdog_decelerates_to_a_stop_within_the_limits() -> None:
    loop, clock = make_loop()
    loop.jog(0.05, 0.0)  # one live command, never refreshed
    ticks = run_ticks(loop, clock, 200)
    assert ticks[2]["status"] == "ok" and ticks[2]["cmd_vx"] == 0.05
    timed_out = [t for t in ticks if t["status"] == "timeout"]
    assert timed_out, "the watchdog never fired"
    first = ticks.index(timed_out[0])
    assert first * CFG.dt == pytest.approx(CFG.command_timeout, abs=2 * CFG.dt)
    assert ticks[-1]["alpha_rate"] == 0.0 and ticks[-1]["beta_rate"] == 0.0
    for a, b in itertools.pairwise(ticks):
        for key, joint in (("alpha_rate", "alpha"), ("beta_rate", "beta")):
            accel = abs(b[key] - a[key]) / CFG.dt
            assert accel <= CFG.joints[joint].max_accel * (1 + 1e-6)


def test_refreshed_commands_keep_moving() -> None:
    loop, clock = make_loop()
    x0 = loop.controller.tip()[0]
    for _ in range(100):  # 0.5 s, refreshed every 10 ms
        loop.jog(0.05, 0.0)
        ticks = run_ticks(loop, clock, 2)
    assert all(t["status"] == "ok" for t in ticks)
    assert ticks[-1]["x"] - x0 > 0.02


def test_stop_stops_within_one_tick_plus_the_deceleration() -> None:
    loop, clock = make_loop()
    for _ in range(60):
        loop.jog(0.1, 0.0)
        run_ticks(loop, clock, 1)
    assert speed(loop.telemetry) > 0
    tip_speed = math.hypot(*loop.controller.v)
    assert tip_speed > 0.05
    loop.stop()
    ticks = run_ticks(loop, clock, 200)
    assert ticks[0]["status"] == "stopped" and ticks[0]["cmd_vx"] == 0.0
    # Deceleration time bound: the tip speed over the tip acceleration, plus one tick.
    bound = tip_speed / loop.controller.a_tip + 2 * CFG.dt
    rest = next(i for i, t in enumerate(ticks) if speed(t) == 0.0)
    assert rest * CFG.dt <= bound + 1e-9


@pytest.mark.parametrize(
    ("vx", "vy", "match"),
    [
        (float("nan"), 0.0, "vx must be finite"),
        (0.0, float("inf"), "vy must be finite"),
        ("fast", 0.0, "vx must be a number"),
        (None, 0.0, "vx must be a number"),
        (True, 0.0, "vx must be a number"),
    ],
)
def test_malformed_commands_are_rejected_counted_and_stop(vx, vy, match) -> None:
    loop, clock = make_loop()
    for _ in range(40):
        loop.jog(0.05, 0.0)
        run_ticks(loop, clock, 1)
    with pytest.raises(CommandError, match=match):
        loop.jog(vx, vy)
    ticks = run_ticks(loop, clock, 150)
    assert ticks[0]["status"] == "rejected" and ticks[0]["rejected"] == 1
    assert ticks[0]["cmd_vx"] == 0.0
    assert speed(ticks[-1]) == 0.0
    assert loop.last_rejection and match.split()[0] in loop.last_rejection


def test_zero_command_leaves_targets_unchanged() -> None:
    loop, clock = make_loop()
    before = dict(loop.backend.targets())
    ticks = run_ticks(loop, clock, 50)
    assert all(t["status"] == "stopped" for t in ticks)
    assert loop.backend.targets() == before
    assert all(t["alpha"] == ticks[0]["alpha"] for t in ticks)


class FlakyBackend(SimBackend):
    """The simulated arm with a switchable I/O failure.

    A stand-in for a servo bus that stops answering: the real fault paths (a silent
    Feetech/Dynamixel bus, a pulled cable) are tested against protocol peers in
    test_backend_*.py; this one exercises the loop's reaction alone.
    """

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.failing = False

    def write_targets(self, targets_rad) -> None:
        if self.failing:
            raise BackendIOError("servo bus: no answer from id 2")
        super().write_targets(targets_rad)

    def connect(self) -> None:
        if self.failing:
            raise BackendIOError("servo bus: port is gone")
        super().connect()


def test_fault_stops_commanding_reports_and_reconnects() -> None:
    clock = SimClock(CFG.rate_hz)
    rates = {n: 2 * j.max_rate for n, j in CFG.joints.items()}
    backend = FlakyBackend(CFG.start, rates, clock.now)
    loop = JogLoop(CFG, backend, clock)
    loop.connect()
    for _ in range(40):
        loop.jog(0.05, 0.0)
        run_ticks(loop, clock, 1)
    backend.failing = True
    writes = backend.writes
    ticks = run_ticks(loop, clock, 100)
    assert ticks[0]["status"] == "fault" and "no answer" in ticks[0]["fault"]
    assert backend.writes == writes  # nothing more was commanded
    assert all(t["status"] == "fault" for t in ticks)
    ticks = run_ticks(loop, clock, round(3.5 / CFG.dt))  # three reconnects fail
    assert ticks[-1]["fault"] == (
        "servo bus: no answer from id 2 (reconnect failed: servo bus: port is gone)"
    )  # the first fault and the latest attempt, not one more copy per attempt
    backend.failing = False
    ticks = run_ticks(loop, clock, round(1.5 / CFG.dt))
    assert ticks[-1]["status"] == "stopped" and ticks[-1]["fault"] is None
    # The command was cancelled by the fault: the arm does not resume by itself.
    assert speed(ticks[-1]) == 0.0
    # It can be driven again.
    for _ in range(20):
        loop.jog(0.05, 0.0)
        t = run_ticks(loop, clock, 1)[0]
    assert t["status"] == "ok"


def _faulted_loop(backend_cls: type[SimBackend] = FlakyBackend) -> tuple[JogLoop, SimClock, Any]:
    clock = SimClock(CFG.rate_hz)
    rates = {n: 2 * j.max_rate for n, j in CFG.joints.items()}
    backend = backend_cls(CFG.start, rates, clock.now)
    loop = JogLoop(CFG, backend, clock)
    loop.connect()
    return loop, clock, backend


def test_a_jog_held_through_a_fault_does_not_restart_the_arm() -> None:
    """A page keeps sending jogs while the cable is out (the stick is still held): when
    the backend comes back, the arm stays stopped until the controls are released."""
    loop, clock, backend = _faulted_loop()
    backend.failing = True
    for _ in range(round(0.5 / CFG.dt)):
        loop.jog(0.05, 0.0)
        run_ticks(loop, clock, 1)
    backend.failing = False
    ticks = []
    for _ in range(round(1.5 / CFG.dt)):
        loop.jog(0.05, 0.0)
        ticks += run_ticks(loop, clock, 1)
    assert all(speed(t) == 0.0 for t in ticks)
    assert ticks[-1]["status"] == "fault" and "release the controls" in ticks[-1]["fault"]
    assert backend.connected  # it did reconnect; it only waits for the release
    loop.stop()
    t = run_ticks(loop, clock, 2)[-1]
    assert t["fault"] is None and t["status"] == "stopped"
    for _ in range(20):
        loop.jog(0.05, 0.0)
        t = run_ticks(loop, clock, 1)[0]
    assert t["status"] == "ok" and speed(t) > 0.0


class BuggyBackend(SimBackend):
    """The simulated arm whose driver raises an error no backend should (a stand-in for
    an SDK bug, e.g. an IndexError on a short reply): the loop must not die of it."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.buggy = False

    def write_targets(self, targets_rad: Any) -> None:
        if self.buggy:
            raise IndexError("list index out of range")
        super().write_targets(targets_rad)


def test_an_unexpected_error_in_a_tick_is_a_fault_not_a_dead_loop() -> None:
    loop, clock, backend = _faulted_loop(BuggyBackend)
    for _ in range(40):
        loop.jog(0.05, 0.0)
        run_ticks(loop, clock, 1)
    backend.buggy = True
    t = run_ticks(loop, clock, 1)[0]
    assert t["status"] == "fault" and t["alpha_rate"] == 0.0
    assert "internal error in the jog loop: IndexError: list index out of range" in t["fault"]
    assert loop.telemetry is t  # published: the page and the log see it
    backend.buggy = False
    ticks = run_ticks(loop, clock, round(1.5 / CFG.dt))
    assert ticks[-1]["fault"] is None and ticks[-1]["status"] == "stopped"


def test_the_loop_thread_survives_an_unexpected_error() -> None:
    clock = RateLimiter(CFG.rate_hz)
    rates = {n: 2 * j.max_rate for n, j in CFG.joints.items()}
    backend = BuggyBackend(CFG.start, rates, clock.now)
    loop = JogLoop(CFG, backend, clock)
    loop.start()
    try:
        backend.buggy = True
        deadline = time.monotonic() + 5
        while loop.telemetry.get("status") != "fault" and time.monotonic() < deadline:
            loop.jog(0.05, 0.0)
            time.sleep(0.01)
        assert loop.telemetry["status"] == "fault" and loop.running
    finally:
        loop.shutdown()


def test_shutdown_waits_for_a_tick_that_has_seen_its_stop() -> None:
    """The race CI once lost: shutdown posted its stop while a tick was running (here
    held inside a listener) with the arm already at rest, ended the thread after that
    tick, and the last telemetry was from before the stop (a fault waiting for a release
    stayed the last word). The last telemetry must answer the shutdown's stop."""
    loop = sim_loop(CFG, RateLimiter(CFG.rate_hz))
    in_tick, release = threading.Event(), threading.Event()

    def hold_one_tick(telemetry: dict) -> None:
        if not in_tick.is_set():
            in_tick.set()
            release.wait(5)

    loop.start()
    loop.add_listener(hold_one_tick)
    assert in_tick.wait(5)
    seq_before = loop._seq
    threading.Timer(0.3, release.set).start()
    loop.shutdown()
    assert not loop.running
    assert loop.telemetry["cmd_seq"] > seq_before, loop.telemetry


@pytest.mark.parametrize("clock_kind", ["sim", "real"])
def test_shutdown_of_a_loop_its_caller_ticks_brakes_to_rest(clock_kind: str) -> None:
    """armjog run and drive tick the loop in their own thread: shutdown then has no
    thread to wait for, and used to close the backend at once, the arm moving and the
    last telemetry mid-motion (a SIGTERM'd ``armjog run`` on a loaded machine logged
    0.2 rad/s last, its wall-clock ramp deadline passed). It ticks to rest."""
    clock = SimClock(CFG.rate_hz) if clock_kind == "sim" else RateLimiter(CFG.rate_hz)
    loop = sim_loop(CFG, clock)
    loop.connect()
    for _ in range(60):
        loop.jog(0.1, 0.0)
        clock.sleep()
        loop.tick()
    assert speed(loop.telemetry) > 0
    seen: list[dict] = []
    loop.add_listener(seen.append)
    loop.shutdown()
    assert seen, "shutdown did not tick"
    assert seen[-1]["status"] == "stopped" and speed(seen[-1]) == 0.0
    assert loop.at_rest() and not loop.backend.connected  # type: ignore[attr-defined]
    for a, b in itertools.pairwise(seen):  # braked within the limits, not cut off
        for key, joint in (("alpha_rate", "alpha"), ("beta_rate", "beta")):
            assert abs(b[key] - a[key]) / CFG.dt <= CFG.joints[joint].max_accel * (1 + 1e-6)
    ticked = len(seen)
    loop.shutdown()  # again: nothing more to do
    assert len(seen) == ticked


def test_invariants_hold_through_the_loop_with_the_simulated_servos() -> None:
    loop, clock = make_loop()
    checker = InvariantChecker(loop.controller, CFG)
    for i in range(3000):
        if i % 2 == 0:
            loop.jog(0.2 * math.cos(i / 300), -0.2 * abs(math.sin(i / 170)))
        clock.sleep()
        loop.tick()
        ctl = loop.controller
        tel = loop.telemetry
        checker.check(
            Tick(
                np.array((tel["alpha"], tel["beta"])),
                np.array((tel["alpha_rate"], tel["beta_rate"])),
                np.array((tel["x"], tel["y"])),
                np.array((tel["ref_x"], tel["ref_y"])),
                np.array((tel["cmd_vx"], tel["cmd_vy"])),
                tel["status"],
                tuple(tel["limits"]),
                tel["scale"],
                tel["accel_relaxed"],
            ),
            CFG.dt,
        )
        # The simulated servos follow the targets.
        pos = loop.backend.read_positions()
        assert abs(pos["alpha"] - ctl.alpha) < 0.05


def test_real_clock_thread_runs_and_shuts_down() -> None:
    loop = sim_loop(CFG, RateLimiter(CFG.rate_hz))
    seen = []
    loop.add_listener(seen.append)
    loop.start()
    try:
        deadline = time.monotonic() + 5
        while len(seen) < 20 and time.monotonic() < deadline:
            time.sleep(0.01)
        t_end = time.monotonic() + 0.3
        while time.monotonic() < t_end:
            loop.jog(0.05, 0.0)
            time.sleep(0.02)
    finally:
        loop.shutdown()
    assert len(seen) >= 20
    assert any(t["status"] == "ok" for t in seen)
    assert not any(th.name == "armjog-loop" and th.is_alive() for th in threading.enumerate())
    assert loop.telemetry["alpha_rate"] == 0.0 or loop.at_rest()


def _fifo_allowed() -> bool:
    """Whether this process may use SCHED_FIFO: tried in a throwaway thread."""
    result = []

    def probe() -> None:
        result.append(clock_module.set_realtime_priority(10) is None)

    thread = threading.Thread(target=probe)
    thread.start()
    thread.join()
    return result[0]


def _policy_seen_by_the_loop(
    cfg: ArmConfig, caplog: pytest.LogCaptureFixture
) -> tuple[JogLoop, set[int]]:
    loop = sim_loop(cfg, RateLimiter(cfg.rate_hz))
    policies: set[int] = set()
    loop.add_listener(lambda _t: policies.add(os.sched_getscheduler(0)))
    with caplog.at_level(logging.INFO, logger="armjog.control.loop"):
        loop.start()
        try:
            deadline = time.monotonic() + 5
            while not policies and time.monotonic() < deadline:
                time.sleep(0.01)
        finally:
            loop.shutdown()
    return loop, policies


@pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="SCHED_FIFO is Linux only")
def test_realtime_priority_puts_the_loop_thread_under_sched_fifo(
    caplog: pytest.LogCaptureFixture,
) -> None:
    """With control.realtime_priority the ticking thread (only) runs under SCHED_FIFO
    where the system allows it; where it does not, the loop says why and runs anyway."""
    cfg = config_from(control={"rate_hz": 200, "realtime_priority": 20})
    loop, policies = _policy_seen_by_the_loop(cfg, caplog)
    if _fifo_allowed():
        assert policies == {os.SCHED_FIFO} and loop.realtime == "SCHED_FIFO 20"
        assert "runs under SCHED_FIFO at priority 20" in caplog.text
    else:
        assert policies == {os.SCHED_OTHER} and loop.realtime == "normal"
        assert "control.realtime_priority = 20: not permitted" in caplog.text
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the caller's thread is untouched


def test_a_refused_realtime_priority_is_reported_and_the_loop_still_runs(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    """The refusal path, on a machine that would allow it: the system call is replaced
    by one that raises EPERM as an unprivileged user's would (a stand-in, said so)."""

    def refuse(*_args: object) -> None:
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse, raising=False)
    cfg = config_from(control={"rate_hz": 200, "realtime_priority": 20})
    loop, policies = _policy_seen_by_the_loop(cfg, caplog)
    assert policies and loop.realtime == "normal"
    assert "not permitted: SCHED_FIFO needs root, the CAP_SYS_NICE capability" in caplog.text
    assert "the loop runs at normal priority" in caplog.text


def test_no_realtime_priority_on_the_simulated_clock() -> None:
    cfg = config_from(control={"realtime_priority": 20})
    loop, _ = make_loop(cfg)
    loop.enter_realtime()
    assert loop.realtime == "normal"
    if hasattr(os, "sched_getscheduler"):
        assert os.sched_getscheduler(0) == os.SCHED_OTHER


def test_at_rest_after_the_watchdog_and_a_single_owner_thread() -> None:
    loop, clock = make_loop()
    loop.jog(0.05, 0.0)
    run_ticks(loop, clock, 300)
    assert loop.telemetry["status"] == "timeout"
    assert loop.at_rest()  # the stale jog counts as nothing
    live = sim_loop(CFG, RateLimiter(CFG.rate_hz))
    live.start()
    try:
        assert live.running
        with pytest.raises(BackendError, match="already running"):
            live.start()
    finally:
        live.shutdown()
    assert not live.running
