"""The Firmata backend against a StandardFirmata peer on a pty: what goes over the wire
(servo configuration, pulse widths in µs), the slow start, clamping, torque off, and
faults: a board that stops answering, a pulled cable, a reconnect."""

from __future__ import annotations

import itertools
import json
import math
import time

import pytest

from armjog.backends import registry
from armjog.backends.calibration import Calibration, JointCalibration
from armjog.backends.firmata import (
    FirmataBackend,
    board_limit_us,
    config_limit_us,
    pulse_message,
    servo_config_message,
)
from armjog.backends.pose_state import PoseStateFile
from armjog.errors import BackendIOError
from peers.configs import PWM_JOINTS, ManualClock, config, reconnect, write_until_fault
from peers.firmata import FirmataPeer, servo_limit

K_US = 2000 / 180 * 180 / math.pi  # µs per rad


def calibration() -> Calibration:
    return Calibration(
        {
            "alpha": JointCalibration("alpha", 500, K_US, 1, 600, 2400),
            "beta": JointCalibration("beta", 2500, K_US, -1, 700, 2300),
            "wrist": JointCalibration("wrist", 1500, K_US, 1, 1000, 2000),
        }
    )


PINS = {"alpha": 9, "beta": 10, "wrist": 20}


@pytest.fixture
def peer():
    with FirmataPeer() as p:
        yield p


def make(peer, clock=time.monotonic, **kw) -> FirmataBackend:
    kw.setdefault("connect_timeout_s", 2.0)
    return FirmataBackend(peer.path, PINS, calibration(), clock, **kw)


def test_message_encoding_follows_the_protocol():
    # SERVO_CONFIG: F0 70 pin minLSB minMSB maxLSB maxMSB F7, 7 bits per byte
    assert servo_config_message(9, 544, 2400) == bytes(
        [0xF0, 0x70, 9, 0x20, 0x04, 0x60, 0x12, 0xF7]
    )
    # analog message E0|pin LSB MSB; extended analog past pin 15
    assert pulse_message(9, 1500) == bytes([0xE9, 1500 & 0x7F, 1500 >> 7])
    assert pulse_message(20, 1500) == bytes([0xF0, 0x6F, 20, 1500 & 0x7F, 1500 >> 7, 0, 0xF7])


def test_connect_sends_nothing_that_moves(peer):
    backend = make(peer)
    backend.connect()
    assert backend.firmata_version == (2, 5)
    time.sleep(0.05)
    with peer.lock:
        assert [e for e in peer.events if e[0] != "version_query"] == []
    backend.close()


def test_pulse_widths_in_microseconds(peer):
    backend = make(peer)
    backend.connect()
    backend.write_targets({"alpha": math.radians(90), "beta": math.radians(45), "wrist": 0.05})
    assert peer.wait_for(lambda: len(peer.pulses) == 3)
    with peer.lock:
        configs = {e[1]: (e[2], e[3]) for e in peer.events if e[0] == "servo_config"}
        pulses = dict(peer.pulses)
    # the Servo library's config range: min within 36..1052, max within 1892..2908
    assert configs == {9: (600, 2400), 10: (700, 2300), 20: (1000, 2000)}
    assert pulses[9] == 1500  # 500 + 90 · 11.11
    assert pulses[10] == 2000  # 2500 - 45 · 11.11
    assert pulses[20] == round(1500 + 0.05 * K_US)  # pin 20: extended analog
    assert backend.status()["jumped"] == ["alpha", "beta", "wrist"]  # the pose was unknown
    backend.close()


def test_only_changed_pulses_are_sent_and_targets_are_clamped(peer):
    backend = make(peer)
    backend.connect()
    backend.write_targets({"alpha": math.radians(90), "beta": math.radians(45), "wrist": 0.0})
    backend.write_targets({"alpha": math.radians(171.5)})  # 0.5 deg beyond the range
    assert peer.wait_for(lambda: peer.pulses.get(9) == 2400)
    assert backend.status()["clamped"] == ["alpha"]
    with peer.lock:
        pulses_10 = [e for e in peer.events if e[:2] == ("pulse", 10)]
    assert len(pulses_10) == 1  # beta did not change: not resent
    backend.close()


def test_slow_start_from_the_remembered_pose(peer, tmp_path):
    """The state file says where the servos were; the start ramps from there at
    startup_speed_dps (a manual clock makes the steps exact)."""
    state = PoseStateFile(tmp_path / "s.json", {n: f"pin {p}" for n, p in PINS.items()})
    state.save({"alpha": 1000.0, "beta": 2000.0, "wrist": 1500.0}, force=True)
    clock = ManualClock()
    backend = make(peer, clock, startup_speed_dps=20.0, state=state)
    backend.connect()
    targets = {"alpha": math.radians(90), "beta": math.radians(45), "wrist": 0.0}
    sent = []
    for _ in range(400):
        backend.write_targets(targets)
        sent.append(backend.sent_units()["alpha"])
        clock.t += 0.01
    max_step = 20.0 * 2000 / 180 * 0.01  # µs per 10 ms at 20 deg/s
    steps = [b - a for a, b in itertools.pairwise(sent)]
    assert sent[0] == pytest.approx(1000.0)  # no jump at the start
    assert max(steps) <= max_step + 1e-9
    assert sent[-1] == pytest.approx(1500.0)  # and it gets there
    assert backend.status()["startup_ramp"] is False
    assert backend.status()["jumped"] == []
    assert peer.wait_for(lambda: peer.pulses.get(9) == 1500)
    backend.close()
    assert state.load()["alpha"] == pytest.approx(1500.0)


def test_a_rewired_pin_is_not_trusted(tmp_path):
    state = PoseStateFile(tmp_path / "s.json", {"alpha": "pin 9"})
    state.save({"alpha": 1000.0}, force=True)
    assert PoseStateFile(tmp_path / "s.json", {"alpha": "pin 3"}).load() == {}


def test_torque_off_detaches_the_servos(peer):
    backend = make(peer, on_stop="torque_off")
    backend.connect()
    backend.write_targets({"alpha": 1.0, "beta": 1.0, "wrist": 0.0})
    backend.stop()
    assert peer.wait_for(lambda: peer.pulses == {} and peer.modes.get(9) == 1)
    with peer.lock:
        assert ("digital", 9, 0) in peer.events
    backend.close()


def test_a_board_that_stops_answering_is_a_fault_and_reconnect_works(peer):
    backend = make(peer, io_timeout_s=0.2, heartbeat_s=0.02)
    backend.connect()
    targets = {"alpha": 1.0, "beta": 1.0, "wrist": 0.0}
    backend.write_targets(targets)
    assert peer.wait_for(lambda: len(peer.pulses) == 3)
    peer.silent = True
    write_until_fault(backend, targets, "stopped answering")
    assert backend.status()["connected"] is False
    with pytest.raises(BackendIOError, match="not connected"):
        backend.write_targets(targets)
    peer.silent = False
    with peer.lock:
        peer.events.clear()
    reconnect(backend)  # on the backend's own thread (the loop's goes on ticking)
    backend.write_targets(targets)  # servos are configured again, from the last pulses
    assert peer.wait_for(lambda: sum(e[0] == "servo_config" for e in peer.events) == 3)
    assert backend.status()["jumped"] == ["alpha", "beta", "wrist"]  # only the first start
    backend.close()


def test_torque_off_after_the_board_stops_answering(peer):
    """The port still takes writes: the servos are detached before it is closed, and the
    message says this cannot be confirmed (the board does not answer)."""
    backend = make(peer, io_timeout_s=0.2, heartbeat_s=0.02, on_stop="torque_off")
    backend.connect()
    targets = {"alpha": 1.0, "beta": 1.0, "wrist": 0.0}
    backend.write_targets(targets)
    assert peer.wait_for(lambda: len(peer.pulses) == 3)
    peer.answers = False
    write_until_fault(backend, targets, r"stopped answering.*detached.*cannot be confirmed")
    assert peer.wait_for(lambda: peer.pulses == {} and peer.modes.get(20) == 1)
    backend.stop()
    backend.close()


def test_a_pulled_cable_is_a_fault(peer):
    backend = make(peer)
    backend.connect()
    backend.write_targets({"alpha": 1.0, "beta": 1.0, "wrist": 0.0})
    peer.unplug()
    with pytest.raises(BackendIOError):
        for _ in range(50):
            backend.write_targets({"alpha": 1.1})
            backend.write_targets({"alpha": 1.0})
            time.sleep(0.01)
    backend.close()
    backend.close()  # safe twice


def test_no_board_on_the_port():
    with FirmataPeer() as silent:
        silent.silent = True
        backend = FirmataBackend(
            silent.path, PINS, calibration(), time.monotonic, connect_timeout_s=0.3
        )
        with pytest.raises(BackendIOError, match="StandardFirmata"):
            backend.connect()
    backend = FirmataBackend("/nonexistent/tty", PINS, calibration(), time.monotonic)
    with pytest.raises(BackendIOError, match="cannot open"):
        backend.connect()


def test_built_from_a_config(peer, tmp_path):
    cfg = config(
        tmp_path,
        PWM_JOINTS.format(alpha_addr="pin = 9", beta_addr="pin = 10"),
        f'kind = "firmata"\nport = "{peer.path}"\nstate_file = "arm.state.json"',
    )
    backend = registry.make_backend(cfg, time.monotonic)
    backend.connect()
    backend.write_targets(dict(cfg.start))
    assert peer.wait_for(lambda: len(peer.pulses) == 2)
    assert peer.pulses[9] == round(500 + 60 * 11.1111)
    backend.close()
    assert (tmp_path / "arm.state.json").exists()


def test_servo_config_on_the_4_us_grid_keeps_the_calibrated_ends(peer):
    """StandardFirmata's Servo library keeps SERVO_CONFIG limits in 4 µs steps (2450
    becomes 2448, 550 becomes 548) and clamps every pulse into them: the limits sent are
    on that grid just outside the calibrated range, so both calibrated ends are reached
    (the peer clamps as the library does)."""
    cal = Calibration({"alpha": JointCalibration("alpha", 500, K_US, 1, 550, 2450)})
    backend = FirmataBackend(peer.path, {"alpha": 9}, cal, time.monotonic, connect_timeout_s=2)
    backend.connect()
    backend.write_targets({"alpha": (2450 - 500) / K_US})
    assert peer.wait_for(lambda: peer.pulses.get(9) is not None)
    with peer.lock:
        configs = [e[1:] for e in peer.events if e[0] == "servo_config"]
        assert peer.limits[9] == (548, 2452)  # as the board keeps them
    assert configs == [(9, 548, 2452)]
    assert peer.pulses[9] == 2450  # not 2448
    backend.write_targets({"alpha": (550 - 500) / K_US})
    assert peer.wait_for(lambda: peer.pulses.get(9) == 550)
    backend.close()


def test_the_servo_librarys_4_us_steps():
    """What the Servo library keeps of a limit (C's truncating division), and the limit
    armjog sends for a calibrated end: on the grid, never cutting the range."""
    assert [board_limit_us(v, "max") for v in (2450, 2448, 2452, 2401, 2399)] == [
        2448,
        2448,
        2452,
        2400,
        2400,
    ]
    assert [board_limit_us(v, "min") for v in (550, 548, 541, 540)] == [548, 548, 544, 540]
    assert [servo_limit(v, 2400) for v in (2450, 2401, 2399)] == [2448, 2400, 2400]  # the peer's
    assert [config_limit_us(v, "max") for v in (2450, 2448, 2448.5, 3000)] == [
        2452,
        2448,
        2452,
        2908,
    ]
    assert [config_limit_us(v, "min") for v in (550, 548, 547.5, 544)] == [548, 548, 544, 544]
    for value in range(1900, 2900):
        sent = config_limit_us(value, "max")
        assert board_limit_us(sent, "max") == sent >= value


def test_the_state_file_keeps_the_whole_us_that_were_sent(peer, tmp_path):
    path = tmp_path / "state.json"
    state = PoseStateFile(path, {n: f"pin {p}" for n, p in PINS.items()})
    backend = make(peer, state=state)
    backend.connect()
    backend.write_targets({"alpha": 0.6123, "beta": 1.2345, "wrist": 0.0107})  # fractional µs
    assert peer.wait_for(lambda: len(peer.pulses) == 3)
    backend.stop()
    backend.close()
    saved = json.loads(path.read_text(encoding="utf-8"))["joints"]
    with peer.lock:
        assert {n: saved[n]["units"] for n in PINS} == {n: peer.pulses[p] for n, p in PINS.items()}
    assert all(isinstance(saved[n]["units"], int) for n in PINS)
