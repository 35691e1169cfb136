"""The server's side of the page in 3D, on a real uvicorn over loopback: the arm as
/api/state and the welcome describe it, a jog's vz and pitch_dps routed to the loop
(and refused, stopping the arm, where the arm lacks the axis), and a target's z."""

from __future__ import annotations

import json
import math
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
