"""Feetech and Dynamixel backends, through the vendors' own SDKs, against pty peers that
answer each protocol (checksum / CRC-16 and byte stuffing computed by the peers,
independently of the SDKs): connect without moving, goals and positions, clamping, hold
and torque off, and the fault path — a bus that goes silent, a servo that reports a
fault, a cable pulled and plugged back in (reconnect through the same port path)."""

from __future__ import annotations

import math
import os
import threading
import time

import pytest

from armjog.backends import registry
from armjog.backends.calibration import Calibration, JointCalibration
from armjog.backends.dynamixel import DynamixelBackend
from armjog.backends.feetech import FeetechBackend
from armjog.errors import BackendError, BackendIOError
from peers.bus_servos import (
    SYNC_READ,
    SYNC_WRITE,
    DynamixelPeer,
    FeetechPeer,
    crc16_dynamixel,
    feetech_checksum,
    stuff,
    unstuff,
)
from peers.configs import BUS_JOINTS, config, write_until_fault
from peers.machine import PEER_REPLY_TIMEOUT_S, patient_sdks, run_queue_wait_s

K = 4096 / (2 * math.pi)
IDS = {"alpha": 1, "beta": 2, "gripper": 6}
KINDS = {
    "feetech": (FeetechPeer, FeetechBackend, 1_000_000),
    "dynamixel": (DynamixelPeer, DynamixelBackend, 57600),
}


def calibration() -> Calibration:
    return Calibration(
        {
            "alpha": JointCalibration("alpha", 1024, K, 1, 1000, 3100),
            "beta": JointCalibration("beta", 2048, K, 1, 200, 3900, {"alpha": -1.0}),
            "gripper": JointCalibration("gripper", 2048, K, -1, 1000, 3200),
        }
    )


@pytest.fixture(autouse=True)
def _patient_sdks(monkeypatch):
    """The peers answer from a thread of this process: on a loaded machine, later than
    the SDKs' 34 ms allow (see peers.machine)."""
    patient_sdks(monkeypatch)


@pytest.fixture(params=sorted(KINDS))
def kind(request):
    return request.param


@pytest.fixture
def peer(kind):
    cls = KINDS[kind][0]
    with cls([1, 2, 6], {1: 2048, 2: 2730, 6: 2000}) as p:
        yield p
    assert p.bad_packets == 0  # every packet the SDK sent checked out with our checksum/CRC


def make(kind, path, **kw):
    _, cls, baud = KINDS[kind]
    return cls(path, baud, IDS, calibration(), time.monotonic, **kw)


# -- the protocols, pinned ---------------------------------------------------------------
def test_feetech_checksum_reference_packet():
    """Ping of servo 1 from the STS protocol manual: FF FF 01 02 01 FB."""
    assert feetech_checksum(bytes([0x01, 0x02, 0x01])) == 0xFB


def test_dynamixel_crc_reference_packet():
    """Ping of servo 1 from the ROBOTIS protocol 2.0 manual: FF FF FD 00 01 03 00 01 19 4E."""
    assert crc16_dynamixel(bytes.fromhex("FFFFFD0001030001")) == 0x4E19


def test_dynamixel_byte_stuffing():
    data = bytes([0x03, 0xFF, 0xFF, 0xFD, 0x10])
    assert stuff(data) == bytes([0x03, 0xFF, 0xFF, 0xFD, 0xFD, 0x10])
    assert unstuff(stuff(data)) == data


def test_position_encodings_of_the_peers():
    """STS memory table: Goal_Position and Present_Position are sign-magnitude, bit 15
    the sign; Dynamixel protocol 2.0: a signed 32-bit value, two's complement."""
    assert FeetechPeer.encode_position(-20) == bytes([0x14, 0x80])  # 20 | 0x8000
    assert FeetechPeer.encode_position(2048) == bytes([0x00, 0x08])
    assert FeetechPeer.decode_position(bytes([0x14, 0x80])) == -20
    assert FeetechPeer.decode_position(bytes([0xEC, 0xFF])) == -32748  # not -20
    assert DynamixelPeer.encode_position(-20) == bytes([0xEC, 0xFF, 0xFF, 0xFF])
    assert DynamixelPeer.decode_position(bytes([0xEC, 0xFF, 0xFF, 0xFF])) == -20


def test_a_position_below_zero_is_written_back_as_the_same_goal(kind, peer):
    """A servo may report a present position below 0 (a Feetech with a homing offset, a
    Dynamixel in extended position mode); connect writes it back as the goal, and the
    servo must read the same number, or it would drive off to another position."""
    if kind == "dynamixel":
        peer.memory[1][11] = 4  # extended position mode
    peer.set_present(1, -20)
    backend = make(kind, peer.path)
    backend.connect()
    assert backend.present_ticks["alpha"] == -20
    assert peer.wait_for(lambda: peer.torque(1) == 1)
    with peer.lock:
        assert peer.goal_history[1] == [-20]
        assert peer.present(1) == -20  # torque on: it holds where it was
    backend.close()


def test_goal_with_the_stuffing_pattern_reaches_the_servo():
    """A goal whose bytes contain FF FF FD must arrive stuffed and unstuffed intact."""
    with DynamixelPeer([1]) as peer:
        peer.memory[1][11] = 4  # extended position mode: goals beyond one turn
        backend = DynamixelBackend(
            peer.path,
            57600,
            {"alpha": 1},
            Calibration({"alpha": JointCalibration("alpha", 0, 1.0, 1, -(2**31), 2**31)}),
            time.monotonic,
        )
        backend.connect()
        value = int.from_bytes(bytes([0xFF, 0xFF, 0xFD, 0x00]), "little", signed=True)
        backend.spec = backend.spec.__class__(
            **{**backend.spec.__dict__, "raw_bounds": (-(2**31), 2**31 - 1)}
        )
        backend.write_units({"alpha": value})
        assert peer.wait_for(lambda: peer.goal(1) == value)
        assert peer.bad_packets == 0
        backend.close()


# -- behaviour, both vendors ---------------------------------------------------------------
def test_connect_reads_positions_and_does_not_move(kind, peer):
    backend = make(kind, peer.path)
    backend.connect()
    q = backend.read_positions()
    assert q["alpha"] == pytest.approx(math.pi / 2)  # 2048 = 1024 + 1024
    assert q["beta"] == pytest.approx(math.pi / 2 + (2730 - 2048) / K)
    assert q["gripper"] == pytest.approx(-(2000 - 2048) / K)
    assert peer.wait_for(lambda: peer.torque(6) == 1)  # sync writes have no reply: wait
    with peer.lock:
        assert {sid: peer.goal(sid) for sid in (1, 2, 6)} == {1: 2048, 2: 2730, 6: 2000}
        assert all(peer.torque(sid) == 1 for sid in (1, 2, 6))
        # goal = present was written before torque was enabled
        writes = [
            (p[0] | p[1] << 8 if kind == "dynamixel" else p[0])
            for i, _, p in peer.log
            if i == SYNC_WRITE
        ]
    assert writes[:2] == [backend.spec.goal_address, backend.spec.torque_address]
    assert backend.status()["models"]["alpha"] == (777 if kind == "feetech" else 1060)
    backend.close()


def test_goals_and_positions(kind, peer):
    backend = make(kind, peer.path)
    backend.connect()
    targets = {"alpha": 1.0, "beta": 2.0, "gripper": 0.3}
    backend.write_targets(targets)
    assert peer.wait_for(lambda: peer.goal(1) == round(1024 + K * 1.0))
    with peer.lock:
        assert peer.goal(2) == round(2048 + K * (2.0 - 1.0))  # the motor turns beta - alpha
        assert peer.goal(6) == round(2048 - K * 0.3)
    q = backend.read_positions()
    for name, value in targets.items():
        assert q[name] == pytest.approx(value, abs=1.5 / K)
    backend.write_targets({"gripper": 0.0})  # the others keep their targets
    assert peer.wait_for(lambda: peer.goal(6) == 2048)
    assert peer.goal(1) == round(1024 + K * 1.0)
    backend.close()


def test_targets_are_clamped_and_reported(kind, peer):
    """A clamp of less than 1 deg (rounding at a limit) is sent and reported."""
    backend = make(kind, peer.path)
    backend.connect()
    alpha, gripper = (3105 - 1024) / K, -(3205 - 2048) / K  # 5 ticks (0.44 deg) beyond
    backend.write_targets({"alpha": alpha, "beta": alpha + 0.5, "gripper": gripper})
    assert peer.wait_for(lambda: peer.goal(1) == 3100)
    assert peer.goal(6) == 3200
    assert backend.status()["clamped"] == ["alpha", "gripper"]
    backend.close()


def test_a_large_clamp_is_refused_and_visible(kind, peer):
    """Clamped by more than 1 deg, the motor would stop while the model goes on: nothing
    is sent, and the error says which motor and how far; the bus stays open."""
    backend = make(kind, peer.path)
    backend.connect()
    backend.write_targets({"alpha": 1.0, "beta": 2.0, "gripper": 0.0})
    assert peer.wait_for(lambda: peer.goal(1) == round(1024 + K))
    with pytest.raises(BackendIOError, match=r"joint beta's motor .* beyond its calibrated"):
        backend.write_targets({"beta": 1.0 + (3950 - 2048) / K})  # 50 ticks beyond 3900
    time.sleep(0.05)
    with peer.lock:
        assert peer.goal(2) == round(2048 + K)  # unchanged
    status = backend.status()
    assert status["connected"] is True and status["faults"] == 1
    assert "4.39 deg beyond" in status["last_fault"]
    backend.stop()  # the loop's stop after it: still holds
    assert peer.wait_for(lambda: peer.goal(2) == peer.present(2))
    backend.close()


def test_stop_holds_or_releases(kind, peer):
    backend = make(kind, peer.path)
    backend.connect()
    backend.write_targets({"alpha": 1.0, "beta": 2.0, "gripper": 0.0})
    backend.stop()
    assert peer.wait_for(lambda: peer.goal(1) == peer.present(1))
    assert peer.torque(1) == 1
    backend.close()
    released = make(kind, peer.path, on_stop="torque_off")
    released.connect()
    released.stop()
    assert peer.wait_for(lambda: [peer.torque(s) for s in (1, 2, 6)] == [0, 0, 0])
    peer.set_present(1, 2500)  # moved by hand while limp
    released.write_targets({"gripper": 0.1})  # commanding again: torque back on...
    assert peer.wait_for(lambda: peer.torque(1) == 1)
    assert peer.goal(1) == 2500  # ...holding where the hand left it, not jumping back
    released.close()


def test_a_silent_bus_is_a_fault_and_reconnect_works(kind, peer):
    backend = make(kind, peer.path, check_interval_s=0.02)
    backend.connect()
    targets = {"alpha": 1.0, "beta": 2.0, "gripper": 0.0}
    peer.silent = True
    # noticed at the next position check, once the status packet is overdue
    write_until_fault(backend, targets, "did not answer", within_s=PEER_REPLY_TIMEOUT_S + 0.5)
    status = backend.status()
    assert status["connected"] is False and status["faults"] == 1
    with pytest.raises(BackendIOError, match="not connected"):
        backend.write_targets(targets)
    with pytest.raises(BackendIOError, match="ping"):
        backend.connect()  # still silent
    peer.silent = False
    backend.connect()
    backend.write_targets(targets)
    assert backend.read_positions()["alpha"] == pytest.approx(1.0, abs=1 / K)
    backend.close()


def report_fault(kind, peer, sid):
    """Make servo ``sid`` report overload: Feetech in its error byte, Dynamixel as a
    hardware alert (bit 7) with overload in Hardware Error Status."""
    if kind == "feetech":
        peer.errors[sid] = 32
    else:
        peer.memory[sid][70] = 32
        peer.errors[sid] = 0x80
    return "overload"


def test_a_servo_fault_keeps_holding_by_default(kind, peer):
    backend = make(kind, peer.path, check_interval_s=0.0)
    backend.connect()
    backend.write_targets({"alpha": 1.0})
    report_fault(kind, peer, 2)
    with pytest.raises(BackendIOError, match="overload"):
        backend.write_targets({"alpha": 1.1})
    assert backend.status()["after_fault"] is None
    backend.close()
    with peer.lock:
        assert [peer.torque(s) for s in (1, 2, 6)] == [1, 1, 1]  # on_stop = "hold"


def test_torque_off_is_applied_after_a_servo_fault(kind, peer):
    """on_stop = "torque_off": a servo reporting overload while the bus still answers is
    a fault, and every servo is released before the port closes (the loop's stop() after
    a fault finds the backend disconnected and can do nothing)."""
    backend = make(kind, peer.path, check_interval_s=0.0, on_stop="torque_off")
    backend.connect()
    backend.write_targets({"alpha": 1.0})
    report_fault(kind, peer, 2)
    with pytest.raises(BackendIOError, match=r"overload.*torque off on every servo"):
        backend.write_targets({"alpha": 1.1})
    with peer.lock:
        assert [peer.torque(s) for s in (1, 2, 6)] == [0, 0, 0]
    status = backend.status()
    assert status["torque_on"] is False and "torque off on every servo" in status["after_fault"]
    assert "torque off on every servo" in status["last_fault"]
    backend.stop()  # what the loop does next: nothing to command any more
    backend.close()
    with peer.lock:
        assert [peer.torque(s) for s in (1, 2, 6)] == [0, 0, 0]


def test_torque_off_with_one_servo_silent_names_it(kind, peer):
    backend = make(kind, peer.path, check_interval_s=0.0, on_stop="torque_off")
    backend.connect()
    peer.mute.add(2)
    with pytest.raises(BackendIOError, match="did not answer") as info:
        backend.write_targets({"alpha": 1.0})
    message = str(info.value)
    assert "released: id 1 (alpha), id 6 (gripper)" in message
    assert "no answer from id 2 (beta), which may still hold torque" in message
    with peer.lock:
        assert peer.torque(1) == 0 and peer.torque(6) == 0
    backend.close()


def test_a_dead_bus_cannot_release_and_says_so(kind, peer):
    backend = make(kind, peer.path, check_interval_s=0.0, on_stop="torque_off")
    backend.connect()
    peer.silent = True
    with pytest.raises(BackendIOError, match=r"no servo answers.*cannot release") as info:
        backend.write_targets({"alpha": 1.0})
    assert "did not answer" in str(info.value)
    assert "cannot release" in backend.status()["after_fault"]
    backend.close()


def test_one_servo_missing(kind, peer):
    peer.mute.add(6)
    backend = make(kind, peer.path)
    with pytest.raises(BackendIOError, match="id 6 \\(joint gripper\\)"):
        backend.connect()


def test_unplug_and_replug_through_the_same_path(kind, tmp_path):
    """The port path is a symlink, as /dev/serial/by-id/... is; a new pty behind it is
    the adapter plugged back in."""
    cls = KINDS[kind][0]
    link = tmp_path / "ttyARM"
    first = cls([1, 2, 6], {1: 2048, 2: 2730, 6: 2000})
    os.symlink(first.path, link)
    backend = make(kind, str(link), check_interval_s=0.0)
    backend.connect()
    backend.write_targets({"alpha": 1.2})
    first.unplug()
    with pytest.raises(BackendIOError) as failed:
        for _ in range(20):
            backend.write_targets({"alpha": 1.2})
    assert "(5, " not in str(failed.value)  # the I/O error in words, not a raw tuple
    assert "Input/output error" in str(failed.value) or "failed" in str(failed.value)
    with cls([1, 2, 6], {1: 1500, 2: 2048, 6: 2048}) as second:
        link.unlink()
        os.symlink(second.path, link)
        backend.connect()
        assert backend.read_positions()["alpha"] == pytest.approx((1500 - 1024) / K)
        backend.close()


def test_sync_read_and_write_are_used(kind, peer):
    backend = make(kind, peer.path, check_interval_s=0.0)
    backend.connect()
    assert peer.wait_for(lambda: peer.torque(6) == 1)  # connect's last write (no reply) is in
    with peer.lock:
        peer.log.clear()
    backend.write_targets({"alpha": 1.0})
    with peer.lock:
        instructions = [i for i, _, _ in peer.log]
    assert instructions == [SYNC_WRITE, SYNC_READ]  # one packet each for all servos
    backend.close()


def test_writes_are_fast_enough_for_the_loop(kind, peer):
    """Not a benchmark: a sanity bound so a 200 Hz loop has room (5 ms per tick). The
    time this thread and the peer's waited for a CPU (a loaded machine) is left out."""
    backend = make(kind, peer.path)
    backend.connect()
    threads = (threading.get_native_id(), *peer.thread_ids)
    waited = run_queue_wait_s(threads)
    start = time.perf_counter()
    for i in range(200):
        backend.write_targets({"alpha": 1.0 + 0.001 * i})
    elapsed = time.perf_counter() - start
    waited = run_queue_wait_s(threads) - waited
    per_write = max(0.0, elapsed - waited) / 200
    assert per_write < 0.004, f"{elapsed:.3f} s for 200 writes, {waited:.3f} s waiting for a CPU"
    backend.close()


def test_built_from_a_config(kind, peer, tmp_path):
    cfg = config(
        tmp_path, BUS_JOINTS, f'kind = "{kind}"\nport = "{peer.path}"\nbaud_rate = {KINDS[kind][2]}'
    )
    backend = registry.make_backend(cfg, time.monotonic)
    backend.connect()
    assert backend.can_read
    assert set(backend.read_positions()) == {"alpha", "beta", "gripper"}
    backend.close()


# -- vendor specifics: the peer fixture for one vendor ---------------------------------------
FEETECH = pytest.mark.parametrize("kind", ["feetech"])
DYNAMIXEL = pytest.mark.parametrize("kind", ["dynamixel"])


@FEETECH
def test_feetech_overload_is_a_fault(kind, peer):
    backend = make(kind, peer.path, check_interval_s=0.0)
    backend.connect()
    peer.errors[2] = 32
    with pytest.raises(BackendIOError, match="overload"):
        backend.write_targets({"alpha": 1.0})
    peer.errors[2] = 1  # a voltage warning only: reported, not a fault
    backend.connect()
    assert backend.status()["servo_warnings"] == {"beta": "input voltage out of range"}
    backend.close()


@FEETECH
def test_feetech_checks_the_homing_offset_and_mode(kind, peer):
    peer.poke(1, 31, 2, (1 << 11) | 100)  # Homing_Offset -100, sign-magnitude bit 11
    ok = make(kind, peer.path, homing_offsets={"alpha": -100})
    ok.connect()
    ok.close()
    bad = make(kind, peer.path, homing_offsets={"alpha": 250})
    with pytest.raises(BackendError, match="Homing_Offset -100"):
        bad.connect()
    peer.memory[6][33] = 1  # wheel mode
    with pytest.raises(BackendError, match="operating mode 1"):
        ok.connect()


@DYNAMIXEL
def test_dynamixel_hardware_alert_is_a_fault(kind, peer):
    backend = make(kind, peer.path, check_interval_s=0.0)
    backend.connect()
    peer.errors[6] = 0x80
    peer.memory[6][70] = 32 | 4
    with pytest.raises(BackendIOError, match="hardware alert \\(overheating, overload\\)"):
        backend.write_targets({"alpha": 1.0})


@DYNAMIXEL
def test_dynamixel_limits_and_mode_are_checked(kind, peer):
    peer.poke(1, 48, 4, 3000)  # Max Position Limit below raw_max 3100
    backend = make(kind, peer.path)
    with pytest.raises(BackendError, match="limits its goals to \\[0, 3000\\]"):
        backend.connect()
    peer.poke(1, 48, 4, 4095)
    peer.memory[2][11] = 1  # velocity mode
    with pytest.raises(BackendError, match="operating mode 1"):
        backend.connect()


def test_io_errors_in_words():
    """pyserial's flush raises termios.error, whose text is a raw tuple; an OSError's
    own text is kept, with its errno's name."""
    import termios

    from armjog.backends.base import describe_io_error

    assert str(termios.error(5, "Input/output error")) == "(5, 'Input/output error')"
    assert describe_io_error(termios.error(5, "Input/output error")) == "Input/output error (EIO)"
    assert describe_io_error(OSError(6, "No such device or address")) == (
        "No such device or address (ENXIO)"
    )
    assert describe_io_error(ValueError("bad")) == "bad"
