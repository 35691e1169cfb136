"""The server's side of the page in 3D, on a real uvicorn over loopback: the arm as
/api/state and the welcome describe it, a jog's vz and pitch_dps routed to the loop
(and refused, stopping the arm, where the arm lacks the axis), and a target's z."""

from __future__ import annotations

import json
import math
import signal
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from websockets.sync.client import connect

from armjog.config import load_config
from armjog.server.runner import BackgroundServer
from browser_support import (
    TIMEOUT_S,
    api_state,
    recv_until,
    running_server,
    wait_at_rest,
    wait_until,
    ws_url,
)
from cli_support import armjog

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture
def so101() -> Iterator[BackgroundServer]:
    with running_server(config=load_config(EXAMPLES / "so101_feetech.toml")) as s:
        yield s


@pytest.fixture
def mearm() -> Iterator[BackgroundServer]:
    with running_server(config=load_config(EXAMPLES / "mearm_pca9685.toml")) as s:
        yield s


def test_the_state_and_the_welcome_describe_the_arm(
    server: BackgroundServer, so101: BackgroundServer
) -> None:
    planar = api_state(server)["arm"]
    assert planar["kind"] == "planar" and planar["task"] == ["x", "y"]
    spatial = api_state(so101)["arm"]
    assert spatial["kind"] == "cylindrical"
    assert spatial["task"] == ["x", "y", "z", "pitch"]
    assert spatial["model_joints"] == ["shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex"]
    assert spatial["spatial"]["tool_length_m"] == pytest.approx(0.1592)
    assert spatial["spatial"]["roles"]["gripper"] == "gripper"
    with connect(ws_url(so101), open_timeout=TIMEOUT_S) as ws:
        hello = recv_until(ws, lambda m: m["type"] == "welcome")
    assert hello["arm"]["kind"] == "cylindrical" and hello["arm"]["task"][2] == "z"


def test_vz_and_pitch_dps_move_a_spatial_arm(so101: BackgroundServer) -> None:
    t0 = wait_at_rest(so101)
    with connect(ws_url(so101), open_timeout=TIMEOUT_S) as ws:
        recv_until(ws, lambda m: m["type"] == "welcome")

        def jog_until(message: dict[str, float], done: object, what: str) -> None:
            def step() -> bool:
                ws.send(json.dumps({"type": "jog", "vx": 0.0, "vy": 0.0, **message}))
                return bool(done())  # type: ignore[operator]

            wait_until(step, what=what)

        jog_until({"vz": 0.03}, lambda: so101.loop.telemetry["z"] > t0["z"] + 0.01, "z to rise")
        ws.send('{"type": "stop"}')
        t1 = wait_at_rest(so101)
        assert math.hypot(t1["x"] - t0["x"], t1["y"] - t0["y"]) < 0.002
        assert abs(t1["pitch"] - t0["pitch"]) < math.radians(0.1)
        jog_until(
            {"pitch_dps": 20.0},
            lambda: so101.loop.telemetry["pitch"] > t1["pitch"] + math.radians(5),
            "the pitch to turn up",
        )
        ws.send('{"type": "stop"}')
        t2 = wait_at_rest(so101)
        assert math.dist((t2["x"], t2["y"], t2["z"]), (t1["x"], t1["y"], t1["z"])) < 0.002


def test_an_axis_the_arm_lacks_is_refused_naming_it_and_stops_the_arm(
    server: BackgroundServer, mearm: BackgroundServer
) -> None:
    for target, message, field in (
        (server, {"vz": 0.02}, "vz"),
        (mearm, {"pitch_dps": 10.0}, "pitch_dps"),
    ):
        with connect(ws_url(target), open_timeout=TIMEOUT_S) as ws:
            recv_until(ws, lambda m: m["type"] == "welcome")
            ws.send(json.dumps({"type": "jog", "vx": 0.02, "vy": 0.0}))
            ws.send(json.dumps({"type": "jog", "vx": 0.02, "vy": 0.0, **message}))
            error = recv_until(ws, lambda m: m["type"] == "error")
            assert error["code"] == "invalid" and error["stopped"] is True
            assert error["message"].startswith(f"{field}: "), error
            rest = wait_at_rest(target)
            assert rest["status"] == "rejected", rest["status"]
    # Zero is accepted on every arm.
    with connect(ws_url(server), open_timeout=TIMEOUT_S) as ws:
        recv_until(ws, lambda m: m["type"] == "welcome")
        ws.send(json.dumps({"type": "jog", "vx": 0.0, "vy": 0.02, "vz": 0.0, "pitch_dps": 0.0}))
        wait_until(lambda: server.loop.telemetry["status"] != "rejected", what="a jog")


def test_a_bad_pitch_rate_is_refused_in_words(server: BackgroundServer) -> None:
    with connect(ws_url(server), open_timeout=TIMEOUT_S) as ws:
        recv_until(ws, lambda m: m["type"] == "welcome")
        ws.send('{"type": "jog", "vx": 0, "vy": 0, "pitch_dps": 1e308}')
        error = recv_until(ws, lambda m: m["type"] == "error")
    assert "pitch_dps must be within" in error["message"] and "deg/s" in error["message"]


def test_a_targets_z_is_refused_on_a_planar_arm_and_needed_on_a_spatial_one(
    server: BackgroundServer, so101: BackgroundServer
) -> None:
    r = httpx.post(
        server.base + "/api/target/preview", json={"x": 0.1, "y": 0.2, "z": 0.1}, timeout=TIMEOUT_S
    )
    assert r.status_code == 422 and r.json()["error"].startswith("z: this arm is planar")
    r = httpx.post(so101.base + "/api/target/preview", json={"x": 0.2, "y": 0.0}, timeout=TIMEOUT_S)
    assert r.status_code == 422 and "missing 'z'" in r.json()["error"]


@pytest.mark.parametrize("command", [["sim"], ["serve", "--backend", "sim"]])
def test_sim_and_serve_run_a_spatial_arm(command: list[str]) -> None:
    """``armjog sim`` and ``armjog serve`` through the real entry point with the SO-101
    file: the page's state says cylindrical, a vz jog raises the tool, SIGTERM stops."""
    config = str(EXAMPLES / "so101_feetech.toml")
    with armjog(*command, "--config", config, "--no-browser", "--port", "0") as running:
        url = running.wait_for(r"open (http://\S+)").group(1)
        state = httpx.get(url + "api/state", timeout=TIMEOUT_S).json()
        assert state["arm"]["kind"] == "cylindrical"
        z0 = state["telemetry"]["z"]
        with connect(url.replace("http://", "ws://") + "ws", open_timeout=TIMEOUT_S) as ws:
            recv_until(ws, lambda m: m["type"] == "welcome")
            end = time.monotonic() + 0.6
            while time.monotonic() < end:
                ws.send(json.dumps({"type": "jog", "vx": 0.0, "vy": 0.0, "vz": 0.03}))
                time.sleep(0.025)
            moved = recv_until(
                ws, lambda m: m["type"] == "state" and m["telemetry"]["z"] > z0 + 0.005
            )
            assert moved["telemetry"]["z"] > z0
        running.process.send_signal(signal.SIGTERM)
        assert running.finish() == 0, running.output
    assert "Traceback" not in running.output, running.output
