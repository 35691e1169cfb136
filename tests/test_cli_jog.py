"""``armjog drive`` and ``armjog check-config`` through the real console entry point."""

from __future__ import annotations

import itertools
import json
import math
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from armjog.config import load_config
from cli_support import armjog_command

DATA = Path(__file__).with_name("data")
EXAMPLES = Path(__file__).parents[1] / "examples"
#: The console script next to this Python (the venv's), whatever PATH holds.
ARMJOG = armjog_command()


def armjog(
    *args: str, stdin: str | None = None, timeout: float = 120
) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*ARMJOG, *args], input=stdin, capture_output=True, text=True, timeout=timeout
    )


def telemetry(text: str) -> list[dict]:
    return [json.loads(line) for line in text.splitlines() if line.strip()]


def test_drive_sim_clock_matches_the_golden_telemetry() -> None:
    """A scripted jog; the golden file was recorded from this same command and checked
    by eye (out right, down, up-left, stop). A change to the controller that changes
    the motion shows here; regenerate the file only for an intended change."""
    r = armjog("drive", "--clock", "sim", "--commands", str(DATA / "jog_script.jsonl"))
    assert r.returncode == 0, r.stderr
    got = telemetry(r.stdout)
    golden = telemetry((DATA / "jog_golden.jsonl").read_text())
    assert len(got) == len(golden)
    for a, b in zip(got, golden, strict=True):
        assert a["status"] == b["status"] and a["limit"] == b["limit"]
        for key in ("t", "alpha", "beta", "alpha_rate", "beta_rate", "x", "y"):
            assert a[key] == pytest.approx(b[key], abs=1e-9), (key, a, b)


def test_drive_telemetry_has_the_documented_keys_and_stops() -> None:
    r = armjog("drive", "--clock", "sim", "--commands", str(DATA / "jog_script.jsonl"))
    ticks = telemetry(r.stdout)
    for key in (
        "t",
        "alpha",
        "beta",
        "alpha_rate",
        "beta_rate",
        "x",
        "y",
        "cmd_vx",
        "cmd_vy",
        "status",
    ):
        assert key in ticks[0]
    assert ticks[0]["cmd_vx"] == 0.05
    assert ticks[-1]["status"] == "stopped"
    assert ticks[-1]["alpha_rate"] == 0.0 and ticks[-1]["beta_rate"] == 0.0
    assert ticks[-1]["t"] >= 1.5
    # the tip went right first
    assert ticks[90]["x"] > ticks[0]["x"] + 0.01


def test_drive_log_file_and_stdin(tmp_path: Path) -> None:
    log = tmp_path / "run.jsonl"
    script = (DATA / "jog_script.jsonl").read_text()
    r = armjog("drive", "--clock", "sim", "--commands", "-", "--log", str(log), stdin=script)
    assert r.returncode == 0 and r.stdout == ""
    assert len(telemetry(log.read_text())) > 300


def test_drive_bad_lines_are_reported_with_line_numbers_and_stop() -> None:
    script = "\n".join(
        [
            '{"t": 0.0, "vx": 0.05, "vy": 0.0}',
            '{"t": 0.3, "vx": NaN, "vy": 0.0}',
            '{"t": 0.6, "vx": 0.05, "vy": 0.0}',
            "not json",
            '{"t": 0.9, "speed": 3}',
            '{"t": 1.0, "vx": 0.05, "vy": 0.0}',
            '{"t": 1.2, "stop": true}',
        ]
    )
    r = armjog("drive", "--clock", "sim", "--commands", "-", stdin=script)
    # the run goes on (each bad line a stop), and its exit status says input was bad
    assert r.returncode == 1
    assert "3 command lines were rejected" in r.stderr.splitlines()[-1]
    assert "line 2: vx must be finite" in r.stderr
    assert "line 4: not JSON" in r.stderr
    assert "line 5: unknown key(s) speed" in r.stderr
    assert r.stderr.count("treated as stop") == 3
    ticks = telemetry(r.stdout)
    at = {round(t["t"], 3): t for t in ticks}
    # A rejected line takes effect at its own t, not at the previous line's: line 1
    # drives until 0.3 s.
    assert at[0.295]["status"] == "ok" and at[0.295]["cmd_vx"] == 0.05
    assert at[0.305]["status"] == "rejected" and at[0.305]["cmd_vx"] == 0.0
    # Line 3 drives again but line 4 (no time of its own) stops it at once.
    assert at[0.605]["status"] == "rejected"
    assert at[1.005]["cmd_vx"] == 0.05 and at[1.005]["status"] == "ok"  # line 6 drives
    assert ticks[-1]["status"] == "stopped"


def test_drive_moves_extra_joints_and_logs_every_joint() -> None:
    """A joint line moves a gripper at its rate limit, keeps the jog going, and the log
    of an arm with more joints has all of them; bad joint lines are refused (as stop)."""
    script = "\n".join(
        [
            '{"t": 0.0, "vx": 0.0, "vy": 0.03}',
            '{"t": 0.2, "joint": "gripper", "deg": 40}',
            '{"t": 1.0, "joint": "gripper", "deg": 500}',
            '{"t": 1.1, "joint": "elbow", "deg": 5}',
            '{"t": 1.2, "joint": "gripper", "deg": 5, "vx": 0.1}',
            '{"t": 1.3, "joint": "gripper"}',
            '{"t": 1.4, "joint": "gripper", "deg": 20}',
        ]
    )
    config = str(EXAMPLES / "so101_planar_feetech.toml")
    r = armjog(
        "drive", "--config", config, "--backend", "sim", "--clock", "sim", "--commands", "-",
        stdin=script,
    )  # fmt: skip
    assert r.returncode == 1, r.stderr  # four lines rejected
    assert "4 command lines were rejected" in r.stderr
    assert "line 3: joint 'gripper': 500 deg is outside joints.gripper limits [0, 90]" in r.stderr
    assert "line 4: joint 'elbow' cannot be set directly" in r.stderr
    assert "line 5: a joint line takes only t, joint and deg" in r.stderr
    assert "line 6: deg must be the joint's angle in degrees" in r.stderr
    ticks = telemetry(r.stdout)
    at = {round(t["t"], 3): t for t in ticks}
    grip = [math.degrees(t["joints"]["gripper"]) for t in ticks]
    arm = load_config(config)
    rate, dt = math.degrees(arm.joints["gripper"].max_rate), arm.dt
    assert grip[0] == pytest.approx(10.0)  # start.gripper_deg
    # From 0.2 s the gripper opens toward 40 deg at its rate; the tip keeps going up.
    assert at[0.3]["joints"]["gripper"] == pytest.approx(math.radians(10 + rate * 0.1), abs=0.01)
    assert at[0.3]["cmd_vy"] == 0.03 and at[0.3]["status"] != "stopped"
    assert max(grip) == pytest.approx(40.0)
    assert all(abs(b - a) <= rate * dt + 1e-9 for a, b in itertools.pairwise(grip))
    assert at[1.01]["status"] == "rejected"  # the bad lines stop the tip...
    assert grip[-1] == pytest.approx(20.0)  # ... and the last good one still ran
    assert set(ticks[0]["joints"]) == {"alpha", "beta", "shoulder_pan", "wrist_flex", "gripper"}
    # The planar arm's log has no joints key: its lines stay as they were.
    plain = armjog("drive", "--clock", "sim", "--commands", str(DATA / "jog_script.jsonl"))
    assert "joints" not in telemetry(plain.stdout)[0]


def test_the_simulated_clock_never_drives_a_real_arm() -> None:
    """The sim clock runs as fast as the CPU allows: with a hardware config it would send
    a whole script to the servos in a fraction of its time. Refused before any port opens
    (the example's port does not exist here, so an attempt would fail differently).
    ``armjog run`` shares the check (tests/test_program_cli.py)."""
    config = str(EXAMPLES / "so101_planar_feetech.toml")
    r = armjog(
        "drive", "--config", config, "--clock", "sim", "--commands", "-",
        stdin='{"t": 0, "vx": 0.05, "vy": 0}\n',
    )  # fmt: skip
    assert r.returncode == 2 and r.stdout == ""
    assert "--clock sim runs only the simulated arm" in r.stderr
    assert "drives a real one ('feetech'); add --backend sim" in r.stderr
    assert "port" not in r.stderr.lower()


def test_drive_real_clock_pipe_with_watchdog() -> None:
    """Lines without t are live: a single one goes stale and the watchdog stops it."""
    r = armjog("drive", "--clock", "real", "--commands", "-", stdin='{"vx": 0.05, "vy": 0.0}\n')
    assert r.returncode == 0, r.stderr
    ticks = telemetry(r.stdout)
    assert ticks[-1]["status"] == "stopped" and ticks[-1]["alpha_rate"] == 0.0


def test_drive_stops_the_arm_on_sigterm() -> None:
    """A live pipe, the stick held (fresh lines keep coming); then ``kill``: the arm
    decelerates to rest before the command exits."""
    proc = subprocess.Popen(
        [*ARMJOG, "drive", "--clock", "real", "--commands", "-"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert proc.stdin is not None and proc.stdout is not None
    try:
        moving = 0
        while moving < 20:  # until the arm moves, refreshing the command
            proc.stdin.write('{"vx": 0.05, "vy": 0.0}\n')
            proc.stdin.flush()
            if json.loads(proc.stdout.readline())["alpha_rate"] != 0.0:
                moving += 1
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert "interrupted; stopping the arm" in err
    last = telemetry(out)[-1]
    assert last["alpha_rate"] == 0.0 and last["beta_rate"] == 0.0


def test_drive_without_a_stop_is_stopped_at_the_end() -> None:
    r = armjog(
        "drive", "--clock", "sim", "--commands", "-", stdin='{"t": 0, "vx": 0.05, "vy": 0}\n'
    )
    assert r.returncode == 0
    assert "end without a stop" in r.stderr
    assert telemetry(r.stdout)[-1]["alpha_rate"] == 0.0


def test_drive_missing_command_file() -> None:
    r = armjog("drive", "--clock", "sim", "--commands", "no/such/file.jsonl")
    assert r.returncode == 2 and "cannot read" in r.stderr and r.stdout == ""


def test_check_config_reports_every_problem_with_keys() -> None:
    r = armjog("check-config", str(DATA / "bad_arm.toml"))
    assert r.returncode == 1
    for key in (
        "arm.l1",
        "arm.l2",
        "arm.elbow",
        "arm.colour",
        "joints.alpha.min_deg",
        "joints.alpha.max_rate_dps",
        "joints.beta",
        "workspace.max_tip_speed_mps",
        "workspace.box.x_min_m",
        "control.rate_hz",
        "control.realtime_priority",
    ):
        assert f"  {key}:" in r.stdout, key
    assert "known keys here" in r.stdout  # a hint with the unknown key


def test_check_config_ok_for_the_shipped_examples() -> None:
    for path in sorted(EXAMPLES.glob("*.toml")):
        if path.name.endswith(".program.toml"):
            continue
        r = armjog("check-config", str(path))
        assert r.returncode == 0 and r.stdout.strip().endswith("ok"), (path, r.stdout)


def test_check_config_takes_the_file_as_every_command_does_too() -> None:
    """``--config FILE``, as drive, sim and run take it, or FILE; not both, not neither."""
    arm = str(EXAMPLES / "so101_feetech.toml")
    r = armjog("check-config", "--config", arm)
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stderr
    for args in ((), (arm, "--config", arm)):
        r = armjog("check-config", *args)
        assert r.returncode == 2 and "FILE, or --config FILE" in r.stderr, r.stderr


def test_check_config_bad_toml_and_missing_file(tmp_path: Path) -> None:
    bad = tmp_path / "broken.toml"
    bad.write_text("[arm\nl1 = 0.2\n")
    r = armjog("check-config", str(bad))
    assert r.returncode == 1 and "not valid TOML" in r.stdout and "line 1" in r.stdout
    r = armjog("check-config", str(tmp_path / "absent.toml"))
    assert r.returncode == 1 and "cannot read" in r.stdout


def test_start_pose_outside_the_workspace_is_a_problem(tmp_path: Path) -> None:
    text = (EXAMPLES / "desk_arm.toml").read_text().replace("beta_deg = 120.0", "beta_deg = -30.0")
    text = text.replace("alpha_deg = 60.0", "alpha_deg = 0.0")
    path = tmp_path / "arm.toml"
    path.write_text(text)
    r = armjog("check-config", str(path))
    assert r.returncode == 1 and "below workspace.floor_m" in r.stdout


def test_module_entry_point_works_too() -> None:
    r = subprocess.run(
        [sys.executable, "-m", "armjog.cli.main", "check-config", str(EXAMPLES / "desk_arm.toml")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0 and r.stdout.strip().endswith("ok")


def test_long_sim_runs_show_progress_on_stderr() -> None:
    script = (
        '{"t": 0, "vx": 0.01, "vy": 0}\n{"t": 6, "vx": -0.01, "vy": 0}\n{"t": 12, "stop": true}\n'
    )
    r = armjog("drive", "--clock", "sim", "--commands", "-", "--log", "/dev/null", stdin=script)
    assert r.returncode == 0
    lines = [line for line in r.stderr.splitlines() if "simulated" in line]
    assert len(lines) == 10 and lines[0].endswith("(10%)") and lines[-1].endswith("(100%)")
    assert r.stderr.strip().endswith("done")
