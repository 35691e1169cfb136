"""The PCA9685 backend on a computer whose I2C Blinka does not support (this one, a PC:
Blinka's real ``board`` and ``busio``, no mock), through the real command line: a clear
error that names the board Blinka detected and what to install or set, not the
ImportError traceback from inside ``busio.I2C()``."""

from __future__ import annotations

import subprocess
import sys

import pytest

from peers.cli import PATIENT_CLI
from peers.configs import PWM_JOINTS, write_config


def test_a_board_blinka_has_no_i2c_for(tmp_path, capfd):
    board = pytest.importorskip("board")
    busio = pytest.importorskip("busio")
    detect = pytest.importorskip("adafruit_platformdetect")
    try:
        busio.I2C(board.SCL, board.SDA).deinit()
    except Exception:  # what the command must turn into words
        pass
    else:
        pytest.skip("Blinka has I2C on this computer (a Raspberry Pi?)")
    capfd.readouterr()  # Blinka's warnings
    detected = f"board {board.board_id}, chip {detect.Detector().chip.id}"
    arm = write_config(
        tmp_path,
        PWM_JOINTS.format(alpha_addr="channel = 0", beta_addr="channel = 1"),
        'kind = "pca9685"',
    )
    result = subprocess.run(
        [sys.executable, PATIENT_CLI, "drive", "--config", str(arm), "--commands", "-"],
        input='{"t": 0, "stop": true}\n',
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    assert result.stdout == ""  # nothing moved, nothing reported
    error = [line for line in result.stderr.splitlines() if "armjog drive: error" in line]
    assert len(error) == 1, result.stderr
    assert "Blinka does not support I2C on this computer" in error[0]
    assert detected in error[0]
    assert "i2cPorts" in error[0]  # what Blinka said, in its words
    assert "BLINKA_MCP2221=1" in error[0] and "raspi-config" in error[0]
