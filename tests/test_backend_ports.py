"""``armjog ports`` and the ``serial_number`` key, through the real command line, with
pyserial's port listing over made-up USB devices (peers.made_up_ports: a mock, since no
USB device can be plugged in here): what each device probably is and the line to paste;
an arm file with ``serial_number`` finds its board again after the board comes back at
another path (a StandardFirmata peer on a new pty)."""

from __future__ import annotations

import os
import subprocess
import sys
import time

from peers import made_up_ports
from peers.cli import PATIENT_CLI, finish, start_drive
from peers.configs import HEAD, PWM_JOINTS
from peers.firmata import FirmataPeer

UNO = {
    "vid": 0x2341,
    "pid": 0x0043,
    "serial_number": "85735313932351F0E1D1",
    "description": "Arduino Uno",
    "manufacturer": "Arduino (www.arduino.cc)",
}
CH340 = {"vid": 0x1A86, "pid": 0x7523, "description": "USB Serial"}
FTDI = {
    "vid": 0x0403,
    "pid": 0x6014,
    "serial_number": "FT4TFSV1",
    "description": "USB <-> Serial Converter",
    "manufacturer": "FTDI",
}


def armjog(listing, *args, **kw):
    env = {**os.environ, made_up_ports.ENV: str(listing)}
    return subprocess.run(
        [sys.executable, PATIENT_CLI, *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
        **kw,
    )


def test_ports_lists_what_each_device_probably_is(tmp_path):
    listing = tmp_path / "ports.json"
    made_up_ports.write(
        listing,
        [
            {"device": "/dev/ttyACM0", **UNO},
            {"device": "/dev/ttyUSB0", **CH340},
            {"device": "/dev/ttyUSB1", **FTDI},
        ],
    )
    result = armjog(listing, "ports")
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "/dev/ttyACM0 2341:0043: an Arduino Uno R3" in out
    assert 'serial_number = "85735313932351F0E1D1"' in out
    assert "/dev/ttyUSB0 1a86:7523: a CH340 USB-serial chip" in out
    # no serial number (most CH340s have none): the path, and a warning that it may change
    assert 'port = "/dev/ttyUSB0"   # no serial number: the path may change' in out
    assert "/dev/ttyUSB1 0403:6014: an FTDI FT232H: a ROBOTIS U2D2" in out
    assert 'serial_number = "FT4TFSV1"' in out
    made_up_ports.write(listing, [])
    empty = armjog(listing, "ports")
    assert empty.returncode == 0 and "no serial devices found" in empty.stdout


def test_check_config_takes_serial_number_instead_of_port(tmp_path):
    joints = PWM_JOINTS.format(alpha_addr="pin = 9", beta_addr="pin = 10")
    arm = tmp_path / "arm.toml"
    arm.write_text(HEAD + joints + '\n[backend]\nkind = "firmata"\nserial_number = "ABC"\n')
    result = armjog(tmp_path / "none.json", "check-config", str(arm))
    assert "backend.port" not in result.stdout, result.stdout
    arm.write_text(HEAD + joints + '\n[backend]\nkind = "firmata"\n')
    result = armjog(tmp_path / "none.json", "check-config", str(arm))
    assert result.returncode == 1 and "backend.port: missing" in result.stdout


def test_a_serial_number_finds_the_board_after_its_path_changes(tmp_path):
    """The board is unplugged (its pty closes: a fault) and comes back as another device
    (a new pty, a new path); the listing says so, and the reconnect finds it there."""
    listing = tmp_path / "ports.json"
    arm = tmp_path / "arm.toml"
    log = tmp_path / "log.jsonl"
    joints = PWM_JOINTS.format(alpha_addr="pin = 9", beta_addr="pin = 10")
    backend = (
        f'kind = "firmata"\nserial_number = "{UNO["serial_number"]}"\nconnect_timeout_s = 3.0\n'
    )
    arm.write_text(HEAD + joints + "\n[control]\nrate_hz = 50\n[backend]\n" + backend)
    first, second = FirmataPeer(), FirmataPeer()
    try:
        made_up_ports.write(listing, [{"device": first.path, **UNO}])
        env = {made_up_ports.ENV: str(listing)}
        commands = [{"t": 0.0, "stop": True}, {"t": 5.0, "stop": True}]
        process = start_drive(arm, commands, log, env=env)
        assert first.wait_for(lambda: len(first.pulses) == 2, timeout=20)
        first.unplug()
        made_up_ports.write(listing, [{"device": second.path, **UNO}])  # replugged
        assert second.wait_for(lambda: len(second.pulses) == 2, timeout=20)
        stderr, lines = finish(process, log)
    finally:
        first.close()
        second.close()
    assert second.path != first.path
    faulted = [t for t in lines if t["status"] == "fault"]
    assert faulted and lines[-1]["fault"] is None
    assert "reconnected after the fault" in stderr, stderr
    with second.lock:
        assert sum(e[0] == "servo_config" for e in second.events) == 2


def test_no_device_with_that_serial_number(tmp_path):
    listing = tmp_path / "ports.json"
    made_up_ports.write(listing, [{"device": "/dev/ttyUSB0", **CH340}])
    cfg_path = tmp_path / "arm.toml"
    joints = PWM_JOINTS.format(alpha_addr="pin = 9", beta_addr="pin = 10")
    cfg_path.write_text(HEAD + joints + '\n[backend]\nkind = "firmata"\nserial_number = "NOPE"\n')
    started = time.monotonic()
    result = armjog(listing, "drive", "--config", str(cfg_path), "--commands", "-", input="")
    assert time.monotonic() - started < 30
    assert result.returncode == 1, result.stderr
    assert "no serial device with serial_number 'NOPE' is plugged in" in result.stderr
    assert "/dev/ttyUSB0 (no serial number)" in result.stderr
    assert "armjog ports" in result.stderr
    assert "Traceback" not in result.stderr
