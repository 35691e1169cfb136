"""``armjog run`` through the real entry point."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
ARMJOG = [sys.executable, "-m", "armjog.cli.main"]


def _armjog(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*ARMJOG, *args], cwd=cwd, capture_output=True, text=True, timeout=60)


def test_check_plans_and_moves_nothing() -> None:
    run = _armjog("run", str(EXAMPLES / "square.program.toml"), "--check")
    assert run.returncode == 0, run.stderr
    assert "square.program.toml (square and circle): ok, 6 steps, estimated" in run.stdout
    assert "nothing moved" in run.stdout
    assert "waypoints (4 points)" in run.stdout


def test_check_reports_a_missing_gripper_with_its_line() -> None:
    run = _armjog("run", str(EXAMPLES / "pick_and_place.program.toml"), "--check")
    assert run.returncode == 2
    assert "pick_and_place.program.toml:20: step 1 (gripper open)" in run.stderr
    assert "add a [joints.gripper] table" in run.stderr


def test_parse_errors_give_line_and_key(tmp_path: Path) -> None:
    prog = tmp_path / "bad.program.toml"
    prog.write_text('[[step]]\nmove_to = [0.1, 0.2]\n\n[[step]]\nline_to = "there"\n')
    run = _armjog("run", str(prog), "--check")
    assert run.returncode == 2
    assert f"{prog}:5: step 2: line_to: must be a point [x, y] in m" in run.stderr


def test_an_unreachable_step_stops_before_moving(tmp_path: Path) -> None:
    prog = tmp_path / "far.program.toml"
    prog.write_text("[[step]]\nmove_to = [-0.1, 0.2]\n[[step]]\nline_to = [-0.1, -0.1]\n")
    log = tmp_path / "log.jsonl"
    log.write_text('{"t": 0.0}\n')  # the log of an earlier run
    run = _armjog("run", str(prog), "--backend", "sim", "--clock", "sim", "--log", str(log))
    assert run.returncode == 2
    assert "far.program.toml:4: step 2 (line_to (-0.1, -0.1)): unreachable at" in run.stderr
    assert log.read_text() == '{"t": 0.0}\n'  # refused before anything moved: left as it was
    log.unlink()
    run = _armjog("run", str(prog), "--backend", "sim", "--clock", "sim", "--log", str(log))
    assert run.returncode == 2 and not log.exists()  # and none made


@pytest.mark.parametrize("command", ["run", "drive"])
def test_a_log_that_cannot_be_written_is_refused_before_anything_starts(
    tmp_path: Path, command: str
) -> None:
    target = str(EXAMPLES / "square.program.toml") if command == "run" else "--commands=-"
    for log, why in (
        (tmp_path / "no-such-folder" / "log.jsonl", "does not exist"),
        (tmp_path, "is a folder"),
    ):
        out = _armjog(command, target, "--backend", "sim", "--clock", "sim", "--log", str(log))
        assert out.returncode == 2, out.stderr
        assert out.stderr.startswith(f"armjog {command}: error: --log: "), out.stderr
        assert str(log) in out.stderr and "Traceback" not in out.stderr, out.stderr
        if command == "run":
            assert why in out.stderr, out.stderr


def test_run_on_the_simulated_arm_with_progress_and_log(tmp_path: Path) -> None:
    log = tmp_path / "pp.jsonl"
    run = _armjog(
        "run",
        str(EXAMPLES / "pick_and_place.program.toml"),
        "--config",
        str(EXAMPLES / "so101_planar_feetech.toml"),
        "--backend",
        "sim",
        "--clock",
        "sim",
        "--log",
        str(log),
    )
    assert run.returncode == 0, run.stderr
    assert "step 1/11: gripper open" in run.stderr
    assert "step 7/11: over the bin" in run.stderr
    assert "done, 11 steps" in run.stderr
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert records[-1]["x"] == pytest.approx(0.175, abs=1e-6)
    assert records[-1]["y"] == pytest.approx(0.033, abs=1e-6)
    assert {r["status"] for r in records} <= {"ok", "stopped", "near_singular"}


def test_sim_clock_needs_the_sim_backend() -> None:
    run = _armjog(
        "run",
        str(EXAMPLES / "pick_and_place.program.toml"),
        "--config",
        str(EXAMPLES / "so101_planar_feetech.toml"),
        "--clock",
        "sim",
    )
    assert run.returncode == 2 and "add --backend sim" in run.stderr  # a usage error


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_termination_signal_stops_the_arm_on_its_path(tmp_path: Path, sig: int) -> None:
    """kill, systemd or a closed SSH session: stopped like Ctrl-C, not killed mid-move."""
    log = tmp_path / "run.jsonl"
    program = str(EXAMPLES / "square.program.toml")
    proc = subprocess.Popen(
        [*ARMJOG, "run", program, "--backend", "sim", "--log", str(log), "--quiet"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 30
        moving = False
        while not moving and time.monotonic() < deadline:  # wait until the arm moves
            time.sleep(0.1)
            lines = log.read_text().splitlines() if log.exists() else []
            moving = bool(lines) and json.loads(lines[-1])["alpha_rate"] != 0.0
        assert moving, "the program never started moving"
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted; stopping on the path" in err
    last = json.loads(log.read_text().splitlines()[-1])
    assert last["alpha_rate"] == 0.0 and last["beta_rate"] == 0.0


def _readme_section() -> str:
    text = (ROOT / "docs" / "moves.md").read_text(encoding="utf-8")
    start = text.index("<!-- section: moves -->")
    return text[start : text.index("<!-- end section: moves -->", start)]


def test_readme_refusal_is_what_armjog_prints(tmp_path: Path) -> None:
    section = _readme_section()
    shown = next(line for line in section.splitlines() if line.startswith("armjog run: error:"))
    (tmp_path / "far.program.toml").write_text(
        "[[step]]\nmove_to = [-0.1, 0.2]\n[[step]]\nline_to = [-0.1, -0.1]\n"
    )
    run = _armjog("run", "far.program.toml", "--check", cwd=tmp_path)
    assert run.returncode == 2
    assert run.stderr.strip() == shown


def test_readme_program_plans(tmp_path: Path) -> None:
    section = _readme_section()
    start = section.index("```toml\n") + len("```toml\n")
    (tmp_path / "readme.program.toml").write_text(section[start : section.index("```", start)])
    run = _armjog("run", "readme.program.toml", "--check", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert "ok, 5 steps" in run.stdout
