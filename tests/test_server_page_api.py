"""What the page's jog panel needs from the server, over the real socket and HTTP: joint
jogs through the same loop and limits, the gripper, Home, the jog lease, the refusal's
limit, and a tab's name in its label."""

from __future__ import annotations

import json
import math
import re
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from websockets.sync.client import connect

from armjog.config import default_config, load_config
from armjog.server.refusal import refusal
from armjog.server.runner import BackgroundServer
from browser_support import TIMEOUT_S, recv_until, running_server, wait_at_rest, ws_url
from test_moves_support import GRIPPER_ARM, SERIAL_ARM, arm

DEG = math.radians(1.0)


@contextmanager
def driver(server: BackgroundServer, query: str = "") -> Iterator[tuple[Any, str]]:
    """A socket (the first one drives) and its client key."""
    with connect(ws_url(server) + query, origin=server.base, open_timeout=TIMEOUT_S) as ws:
        yield ws, recv_until(ws, lambda m: m["type"] == "client_key")["key"]


def hold(ws: Any, message: dict[str, Any], seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        ws.send(json.dumps(message))
        time.sleep(0.025)


def test_joint_jog_turns_one_joint_and_holds_the_other() -> None:
    with running_server() as server, driver(server) as (ws, _):
        before = dict(server.loop.targets)
        hold(ws, {"type": "joint_jog", "joint": "beta", "rate": -30 * DEG}, 0.6)
        ws.send(json.dumps({"type": "stop"}))
        after = wait_at_rest(server)
        turned = math.degrees(after["beta"] - before["beta"])
        assert -25.0 < turned < -8.0, turned
        assert abs(after["alpha"] - before["alpha"]) < 0.5 * DEG
        # Through the same limits: alpha driven into its maximum (180°) stops there.
        hold(ws, {"type": "joint_jog", "joint": "alpha", "rate": 90 * DEG}, 2.5)
        t = server.loop.telemetry
        assert t["status"] == "at_limit" and t["limit"], t
        assert t["alpha"] <= math.pi + 1e-9
        ws.send(json.dumps({"type": "joint_jog", "joint": "wrist", "rate": 0.1}))
        error = recv_until(ws, lambda m: m["type"] == "error")
        assert "unknown joint 'wrist'" in error["message"] and "alpha, beta" in error["message"]


def test_a_jog_holds_for_the_servers_jog_timeout_and_no_longer() -> None:
    with running_server() as server:
        state = httpx.get(server.base + "/api/state", timeout=TIMEOUT_S).json()
        lease = state["server"]["jog_timeout_s"]
        assert lease == max(0.25, default_config().command_timeout)
        with driver(server) as (ws, _):
            ticks: list[tuple[float, str]] = []
            server.loop.add_listener(lambda t: ticks.append((time.monotonic(), t["status"])))
            ws.send(json.dumps({"type": "jog", "vx": 0.02, "vy": 0.0}))
            sent = time.monotonic()
            time.sleep(lease + 0.2)
            first = next(at for at, status in ticks if status == "timeout")
            assert lease - 0.03 < first - sent < lease + 0.1, first - sent


def test_gripper_opens_and_closes_and_an_arm_without_one_says_so() -> None:
    with running_server(config=arm(GRIPPER_ARM)) as server, driver(server) as (ws, _):
        ws.send(json.dumps({"type": "gripper", "action": "open"}))
        time.sleep(0.2)
        ws.send(json.dumps({"type": "alive"}))
        deadline = time.monotonic() + TIMEOUT_S
        while abs(server.loop.targets["gripper"] - 90 * DEG) > 1e-9:
            assert time.monotonic() < deadline
            time.sleep(0.02)
        ws.send(json.dumps({"type": "gripper", "action": "close"}))
        while abs(server.loop.targets["gripper"]) > 1e-9:
            assert time.monotonic() < deadline
            time.sleep(0.02)
    with running_server() as server, driver(server) as (ws, _):
        ws.send(json.dumps({"type": "gripper", "action": "open"}))
        error = recv_until(ws, lambda m: m["type"] == "error")
        assert "no joint named 'gripper'" in error["message"]


def test_home_previews_then_goes_to_the_start_pose() -> None:
    with running_server(config=arm(GRIPPER_ARM)) as server, driver(server) as (ws, key):
        hold(ws, {"type": "jog", "vx": -0.08, "vy": -0.05}, 0.8)
        hold(ws, {"type": "joint_jog", "joint": "gripper", "rate": 60 * DEG}, 0.4)
        ws.send(json.dumps({"type": "stop"}))
        wait_at_rest(server)
        preview = httpx.post(server.base + "/api/home/preview", json={}, timeout=TIMEOUT_S)
        answer = preview.json()
        assert answer["ok"] and answer["duration_s"] > 0.1, answer
        assert answer["path"][-1] == pytest.approx([0.025, 0.3031], abs=1e-4)
        refused = httpx.post(server.base + "/api/home/go", json={}, timeout=TIMEOUT_S)
        assert refused.status_code == 403  # driver only
        go = httpx.post(
            server.base + "/api/home/go",
            json={},
            headers={"x-armjog-client": key},
            timeout=TIMEOUT_S,
        ).json()
        assert go["ok"] and go["move"]["name"] == "home (the start pose)", go
        deadline = time.monotonic() + TIMEOUT_S
        while (server.arm_server.moves.describe() or {}).get("state") != "finished":
            assert time.monotonic() < deadline
            ws.send(json.dumps({"type": "alive"}))
            time.sleep(0.05)
        rest = wait_at_rest(server)
        start = server.loop.config.start
        assert rest["alpha"] == pytest.approx(start["alpha"], abs=1e-6)
        assert rest["beta"] == pytest.approx(start["beta"], abs=1e-6)
        assert server.loop.targets["gripper"] == pytest.approx(start["gripper"], abs=1e-9)


def test_a_refused_target_names_the_limit_that_keeps_the_tip_from_it() -> None:
    desk = default_config()
    far = refusal(desk, (0.3, 0.25))
    assert far["limit"] == "reach" and far["side"] == "max"
    assert far["bound_m"] == pytest.approx(0.35) and far["distance_m"] == pytest.approx(
        0.3905, 1e-3
    )
    near = refusal(desk, (0.01, 0.01))
    assert near["limit"] == "reach" and near["side"] == "min"
    assert refusal(desk, (0.2, -0.02))["limit"] == "workspace.floor_m"
    joint = refusal(desk, (-0.2, 0.0))
    assert joint["limit"] == "joints.beta.max_deg"
    assert joint["would_deg"] == pytest.approx(247.98, abs=0.01) and joint[
        "bound_deg"
    ] == pytest.approx(210)
    serial = arm(SERIAL_ARM)
    assert serial.box is not None
    assert refusal(serial, (serial.box.x_max + 0.01, 0.1))["limit"] in ("workspace.box", "reach")
    with running_server() as server:
        answer = httpx.post(
            server.base + "/api/target/preview", json={"x": 0.3, "y": 0.25}, timeout=TIMEOUT_S
        ).json()
        assert not answer["ok"] and answer["refusal"]["limit"] == "reach"


def test_a_tabs_name_is_in_its_label() -> None:
    with running_server() as server, driver(server, "?tab=K7"), driver(server, "?tab=a%20b"):
        labels = [c.label for c in server.arm_server.session.clients]
        assert labels[0].endswith(" · tab K7")
        assert "tab" not in labels[1]  # not a name: left out


def test_every_example_arm_gets_a_refusal_for_any_point_without_raising() -> None:
    """On every example arm, planar and spatial, a grid of points each gets an answer
    that names a limit the page has words for (or says the way there is blocked), and
    the spatial arms' reach refusals name the nearest point the tip reaches."""
    examples = Path(__file__).resolve().parents[1] / "examples"
    known = re.compile(
        r"reach|workspace\.floor_m|workspace\.box|workspace\.keep_out_radius_m"
        r"|joints\.\w+\.(min|max)_deg|arm\.link_angle_(min|max)_deg"
    )
    for path in sorted(examples.glob("*.toml")):
        if path.name.endswith(".program.toml"):
            continue
        config = load_config(path)
        spatial = config.spatial is not None
        model = config.spatial_model
        heights = (-0.05, 0.02, 0.1, 0.25, 0.5) if spatial else (None,)
        for x in (-0.5, -0.2, -0.05, 0.0, 0.03, 0.15, 0.3, 0.5):
            for y in (-0.2, -0.01, 0.0, 0.05, 0.2, 0.4):
                for z in heights:
                    point = (x, y) if z is None else (x, y, z)
                    out = refusal(config, point, "", 0.0)
                    assert out["limit"] is None or known.fullmatch(out["limit"]), (path, out)
                    assert out.get("on_the_way") or out["limit"], (path.name, point, out)
                    if out["limit"] == "reach" and model is not None:
                        # the nearest point is reachable, and no nearer than the gap
                        near = np.array([*out["nearest_m"], 0.0][: len(model.task_names)])
                        assert np.allclose(model.project_reach(near), near, atol=1e-9)
                        gap = float(np.linalg.norm(near[:3] - np.array(point)))
                        assert gap == pytest.approx(out["gap_m"], abs=1e-9)


def test_a_spatial_arms_refused_target_is_answered_in_its_own_geometry() -> None:
    """A target the SO-101 cannot reach gets a refusal on its own model (the server
    took the planar pair's x and y and failed with a server error on a spatial arm)."""
    config = load_config(Path(__file__).resolve().parents[1] / "examples" / "so101_feetech.toml")
    with running_server(config=config) as server:
        cases = [
            ({"x": 0.1, "y": 0.05, "z": 0.6}, "reach"),  # high above the shoulder's reach
            ({"x": 0.2, "y": 0.0, "z": 0.005}, "workspace.floor_m"),
            ({"x": 0.15, "y": 0.1, "z": 0.15}, "joints.shoulder_lift.max_deg"),
        ]
        for target, limit in cases:
            r = httpx.post(server.base + "/api/target/preview", json=target, timeout=TIMEOUT_S)
            assert r.status_code == 200, (target, r.status_code, r.text)
            answer = r.json()
            assert not answer["ok"] and answer["refusal"]["limit"] == limit, (target, answer)
        far = httpx.post(
            server.base + "/api/target/preview", json=cases[0][0], timeout=TIMEOUT_S
        ).json()["refusal"]
        assert far["side"] == "max" and far["from"] == "shoulder"
        assert far["gap_m"] == pytest.approx(0.236, abs=0.002)
