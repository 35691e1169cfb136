"""``armjog drive`` and ``armjog check-config`` through the real console entry point."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

DATA = Path(__file__).with_name("data")
EXAMPLES = Path(__file__).parents[1] / "examples"
ARMJOG = shutil.which("armjog") or "armjog"


def armjog(
    *args: str, stdin: str | None = None, timeout: float = 120
) -> subprocess.CompletedProcess:
    return subprocess.run(
        [ARMJOG, *args], input=stdin, capture_output=True, text=True, timeout=timeout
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
    assert r.returncode == 0
    assert "line 2: vx must be finite" in r.stderr
    assert "line 4: not JSON" in r.stderr
    assert "line 5: unknown key(s) speed" in r.stderr
    assert r.stderr.count("treated as stop") == 3
    ticks = telemetry(r.stdout)
    at = {round(t["t"], 3): t for t in ticks}
    assert at[0.305]["status"] == "rejected" and at[0.305]["cmd_vx"] == 0.0
    # Line 3 drives again but line 4 (no time of its own) stops it at once.
    assert at[0.605]["status"] == "rejected"
    assert at[1.005]["cmd_vx"] == 0.05 and at[1.005]["status"] == "ok"  # line 6 drives
    assert ticks[-1]["status"] == "stopped"


def test_drive_real_clock_pipe_with_watchdog() -> None:
    """Lines without t are live: a single one goes stale and the watchdog stops it."""
    r = armjog("drive", "--clock", "real", "--commands", "-", stdin='{"vx": 0.05, "vy": 0.0}\n')
    assert r.returncode == 0, r.stderr
    ticks = telemetry(r.stdout)
    assert ticks[-1]["status"] == "stopped" and ticks[-1]["alpha_rate"] == 0.0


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
    ):
        assert f"  {key}:" in r.stdout, key
    assert "known keys here" in r.stdout  # a hint with the unknown key


def test_check_config_ok_for_the_shipped_examples() -> None:
    for path in sorted(EXAMPLES.glob("*.toml")):
        if path.name.endswith(".program.toml"):
            continue
        r = armjog("check-config", str(path))
        assert r.returncode == 0 and r.stdout.strip().endswith("ok"), (path, r.stdout)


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
