"""The jog loop and ``armjog drive`` on a cylindrical arm: vz and pitch_dps, their
rejection on arms without the axis, the telemetry and log keys of both kinds."""

from __future__ import annotations

import json
import math
import subprocess

import numpy as np
import pytest

from armjog.config import ArmConfig, default_config, load_config
from armjog.control.clock import SimClock
from armjog.control.commands import parse_command
from armjog.control.loop import JogLoop
from armjog.errors import CommandError
from armjog.moves.telemetry import LOG_KEYS, log_keys, parse_telemetry
from cli_support import armjog_command
from family_support import EXAMPLES
from jog_support import run_ticks, sim_loop

#: A planar arm's telemetry keys: exactly these, as before cylindrical arms.
PLANAR_KEYS = [
    "t",
    "tick",
    "alpha",
    "beta",
    "alpha_rate",
    "beta_rate",
    "x",
    "y",
    "ref_x",
    "ref_y",
    "cmd_vx",
    "cmd_vy",
    "status",
    "limit",
    "limits",
    "accel_relaxed",
    "scale",
    "manipulability",
    "joints",
    "cmd_seq",
    "rejected",
    "late_ticks",
    "fault",
    "backend",
    "mode",
    "progress",
]


def arm(name: str) -> ArmConfig:
    return load_config(EXAMPLES / f"{name}.toml")


def make_loop(cfg: ArmConfig) -> tuple[JogLoop, SimClock]:
    clock = SimClock(cfg.rate_hz)
    loop = sim_loop(cfg, clock)
    loop.connect()
    return loop, clock


@pytest.mark.parametrize(
    ("cfg", "kwargs", "words"),
    [
        (default_config(), {"vz": 0.01}, "vz: this arm is planar: it moves in x and y only"),
        (default_config(), {"pitch_dps": 5.0}, "pitch_dps: this arm is planar"),
        (arm("mearm_pca9685"), {"pitch_dps": 5.0}, "pitch_dps: this arm has no wrist pitch"),
        (arm("so101_feetech"), {"vz": "up"}, "vz must be a number in m/s"),
        (arm("so101_feetech"), {"pitch_dps": math.nan}, "pitch_dps must be finite"),
    ],
    ids=["vz-planar", "pitch-planar", "pitch-level-tool", "vz-text", "pitch-nan"],
)
def test_an_axis_the_arm_lacks_is_rejected_naming_it_and_stops(
    cfg: ArmConfig, kwargs: dict, words: str
) -> None:
    loop, clock = make_loop(cfg)
    loop.jog(0.02, 0.0, hold=True)
    run_ticks(loop, clock, 30)
    moving = loop.telemetry
    assert moving["status"] == "ok"
    with pytest.raises(CommandError, match=words.replace("(", r"\(")):
        loop.jog(0.02, 0.01, **kwargs, hold=True)
    assert loop.rejected == 1 and loop.last_rejection is not None
    assert loop.last_rejection.startswith(words.split(":")[0])
    ticks = run_ticks(loop, clock, 200)
    assert ticks[0]["status"] == "rejected" and ticks[0]["rejected"] == 1
    assert all(t["cmd_vx"] == 0.0 for t in ticks)
    assert loop.at_rest()  # braked to rest, as on a stop


@pytest.mark.parametrize("name", ["desk", "mearm_pca9685", "so101_feetech"])
def test_zero_vz_and_pitch_are_accepted_on_every_arm(name: str) -> None:
    cfg = default_config() if name == "desk" else arm(name)
    loop, clock = make_loop(cfg)
    loop.jog(0.02, 0.0, 0.0, 0.0, hold=True)
    ticks = run_ticks(loop, clock, 20)
    assert loop.rejected == 0 and ticks[-1]["status"] == "ok"


def test_a_planar_arms_telemetry_keys_are_unchanged() -> None:
    loop, clock = make_loop(default_config())
    loop.jog(0.02, 0.0, hold=True)
    assert list(run_ticks(loop, clock, 3)[-1]) == PLANAR_KEYS


@pytest.mark.parametrize("name", ["so101_feetech", "mearm_pca9685", "pincherx100_dynamixel"])
def test_a_cylindrical_arms_telemetry_has_z_yaw_and_pitch(name: str) -> None:
    cfg = arm(name)
    g = cfg.spatial
    assert g is not None
    loop, clock = make_loop(cfg)
    wrist = g.tool == "wrist"
    loop.jog(0.01, 0.005, -0.01, 5.0 if wrist else 0.0, hold=True)
    t = run_ticks(loop, clock, 40)[-1]
    extra = ["z", "ref_z", "cmd_vz", "yaw"] + (["pitch", "cmd_pitch_dps"] if wrist else [])
    assert list(t) == PLANAR_KEYS + extra
    model = cfg.spatial_model
    assert model is not None
    q = np.array([t["joints"][n] for n in model.joint_names])
    p = model.forward(q)
    assert (t["x"], t["y"], t["z"]) == pytest.approx(tuple(p[:3]), abs=1e-15)
    assert t["yaw"] == t["joints"][g.roles["yaw"]]
    assert t["alpha"] == t["joints"][g.roles["alpha"]]
    assert t["beta"] == t["joints"][g.roles["beta"]]
    assert t["cmd_vz"] == -0.01
    if wrist:
        assert t["pitch"] == pytest.approx(float(p[3]), abs=1e-15)
        assert t["cmd_pitch_dps"] == pytest.approx(5.0)
        assert t["pitch"] > 0.0


def test_set_joint_moves_the_pass_through_joints_only() -> None:
    loop, clock = make_loop(arm("so101_feetech"))
    with pytest.raises(CommandError, match="outside the jogged joints: wrist_roll, gripper"):
        loop.set_joint("shoulder_pan", 0.1)
    loop.set_joint("gripper", math.radians(30.0))
    run_ticks(loop, clock, 100)
    assert loop.targets["gripper"] == pytest.approx(math.radians(30.0))


def test_the_watchdog_stops_a_stale_vertical_jog() -> None:
    cfg = arm("so101_feetech")
    loop, clock = make_loop(cfg)
    loop.jog(0.0, 0.0, 0.02)  # one live command, never refreshed
    ticks = run_ticks(loop, clock, 200)
    assert ticks[2]["status"] == "ok" and ticks[2]["cmd_vz"] == 0.02
    assert any(t["status"] == "timeout" for t in ticks)
    assert ticks[-1]["alpha_rate"] == 0.0 and loop.at_rest()


def test_command_lines_take_vz_and_pitch_dps() -> None:
    c = parse_command('{"t": 1, "vx": 0.01, "vy": 0, "vz": -0.02, "pitch_dps": 12}', 3)
    assert (c.vx, c.vy, c.vz, c.pitch_dps) == (0.01, 0.0, -0.02, 12.0)
    plain = parse_command('{"t": 1, "vx": 0.01, "vy": 0}', 4)
    assert (plain.vz, plain.pitch_dps) == (0.0, 0.0)
    with pytest.raises(CommandError, match="line 5: vz must be finite"):
        parse_command('{"vx": 0, "vy": 0, "vz": Infinity}', 5)
    with pytest.raises(CommandError, match="line 6: a stop line takes no"):
        parse_command('{"stop": true, "vz": 0.1}', 6)
    with pytest.raises(CommandError, match=r"unknown key.*vzz.*known: t, vx, vy, vz, pitch_dps"):
        parse_command('{"vx": 0, "vy": 0, "vzz": 0.1}', 7)


def _drive(
    tmp_path, config: str | None, lines: list[dict], status: int = 0
) -> tuple[list[dict], str]:
    cmd = tmp_path / "c.jsonl"
    cmd.write_text("".join(json.dumps(x) + "\n" for x in lines))
    log = tmp_path / "log.jsonl"
    args = [*armjog_command(), "drive", "--backend", "sim", "--clock", "sim"]
    if config is not None:
        args += ["--config", config]
    r = subprocess.run(
        [*args, "--commands", str(cmd), "--log", str(log)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == status, r.stderr  # 1: a line was rejected
    return [json.loads(x) for x in log.read_text().splitlines()], r.stderr


def test_drive_logs_a_cylindrical_arms_keys_and_reads_them_back(tmp_path) -> None:
    path = EXAMPLES / "so101_feetech.toml"
    ticks, _ = _drive(
        tmp_path,
        str(path),
        [{"t": 0, "vx": 0.0, "vy": 0.0, "vz": 0.02, "pitch_dps": -10}, {"t": 0.5, "stop": True}],
    )
    keys = log_keys(load_config(path))
    assert keys == (*LOG_KEYS, "z", "yaw", "ref_z", "cmd_vz", "pitch", "cmd_pitch_dps", "joints")
    assert all(tuple(t) == keys for t in ticks)
    assert ticks[-1]["z"] > ticks[0]["z"] and ticks[-1]["pitch"] < 0.0
    log = parse_telemetry((tmp_path / "log.jsonl").read_text().splitlines())
    assert log.spatial and log.xyz.shape == (len(ticks), 3)
    assert np.array_equal(log["pitch"], [t["pitch"] for t in ticks])


def test_drive_rejects_vz_on_a_planar_arm_and_its_log_keeps_its_keys(tmp_path) -> None:
    ticks, stderr = _drive(
        tmp_path,
        None,
        [
            {"t": 0, "vx": 0.02, "vy": 0},
            {"t": 0.3, "vx": 0.02, "vy": 0, "vz": 0.01},
            {"t": 1.0, "stop": True},
        ],
        status=1,
    )
    assert "rejected line 2: vz: this arm is planar" in stderr
    assert all(tuple(t) == LOG_KEYS for t in ticks)
    after = [t for t in ticks if 0.3 + 1e-9 < t["t"] <= 1.0]
    assert after[0]["status"] == "rejected" and all(t["cmd_vx"] == 0.0 for t in after)
    log = parse_telemetry((tmp_path / "log.jsonl").read_text().splitlines())
    assert not log.spatial
