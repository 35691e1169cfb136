"""The jog loop (armjog.control.loop.JogLoop, on the real clock) driving each hardware
backend against its protocol peer, built from the shipped example configs: it keeps its
rate, starts from the measured pose, and survives a bus that goes silent — the fault is
reported in the telemetry and the loop reconnects by itself once the servos answer.
Timing bounds are loose (CI runs on 2 cores), and leave out the time a loaded machine
kept the loop's or the peer's thread waiting for a CPU (peers.machine); the PCA9685
runs on the in-memory bus."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import pytest

from armjog.backends import feetech, registry
from armjog.backends.calibration import read_calibration
from armjog.config import load_config
from armjog.control.clock import RateLimiter
from armjog.control.loop import JogLoop
from armjog.errors import ConfigError
from peers.bus_servos import DynamixelPeer, FeetechPeer
from peers.configs import COUPLED_JOINTS, write_config
from peers.firmata import FirmataPeer
from peers.i2c_pca9685 import FakeI2C, PCA9685Chip
from peers.machine import TickRecorder, patient_sdks, process_thread_ids

EXAMPLES = Path(__file__).parents[1] / "examples"


@pytest.fixture(autouse=True)
def _patient_sdks(monkeypatch):
    patient_sdks(monkeypatch)


def example(tmp_path: Path, name: str, port: str | None) -> Path:
    text = (EXAMPLES / name).read_text(encoding="utf-8")
    if port is not None:
        lines = [
            f'port = "{port}"' if line.startswith("port = ") else line for line in text.splitlines()
        ]
        text = "\n".join(lines) + "\n"
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def ticks_of(deg: float, zero: float, direction: int = 1) -> int:
    return round(zero + direction * 4096 / 360 * deg)


#: The SO-101 example's servos, by id, at its start pose (alpha 60°, beta -90°), the
#: gripper at 10° and the rest at their zeros, ticks.
SO101_PRESENT = {
    2: ticks_of(60, 1024),
    3: ticks_of(-90, 2048),
    1: 2048,
    4: 2048,
    6: ticks_of(10, 2048),
}


def example_loop(tmp_path: Path, name: str, port: str | None, **options: Any) -> JogLoop:
    """A jog loop on the real clock, on the backend of an example config."""
    cfg = load_config(example(tmp_path, name, port))
    clock = RateLimiter(cfg.rate_hz)
    return JogLoop(cfg, registry.make_backend(cfg, clock.now, **options), clock)


def run(loop: JogLoop, seconds: float, vx: float = 0.02, peer: Any = None) -> TickRecorder:
    """Connect (outside the measured time), then jog for ``seconds`` on the loop's thread,
    recording every tick and the waits for a CPU of the loop's thread and every other
    thread of this process: the ``peer``'s, and this one, which jogs. Any of them that
    waits for a CPU while it holds the GIL holds up the loop's thread too (a loaded
    machine left 11 late ticks of 70 unexcused when only the loop's and the peer's
    waits counted)."""
    if loop.controller is None:
        loop.connect()
    others = set(process_thread_ids()) | set(() if peer is None else peer.thread_ids)
    recorder = TickRecorder(sorted(others))
    loop.add_listener(recorder)
    loop.start()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        loop.jog(vx, 0.0, hold=True)
        time.sleep(0.02)
    return recorder


def check_rate(loop: JogLoop, recorder: TickRecorder) -> None:
    """At least 80 % of the ticks due between the first and the last one, and at most
    10 % of them late, leaving out what the machine took: the time the threads waited
    for a CPU, and the late ticks after such a wait of half a period or more. (On an idle
    machine nothing is left out; on a loaded one the CPU time per tick still has to fit.)"""
    seen = recorder.seen
    span = seen[-1]["t"] - seen[0]["t"]
    waited = sum(recorder.waits[1:])
    expected = max(0.0, span - waited) * loop.config.rate_hz + 1
    assert len(seen) >= 0.8 * expected, (
        f"{len(seen)} ticks in {span:.3f} s (threads waited {waited:.3f} s for a CPU), "
        f"wanted ~{expected:.0f}"
    )
    late = recorder.late_ticks_not_excused(loop.clock.late_after * loop.dt)
    assert late <= 0.1 * len(seen), (
        f"{late} of {len(seen)} ticks late without a wait for a CPU "
        f"({loop.clock.late_ticks} late in all)"
    )
    assert all(t["status"] != "fault" for t in seen)
    # what no load excuses: the loop thread's own CPU time (the clock's final spin, the
    # tick, the backend's I/O) fits in half a period
    cpu_per_tick = (recorder.cpu[-1] - recorder.cpu[0]) / max(1, len(seen) - 1)
    assert cpu_per_tick <= 0.5 * loop.dt, f"{cpu_per_tick * 1e3:.2f} ms of CPU per tick"


@pytest.mark.parametrize("kind", ["feetech", "dynamixel"])
def test_bus_servos_rate_and_start_from_the_measured_pose(kind, tmp_path):
    if kind == "feetech":
        present = SO101_PRESENT
        peer, name = FeetechPeer(list(present), present), "so101_planar_feetech.toml"
    else:
        present = {1: ticks_of(70, 1024), 2: ticks_of(-60, 2048)}
        peer, name = DynamixelPeer(list(present), present), "dynamixel_arm.toml"
    with peer:
        loop = example_loop(tmp_path, name, peer.path)
        loop.connect()
        assert loop.targets["alpha"] == pytest.approx(
            math.radians(70 if kind == "dynamixel" else 60), abs=0.002
        )
        recorder = run(loop, 0.6, peer=peer)
        loop.shutdown()
        check_rate(loop, recorder)
        seen = recorder.seen
        assert seen[-1]["x"] > seen[0]["x"]  # it jogged
        assert peer.bad_packets == 0


def test_bus_fault_is_reported_and_the_loop_reconnects(tmp_path, monkeypatch):
    """RECONNECT_INTERVAL_S is shortened so the test is quick (the loop's own constant).
    Each phase jogs until what it waits for is seen (a generous deadline, not a fixed
    time: a loaded machine may take longer to time out a read or to reconnect)."""
    import armjog.control.loop as loop_module

    monkeypatch.setattr(loop_module, "RECONNECT_INTERVAL_S", 0.1)
    with FeetechPeer(list(SO101_PRESENT), SO101_PRESENT) as peer:
        loop = example_loop(tmp_path, "so101_planar_feetech.toml", peer.path)
        recorder = run(loop, 0.2)
        assert recorder.seen[-1]["status"] != "fault"
        peer.silent = True
        faults = jog_until(loop, lambda t: t["status"] == "fault")
        assert "did not answer" in faults[-1]["fault"]
        peer.silent = False
        # reconnected: jogging again, or (a jog posted since the fault) waiting for a release
        jog_until(loop, lambda t: t["fault"] in (None, loop_module.RELEASE_TO_RESUME))
        loop.shutdown()  # its stop releases the controls
        assert recorder.seen[-1]["status"] != "fault", recorder.seen[-1]["fault"]
        assert recorder.seen[-1]["fault"] is None


def test_torque_off_after_a_servo_fault_in_the_loop(tmp_path, monkeypatch):
    """The review's case: on_stop = "torque_off", a servo reports overload while the bus
    still answers. The loop's stop after the fault finds the backend closed; the backend
    has released every servo itself, and they stay released through shutdown."""
    import armjog.control.loop as loop_module

    monkeypatch.setattr(loop_module, "RECONNECT_INTERVAL_S", 0.1)
    with FeetechPeer(list(SO101_PRESENT), SO101_PRESENT) as peer:
        path = example(tmp_path, "so101_planar_feetech.toml", peer.path)
        text = path.read_text(encoding="utf-8").replace(
            'on_stop = "hold"', 'on_stop = "torque_off"'
        )
        path.write_text(text, encoding="utf-8")
        cfg = load_config(path)
        clock = RateLimiter(cfg.rate_hz)
        loop = JogLoop(cfg, registry.make_backend(cfg, clock.now), clock)
        run(loop, 0.1)
        # (a sync write has no reply: wait until the peer has seen connect's torque on)
        assert peer.wait_for(lambda: all(peer.torque(sid) == 1 for sid in SO101_PRESENT))
        peer.errors[3] = 32  # the elbow: overload
        faults = jog_until(loop, lambda t: t["status"] == "fault")
        assert "overload" in faults[-1]["fault"]
        assert "torque off on every servo" in faults[-1]["fault"]
        loop.shutdown()
        with peer.lock:
            assert {sid: peer.torque(sid) for sid in SO101_PRESENT} == dict.fromkeys(
                SO101_PRESENT, 0
            )


def torque_off_loop(tmp_path: Path, peer: FeetechPeer) -> JogLoop:
    """The SO-101 example on ``peer`` with on_stop = "torque_off"."""
    path = example(tmp_path, "so101_planar_feetech.toml", peer.path)
    text = path.read_text(encoding="utf-8").replace('on_stop = "hold"', 'on_stop = "torque_off"')
    path.write_text(text, encoding="utf-8")
    cfg = load_config(path)
    clock = RateLimiter(cfg.rate_hz)
    return JogLoop(cfg, registry.make_backend(cfg, clock.now), clock)


def test_after_a_torque_off_fault_a_reconnect_leaves_the_arm_limp(tmp_path, monkeypatch):
    """on_stop = "torque_off": the fault released the servos, and a stopped arm is limp.
    The reconnect used to enable torque at the present pose, stiffening the arm while
    nothing was commanded. Now it stays limp (the telemetry following a hand that moves
    it) until a jog, which takes the servos again from where the hand left them."""
    import armjog.control.loop as loop_module

    monkeypatch.setattr(loop_module, "RECONNECT_INTERVAL_S", 0.1)
    with FeetechPeer(list(SO101_PRESENT), SO101_PRESENT) as peer:
        loop = torque_off_loop(tmp_path, peer)
        run(loop, 0.1)
        peer.errors[3] = 32  # the elbow: overload
        jog_until(loop, lambda t: t["status"] == "fault")
        with peer.lock:
            assert {sid: peer.torque(sid) for sid in SO101_PRESENT} == dict.fromkeys(
                SO101_PRESENT, 0
            )
        del peer.errors[3]  # cooled down
        loop.stop()  # the controls let go: nothing is commanded
        back = jog_until(loop, lambda t: t["fault"] is None and t["backend"]["connected"], v=(0, 0))
        start = back[-1]["tick"]
        ticks = jog_until(loop, lambda t: t["tick"] >= start + 30, v=(0.0, 0.0))
        assert all(t["status"] == "stopped" and t["fault"] is None for t in ticks[-30:])
        with peer.lock:  # thirty ticks after the reconnect, still limp
            assert {sid: peer.torque(sid) for sid in SO101_PRESENT} == dict.fromkeys(
                SO101_PRESENT, 0
            )
            peer.set_present(2, ticks_of(70, 1024))  # the shoulder, moved by hand
        followed = jog_until(
            loop,
            lambda t: abs(t["alpha"] - math.radians(70)) < 0.002,
            v=(0.0, 0.0),
        )
        assert followed[-1]["status"] == "stopped"
        with peer.lock:
            assert peer.torque(2) == 0
        moving = jog_until(loop, lambda t: t["status"] in ("ok", "scaled"), v=(0.005, 0.0))
        assert abs(moving[-1]["alpha"] - math.radians(70)) < math.radians(1)  # no jump back
        # (sync writes have no reply: wait until the peer has them)
        assert peer.wait_for(lambda: all(peer.torque(sid) == 1 for sid in SO101_PRESENT))
        with peer.lock:
            assert abs(peer.goal(2) - ticks_of(70, 1024)) <= ticks_of(1, 0)
        loop.shutdown()
        with peer.lock:  # and the shutdown releases them again
            assert {sid: peer.torque(sid) for sid in SO101_PRESENT} == dict.fromkeys(
                SO101_PRESENT, 0
            )


def test_a_coupled_motor_past_its_range_is_refused_before_connecting(tmp_path):
    """The review's case below: the backend is not built on such a file (the peer sees no
    byte); the error names the file and the link-angle limits to set."""
    with FeetechPeer([1, 2], {1: 1706, 2: 2730}) as peer:
        path = write_config(tmp_path, COUPLED_JOINTS, f'kind = "feetech"\nport = "{peer.path}"')
        cfg = load_config(path)
        with pytest.raises(ConfigError) as err:
            registry.make_backend(cfg, RateLimiter(cfg.rate_hz).now)
        assert str(err.value).startswith(f"{path}: ")
        keys = [key for key, _ in err.value.problems]
        assert keys == ["arm.link_angle_min_deg", "arm.link_angle_max_deg"], keys
        assert peer.received == bytearray()  # nothing was sent


def test_a_coupled_motor_is_kept_inside_its_range_by_the_controller(tmp_path):
    """With the backend built past the registry's check (as a program building it by
    hand could): an elbow motor turning beta - alpha over 1000..3000 ticks and no
    link-angle limits. The motor's calibrated range is one of the controller's limits
    (the backend's motor_ranges): folding the arm, the tip stops where the motor reaches
    the end of its range, the telemetry names the key, the goals never leave the range,
    and the model's pose is the servos'."""
    k = 4096 / 360
    present = {1: round(1024 + 60 * k), 2: round(2048 + 60 * k)}  # the start pose 60, 120
    with FeetechPeer(list(present), present) as peer:
        path = write_config(tmp_path, COUPLED_JOINTS, f'kind = "feetech"\nport = "{peer.path}"')
        cfg = load_config(path)
        clock = RateLimiter(cfg.rate_hz)
        calibration, problems = read_calibration(cfg.joints, "ticks", cfg.elbow)
        assert calibration is not None and not problems
        loop = JogLoop(cfg, feetech.from_config(cfg, clock.now, calibration), clock)
        run(loop, 0.1, vx=0.0)
        ticks = jog_until(loop, lambda t: "joints.beta.raw_max" in t["limits"], v=(0.0, -0.05))
        t_end = ticks[-1]["t"] + 0.5  # then pushing on into the end of its range
        ticks += jog_until(loop, lambda t: t["t"] >= t_end, v=(0.0, -0.05))
        assert all(t["fault"] is None for t in ticks)
        last = ticks[-1]
        loop.shutdown()
        with peer.lock:
            alpha = (peer.goal(1) - 1024) / k
            beta = alpha + (peer.goal(2) - 2048) / k
            assert peer.goal(2) <= 3000
        one_tick = 1 / k
        assert alpha == pytest.approx(math.degrees(last["joints"]["alpha"]), abs=one_tick)
        assert beta == pytest.approx(math.degrees(last["joints"]["beta"]), abs=2 * one_tick)


def jog_until(
    loop: JogLoop, done: Any, timeout_s: float = 10.0, v: tuple[float, float] = (0.01, 0.0)
) -> list[dict]:
    """Hold a jog at ``v`` until a tick's telemetry satisfies ``done``; the ticks until then."""
    seen: list[dict] = []
    loop.add_listener(seen.append)
    try:
        end = time.monotonic() + timeout_s
        while not any(done(t) for t in list(seen)):
            assert time.monotonic() < end, f"not seen within {timeout_s} s: {seen[-1:]}"
            loop.jog(*v, hold=True)
            time.sleep(0.02)
    finally:
        loop.remove_listener(seen.append)
    return seen


def test_firmata_rate_and_slow_start(tmp_path):
    with FirmataPeer() as peer:
        loop = example_loop(tmp_path, "desk_arm_firmata.toml", peer.path)
        recorder = run(loop, 0.6, peer=peer)
        loop.shutdown()
        check_rate(loop, recorder)
        assert peer.wait_for(lambda: 9 in peer.pulses and 10 in peer.pulses)
        assert (tmp_path / "desk_arm_firmata.state.json").exists()


def test_pca9685_rate(tmp_path):
    chip = PCA9685Chip()
    bus = FakeI2C({0x40: chip})
    loop = example_loop(tmp_path, "desk_arm_pca9685.toml", None, i2c_factory=lambda: bus)
    recorder = run(loop, 0.6)
    loop.shutdown()
    check_rate(loop, recorder)
    assert chip.pulse_us(0) is not None and chip.pulse_us(1) is not None
