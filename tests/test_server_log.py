"""``armjog sim --log`` and ``armjog serve --log``: a session driven from the page (here
over its WebSocket) recorded one JSON line per control tick, as ``armjog drive --log``
writes it, so ``armjog teach`` (and ``plot log``, ``animate``) can use it.

The end-to-end tests run the real command in a subprocess on loopback and stop it with
a signal; the others check :class:`~armjog.server.runner.TelemetryLog` and the flag's
errors in-process.
"""

from __future__ import annotations

import errno
import io
import json
import math
import re
import signal
import socket
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from websockets.sync.client import connect

from armjog.cli import drive_cmd
from armjog.cli.main import main
from armjog.config import ArmConfig, default_config
from armjog.control.clock import SimClock
from armjog.control.loop import JogLoop
from armjog.moves.program import parse_program
from armjog.moves.telemetry import load_telemetry, log_keys
from armjog.server.runner import LOG_WRITE_INTERVAL_S, TelemetryLog
from browser_support import TIMEOUT_S, wait_until
from cli_support import armjog, forbid_start
from jog_support import sim_loop
from test_moves_support import GRIPPER_ARM, arm

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "desk_arm.toml"


# ---------------------------------------------------------------------- the command
def jog(ws: Any, url: str, vx: float, vy: float, until: Any) -> None:
    """Hold a jog (resent at 40 Hz, as a page does) until the served arm's telemetry
    satisfies ``until`` (at most TIMEOUT_S), then let go. Not for a fixed time: on a
    loaded machine the loop gets fewer ticks, or a late jog lets the watchdog brake, and
    a fixed time covers less distance."""
    deadline = time.monotonic() + TIMEOUT_S
    while not until(httpx.get(url + "api/state", timeout=TIMEOUT_S).json()["telemetry"]):
        assert time.monotonic() < deadline, f"the jog ({vx}, {vy}) m/s did not get there"
        ws.send(json.dumps({"type": "jog", "vx": vx, "vy": vy}))
        time.sleep(0.025)
    ws.send(json.dumps({"type": "stop"}))


def rest(url: str) -> dict[str, Any]:
    """Wait until the served arm stands still; its telemetry then."""

    def still() -> dict[str, Any] | None:
        t: dict[str, Any] = httpx.get(url + "api/state", timeout=TIMEOUT_S).json()["telemetry"]
        return t if t["alpha_rate"] == 0.0 and t["beta_rate"] == 0.0 else None

    return wait_until(still, what="the arm to come to rest")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_session_jogged_over_the_websocket_is_recorded_and_taught(
    sig: signal.Signals, tmp_path: Path
) -> None:
    log = tmp_path / "session.jsonl"
    log.write_text("an earlier recording, overwritten\n")
    with armjog("sim", "--no-browser", "--port", "0", "--log", str(log)) as running:
        url = running.wait_for(r"open (http://\S+)").group(1)
        running.wait_for(rf"recording every tick in {re.escape(str(log))}")
        start = rest(url)
        ws_url = url.replace("http://", "ws://") + "ws"
        with connect(ws_url, open_timeout=TIMEOUT_S, max_queue=None) as ws:
            jog(ws, url, -0.05, 0.0, lambda t: t["x"] < start["x"] - 0.03)  # left
            rest(url)
            time.sleep(0.6)  # a rest: a wait in the taught program
            jog(ws, url, 0.0, -0.05, lambda t: t["y"] < start["y"] - 0.02)  # down
            end = rest(url)
        running.process.send_signal(sig)
        assert running.finish() == 0, running.output
    out = running.output
    assert "arm stopped at alpha" in out and "Traceback" not in out, out
    recorded = int(re.search(r"recorded (\d+) ticks in", out).group(1))  # type: ignore[union-attr]

    lines = log.read_text(encoding="utf-8").splitlines()
    assert len(lines) == recorded > 0
    assert all(list(json.loads(line)) == list(log_keys(default_config())) for line in lines)
    telemetry = load_telemetry(log)
    t = telemetry["t"]
    assert np.all(np.diff(t) > 0)
    # Every tick, from the first: the tick the state showed at rest is that line of the
    # log (the loop's clock times, so exact). This replaced a median interval within 20 %
    # of 5 ms, which a loaded machine stretched without a tick missing from the log.
    (at_end,) = np.flatnonzero(t == end["t"])
    assert at_end == end["tick"] - 1, (at_end, end["tick"])
    assert math.dist(telemetry.xy[0], (start["x"], start["y"])) < 1e-9
    assert math.dist(telemetry.xy[-1], (end["x"], end["y"])) < 1e-6
    assert end["x"] < start["x"] - 0.03 and end["y"] < start["y"] - 0.02  # it moved
    assert "ok" in telemetry.status and telemetry.status[-1] == "stopped"

    program = tmp_path / "taught.program.toml"
    assert main(["teach", str(log), "-o", str(program)]) == 0
    taught = parse_program(program.read_text(encoding="utf-8"), str(program))
    kinds = [step.kind for step in taught.steps]
    assert "wait_s" in kinds and len(kinds) >= 3, kinds
    assert main(["run", str(program), "--check"]) == 0  # and the desk arm can run it


# ---------------------------------------------------------------------- the flag
@pytest.mark.parametrize("command", ["sim", "serve"])
def test_help_mentions_the_log(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main([command, "--help"])
    assert exit_.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "--log FILE" in text and "armjog drive --log" in text and "armjog teach" in text


@pytest.mark.parametrize("where", ["missing/dir/session.jsonl", "."])
@pytest.mark.parametrize("command", ["sim", "serve"])
def test_a_log_that_cannot_be_written_is_refused_before_anything_starts(
    command: str,
    where: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv("ARMJOG_TOKEN", raising=False)

    forbid_start(monkeypatch, "the log")
    path = tmp_path / where
    config = ["--config", str(EXAMPLE)] if command == "serve" else []
    args = [command, *config, "--no-browser", "--port", "0", "--log", str(path)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert f"error: --log: cannot write {path}: " in err, err


def test_a_taken_port_leaves_an_earlier_recording_alone(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    earlier = tmp_path / "earlier.jsonl"
    earlier.write_text('{"t": 0.0}\n')
    fresh = tmp_path / "fresh.jsonl"
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = str(taken.getsockname()[1])
        for path in (earlier, fresh):
            assert main(["sim", "--no-browser", "--port", port, "--log", str(path)]) == 1
    assert "cannot listen on 127.0.0.1" in capsys.readouterr().err
    assert earlier.read_text() == '{"t": 0.0}\n'
    assert not fresh.exists()


# ---------------------------------------------------------------------- TelemetryLog
def sim_loop_and_clock(config: ArmConfig) -> tuple[JogLoop, SimClock]:
    clock = SimClock(config.rate_hz)
    return sim_loop(config, clock), clock


def ticks(loop: JogLoop, clock: SimClock, n: int) -> None:
    for _ in range(n):
        clock.sleep()
        loop.tick()


def test_the_lines_are_the_ones_drive_writes_with_every_joint_of_a_gripper_arm(
    tmp_path: Path,
) -> None:
    config = arm(GRIPPER_ARM)
    loop, clock = sim_loop_and_clock(config)
    path = tmp_path / "gripper.jsonl"
    log = TelemetryLog(path, log_keys(config)).start()
    drive_lines = io.StringIO()
    loop.add_listener(log)
    loop.add_listener(drive_cmd._Writer(drive_lines, config))  # what drive --log writes
    loop.connect()
    loop.jog(0.04, -0.03, hold=True)
    loop.set_joint("gripper", math.radians(60))
    ticks(loop, clock, 200)
    loop.stop()
    ticks(loop, clock, 100)
    loop.shutdown()
    log.close()
    assert log.error is None and log.lines == 300
    assert path.read_text(encoding="utf-8") == drive_lines.getvalue()
    recorded = load_telemetry(path)
    assert "gripper" in recorded.joints
    assert recorded.joints["gripper"][-1] == pytest.approx(math.radians(60), abs=1e-6)


class RecordingFile:
    """A file stand-in that notes which thread wrote, and can fail every write."""

    def __init__(self, real: Any, fail: OSError | None = None) -> None:
        self.real = real
        self.fail = fail
        self.writers: set[str] = set()
        self.text: list[str] = []

    def write(self, text: str) -> int:
        self.writers.add(threading.current_thread().name)
        if self.fail is not None:
            raise self.fail
        self.text.append(text)
        return len(text)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.real, name)


def a_tick() -> dict[str, Any]:
    loop, clock = sim_loop_and_clock(default_config())
    loop.connect()
    clock.sleep()
    return dict(loop.tick())


def test_the_loop_thread_only_queues_lines_and_close_writes_the_rest(tmp_path: Path) -> None:
    telemetry = a_tick()
    log = TelemetryLog(tmp_path / "session.jsonl", log_keys(default_config()))
    file = RecordingFile(log._file)
    log._file = file
    log.start()

    def loop_thread() -> None:
        for i in range(400):
            log({**telemetry, "t": i * 0.005})

    ticking = threading.Thread(target=loop_thread, name="armjog-loop")
    ticking.start()
    ticking.join()
    wait_until(lambda: file.text, timeout_s=10 * LOG_WRITE_INTERVAL_S, what="a write")
    log({**telemetry, "t": 2.0})  # queued after the writer's last round...
    log.close()  # ...and written by close
    log.close()  # again: nothing more
    log({**telemetry, "t": 3.0})  # after close: dropped
    assert "armjog-loop" not in file.writers
    assert file.writers <= {"armjog-log", threading.current_thread().name}
    lines = "".join(file.text).splitlines()
    assert len(lines) == log.lines == 401
    assert [json.loads(line)["t"] for line in lines[-2:]] == [399 * 0.005, 2.0]


def test_a_failing_write_ends_the_recording_once_not_the_loop(tmp_path: Path) -> None:
    telemetry = a_tick()
    log = TelemetryLog(tmp_path / "full.jsonl", log_keys(default_config()))
    log._file = RecordingFile(log._file, fail=OSError(errno.ENOSPC, "No space left on device"))
    errors: list[str] = []
    log.on_error = errors.append
    log.start()
    log(telemetry)
    wait_until(lambda: log.error, timeout_s=10 * LOG_WRITE_INTERVAL_S, what="the failure")
    log(telemetry)  # dropped, not raised: the loop goes on
    log.close()
    assert errors == [f"writing {tmp_path / 'full.jsonl'} failed: No space left on device"]
    assert log.error == errors[0] and log.lines == 0
