"""The jog loop (armjog.control.loop.JogLoop, on the real clock) driving each hardware
backend against its protocol peer, built from the shipped example configs: it keeps its
rate, starts from the measured pose, and survives a bus that goes silent — the fault is
reported in the telemetry and the loop reconnects by itself once the servos answer.
Timing bounds are loose (CI runs on 2 cores); the PCA9685 runs on the in-memory bus."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import pytest

from armjog.backends import registry
from armjog.config import load_config
from armjog.control.clock import RateLimiter
from armjog.control.loop import JogLoop
from peers.bus_servos import DynamixelPeer, FeetechPeer
from peers.firmata import FirmataPeer
from peers.i2c_pca9685 import FakeI2C, PCA9685Chip

EXAMPLES = Path(__file__).parents[1] / "examples"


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


def run(loop: JogLoop, seconds: float, vx: float = 0.02) -> list[dict]:
    seen: list[dict] = []
    loop.add_listener(seen.append)
    loop.start()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        loop.jog(vx, 0.0, hold=True)
        time.sleep(0.02)
    return seen


def check_rate(loop: JogLoop, seen: list[dict], seconds: float) -> None:
    expected = seconds * loop.config.rate_hz
    assert len(seen) >= 0.8 * expected, f"{len(seen)} ticks in {seconds} s, wanted ~{expected}"
    assert loop.clock.late_ticks <= 0.1 * len(seen)
    assert all(t["status"] != "fault" for t in seen)


@pytest.mark.parametrize("kind", ["feetech", "dynamixel"])
def test_bus_servos_rate_and_start_from_the_measured_pose(kind, tmp_path):
    if kind == "feetech":
        present = SO101_PRESENT
        peer, name = FeetechPeer(list(present), present), "so101_feetech.toml"
    else:
        present = {1: ticks_of(70, 1024), 2: ticks_of(-60, 2048)}
        peer, name = DynamixelPeer(list(present), present), "dynamixel_arm.toml"
    with peer:
        loop = example_loop(tmp_path, name, peer.path)
        loop.connect()
        assert loop.targets["alpha"] == pytest.approx(
            math.radians(70 if kind == "dynamixel" else 60), abs=0.002
        )
        seen = run(loop, 0.6)
        loop.shutdown()
        check_rate(loop, seen, 0.6)
        assert seen[-1]["x"] > seen[0]["x"]  # it jogged
        assert peer.bad_packets == 0


def test_bus_fault_is_reported_and_the_loop_reconnects(tmp_path, monkeypatch):
    """RECONNECT_INTERVAL_S is shortened so the test is quick (the loop's own constant)."""
    import armjog.control.loop as loop_module

    monkeypatch.setattr(loop_module, "RECONNECT_INTERVAL_S", 0.1)
    with FeetechPeer(list(SO101_PRESENT), SO101_PRESENT) as peer:
        loop = example_loop(tmp_path, "so101_feetech.toml", peer.path)
        seen = run(loop, 0.2)
        peer.silent = True
        seen += run_more(loop, 0.6)
        faults = [t for t in seen if t["status"] == "fault"]
        assert faults and "did not answer" in faults[-1]["fault"]
        peer.silent = False
        seen += run_more(loop, 0.8)
        loop.shutdown()
        assert seen[-1]["status"] != "fault", seen[-1]["fault"]
        assert seen[-1]["fault"] is None


def run_more(loop: JogLoop, seconds: float) -> list[dict]:
    seen: list[dict] = []
    loop.add_listener(seen.append)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        loop.jog(0.01, 0.0, hold=True)
        time.sleep(0.02)
    loop.remove_listener(seen.append)
    return seen


def test_firmata_rate_and_slow_start(tmp_path):
    with FirmataPeer() as peer:
        loop = example_loop(tmp_path, "desk_arm_firmata.toml", peer.path)
        seen = run(loop, 0.6)
        loop.shutdown()
        check_rate(loop, seen, 0.6)
        assert peer.wait_for(lambda: 9 in peer.pulses and 10 in peer.pulses)
        assert (tmp_path / "desk_arm_firmata.state.json").exists()


def test_pca9685_rate(tmp_path):
    chip = PCA9685Chip()
    bus = FakeI2C({0x40: chip})
    loop = example_loop(tmp_path, "desk_arm_pca9685.toml", None, i2c_factory=lambda: bus)
    seen = run(loop, 0.6)
    loop.shutdown()
    check_rate(loop, seen, 0.6)
    assert chip.pulse_us(0) is not None and chip.pulse_us(1) is not None
