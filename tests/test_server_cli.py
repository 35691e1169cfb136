"""``armjog sim`` and ``armjog serve`` through the real entry point, in a subprocess."""

from __future__ import annotations

import json
import re
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

import httpx
import pytest
from websockets.sync.client import connect

from armjog.cli.main import main
from armjog.server.runner import load_tls
from browser_support import TIMEOUT_S
from cli_support import Running, armjog, forbid_start
from tls_support import make_certificate

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "desk_arm.toml"
TOKEN = "cli-test-token-0123456789abcdef"


def url_of(running: Running) -> str:
    return running.wait_for(r"open (http://\S+)").group(1)


def drive_briefly(ws_url: str, seconds: float = 0.3) -> None:
    with connect(ws_url, open_timeout=TIMEOUT_S, max_queue=None) as ws:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            ws.send(json.dumps({"type": "jog", "vx": 0.05, "vy": 0.0}))
            time.sleep(0.025)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_sim_serves_the_page_and_a_signal_stops_the_arm_first(sig: signal.Signals) -> None:
    with armjog("sim", "--no-browser", "--port", "0") as running:
        url = url_of(running)
        assert re.fullmatch(r"http://127\.0\.0\.1:\d+/", url)
        assert "token" not in url
        state = httpx.get(url + "api/state", timeout=TIMEOUT_S).json()
        assert state["server"]["backend"] == "sim"
        ws_url = url.replace("http://", "ws://") + "ws"
        with connect(ws_url, open_timeout=TIMEOUT_S, max_queue=None) as ws:
            for _ in range(12):  # moving when the signal arrives
                ws.send(json.dumps({"type": "jog", "vx": 0.05, "vy": 0.0}))
                time.sleep(0.025)
            running.process.send_signal(sig)
            for _ in range(4):
                try:
                    ws.send(json.dumps({"type": "jog", "vx": 0.05, "vy": 0.0}))
                except Exception:
                    break
                time.sleep(0.025)
        assert running.finish() == 0, running.output
    out = running.output
    assert "arm stopped at alpha" in out and "backend closed" in out, out
    assert "still moving" not in out and "Traceback" not in out, out


def test_serve_off_loopback_needs_the_token_and_never_logs_it() -> None:
    with armjog(
        "serve",
        "--config",
        str(EXAMPLE),
        "--host",
        "127.0.0.2",
        "--port",
        "0",
        "--no-browser",
        "-v",
    ) as running:
        url = url_of(running)
        m = re.fullmatch(r"(http://127\.0\.0\.2:\d+)/\?token=([A-Za-z0-9_\-]+)", url)
        assert m, url
        base, token = m.groups()
        assert httpx.get(base + "/", timeout=TIMEOUT_S).status_code == 401
        assert httpx.get(base + "/api/state", timeout=TIMEOUT_S).status_code == 401
        assert httpx.get(url, timeout=TIMEOUT_S).status_code == 200
        assert httpx.get(f"{base}/api/state?token={token}", timeout=TIMEOUT_S).status_code == 200
        ws_base = base.replace("http://", "ws://") + "/ws"
        with pytest.raises(Exception, match="403"):
            connect(ws_base, open_timeout=TIMEOUT_S)
        drive_briefly(f"{ws_base}?token={token}")
        running.wait_for(r'"WebSocket /ws\?token=<redacted>"')  # the access log, redacted
        running.wait_for(r'"GET /\?token=<redacted> HTTP/1.1" 200')
        running.process.send_signal(signal.SIGTERM)
        assert running.finish() == 0, running.output
    out = running.output
    assert out.count(token) == 1, out  # only in the URL printed at start
    assert "arm stopped at alpha" in out


def test_a_given_token_is_used_and_not_printed() -> None:
    with armjog("sim", "--no-browser", "--port", "0", env={"ARMJOG_TOKEN": TOKEN}) as running:
        url = url_of(running)
        assert "token" not in url
        running.wait_for(r"add \?token=<your token>")
        assert httpx.get(url, timeout=TIMEOUT_S).status_code == 401
        assert httpx.get(f"{url}?token={TOKEN}", timeout=TIMEOUT_S).status_code == 200
        running.process.send_signal(signal.SIGTERM)
        assert running.finish() == 0
    assert TOKEN not in running.output


def test_a_percent_encoded_token_is_accepted_and_never_logged() -> None:
    encoded = "".join(f"%{ord(c):02x}" for c in TOKEN)
    with armjog("sim", "--no-browser", "--port", "0", "-v", env={"ARMJOG_TOKEN": TOKEN}) as running:
        port = int(url_of(running).rsplit(":", 1)[1].strip("/"))
        with socket.create_connection(("127.0.0.1", port), timeout=TIMEOUT_S) as s:
            s.sendall(
                f"GET /?%74oken={encoded} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
                "Connection: close\r\n\r\n".encode()
            )
            assert s.recv(64).startswith(b"HTTP/1.1 200")
        running.wait_for(r'"GET /\?token=<redacted> HTTP/1.1" 200')  # the access log
        running.process.send_signal(signal.SIGTERM)
        assert running.finish() == 0, running.output
    out = running.output
    for form in (TOKEN, encoded, encoded.upper(), encoded[3:]):
        assert form not in out, out


def test_sigterm_twice_still_shuts_down_cleanly() -> None:
    # `timeout` sends SIGTERM to the process and then to its process group: twice.
    with armjog("sim", "--no-browser", "--port", "0") as running:
        url_of(running)
        running.process.send_signal(signal.SIGTERM)
        time.sleep(0.05)  # after the first was handled, before the shutdown is done
        running.process.send_signal(signal.SIGTERM)
        assert running.finish() == 0, running.output
    assert "Traceback" not in running.output and "CancelledError" not in running.output
    assert "arm stopped at alpha" in running.output


def test_the_token_can_come_from_a_file(tmp_path: Path) -> None:
    path = tmp_path / "token"
    path.write_text(TOKEN + "\n")
    with armjog("sim", "--no-browser", "--port", "0", "--token-file", str(path)) as running:
        url = url_of(running)
        assert httpx.get(url, timeout=TIMEOUT_S).status_code == 401
        assert httpx.get(f"{url}?token={TOKEN}", timeout=TIMEOUT_S).status_code == 200
        running.process.send_signal(signal.SIGTERM)
        assert running.finish() == 0
    assert TOKEN not in running.output


@pytest.mark.parametrize(
    ("args", "rc", "message"),
    [
        (["serve", "--no-browser"], 2, "serve needs --config FILE"),
        (["sim", "--no-browser", "--token", "short"], 2, "too easy to guess"),
        (["sim", "--no-browser", "--token", "aaaaaaaaaaaaaaaa"], 2, "at least 128 bits"),
        (["sim", "--no-browser", "--token-file", "no-such-file"], 2, "cannot read the token"),
        (["sim", "--no-browser", "--port", "70000"], 2, "within 0..65535"),
        (["serve", "--config", "nope.toml", "--no-browser"], 2, "cannot read"),
    ],
)
def test_bad_arguments_are_explained(
    args: list[str],
    rc: int,
    message: str,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv("ARMJOG_TOKEN", raising=False)
    assert main(args) == rc
    assert message in capsys.readouterr().err


def test_a_taken_port_is_explained(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert main(["sim", "--no-browser", "--port", str(port)]) == 1
    err = capsys.readouterr().err
    assert "cannot listen on 127.0.0.1" in err and "--port 0" in err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--tls-cert", "{cert}"], "--tls-cert needs --tls-key FILE"),
        (["--tls-key", "{key}"], "--tls-key needs --tls-cert FILE"),
        (["--tls-cert", "{missing}", "--tls-key", "{key}"], "--tls-cert: cannot read {missing}"),
        (["--tls-cert", "{cert}", "--tls-key", "{missing}"], "--tls-key: cannot read {missing}"),
        (["--tls-cert", "{garbage}", "--tls-key", "{key}"], "is not a PEM certificate"),
        (["--tls-cert", "{cert}", "--tls-key", "{garbage}"], "is not a PEM private key"),
        (["--tls-cert", "{cert}", "--tls-key", "{cert}"], "is not a PEM private key"),
    ],
)
@pytest.mark.parametrize("command", ["sim", "serve"])
def test_tls_flags_are_checked_before_anything_starts(
    command: str,
    args: list[str],
    message: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv("ARMJOG_TOKEN", raising=False)

    forbid_start(monkeypatch, "the TLS files")
    cert = make_certificate(tmp_path)
    garbage = tmp_path / "garbage.pem"
    garbage.write_text("not PEM at all\n")
    paths = {
        "cert": str(cert.cert),
        "key": str(cert.key),
        "missing": str(tmp_path / "missing.pem"),
        "garbage": str(garbage),
    }
    prefix = [command, "--no-browser"] + (["--config", str(EXAMPLE)] if command == "serve" else [])
    assert main([*prefix, *(a.format(**paths) for a in args)]) == 2
    err = capsys.readouterr().err
    assert f"armjog {command}: error: " in err and message.format(**paths) in err, err


def test_help_tells_how_to_make_a_certificate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["sim", "--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert "--tls-cert FILE" in out and "--tls-key FILE" in out
    assert "secure context" in out
    commands = [line.strip() for line in out.splitlines() if line.strip().startswith("openssl ")]
    assert len(commands) == 1, out  # one line, to copy
    assert "armjog sim --host 0.0.0.0 --tls-cert armjog-cert.pem --tls-key armjog-key.pem" in out
    if shutil.which("openssl") is None:  # the text is checked; the command where it can run
        return
    done = subprocess.run(
        commands[0], shell=True, cwd=tmp_path, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    load_tls(tmp_path / "armjog-cert.pem", tmp_path / "armjog-key.pem")  # a usable pair
