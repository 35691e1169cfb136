"""The session (who drives), the per-client bounds, and the workspace picture."""

from __future__ import annotations

import asyncio
import base64
import json
import math

import numpy as np
import pytest

from armjog.config import default_config, parse_config
from armjog.control.settings import jog_settings
from armjog.server.region import allowed, reachable_grid, singular_rings, workspace_picture
from armjog.server.session import (
    MAX_PENDING_NOTICES,
    Outbox,
    Session,
    TokenBucket,
    client_label,
)


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_token_bucket_allows_bursts_then_the_rate() -> None:
    clock = FakeClock()
    bucket = TokenBucket(rate_hz=10.0, burst=5, clock=clock)
    assert [bucket.take() for _ in range(7)] == [True] * 5 + [False] * 2
    clock.t += 0.1  # one token back
    assert bucket.take() and not bucket.take()
    clock.t += 100.0  # refills to the burst, not beyond
    assert sum(bucket.take() for _ in range(20)) == 5


def notices(outbox: Outbox) -> list[dict]:  # type: ignore[type-arg]
    return [json.loads(text) for text in asyncio.run(outbox.get())]


def test_first_client_drives_others_view() -> None:
    session = Session()
    a = session.join("a")
    b = session.join("b")
    assert a is not None and b is not None
    assert session.is_driver(a) and not session.is_driver(b)
    assert notices(a.outbox)[0] == {**notices_welcome(a.id, "a"), "role": "driver"}
    assert notices(b.outbox)[0]["role"] == "viewer"
    assert session.describe()["driver"] == {"id": a.id, "label": "a"}
    assert session.describe()["clients"] == 2


def notices_welcome(client_id: int, label: str) -> dict:  # type: ignore[type-arg]
    from armjog.server import schema

    return schema.welcome({"id": client_id, "label": label}, "driver")


def test_take_over_swaps_roles_and_tells_both() -> None:
    session = Session()
    a, b = session.join("a"), session.join("b")
    assert a is not None and b is not None
    notices(a.outbox), notices(b.outbox)
    version = session.version
    assert session.take_over(b) is True
    assert session.is_driver(b) and session.version > version
    assert notices(a.outbox) == [{"type": "role", "role": "viewer", "reason": "b took over"}]
    assert notices(b.outbox) == [
        {"type": "role", "role": "driver", "reason": "you took over from a"}
    ]
    assert session.take_over(b) is False  # already driving


def test_when_the_driver_leaves_nobody_drives_until_someone_asks() -> None:
    session = Session()
    a, b = session.join("a"), session.join("b")
    assert a is not None and b is not None
    assert session.leave(a) is True
    assert session.driver is None and not session.is_driver(b)
    assert session.leave(b) is False
    c = session.join("c")
    assert c is not None and session.is_driver(c)  # a newcomer to an empty seat drives


def test_release_frees_the_seat() -> None:
    session = Session()
    a = session.join("a")
    assert a is not None
    assert session.release(a, "done") is True
    assert session.driver is None
    assert session.release(a, "again") is False


def test_session_refuses_clients_beyond_the_limit() -> None:
    session = Session(max_clients=2)
    assert session.join("a") and session.join("b")
    assert session.join("c") is None
    assert session.describe()["clients"] == 2


def test_outbox_keeps_only_the_newest_state_and_a_bounded_number_of_notices() -> None:
    outbox = Outbox()
    for i in range(MAX_PENDING_NOTICES + 10):
        outbox.put_notice({"n": i})
    for i in range(100):
        outbox.put_state(f"state {i}")
    batch = asyncio.run(outbox.get())
    assert len(batch) == MAX_PENDING_NOTICES + 1
    assert json.loads(batch[0]) == {"n": 10}  # the oldest were dropped
    assert batch[-1] == "state 99"
    outbox.close()
    assert asyncio.run(outbox.get()) == []


def test_outbox_sends_in_the_order_things_were_put() -> None:
    # A state made before a "move" notice must not arrive after it: the page would
    # take the older state's "no move" as news and hide the move it was just told of.
    outbox = Outbox()
    outbox.put_state("state 1")
    outbox.put_state("state 2")
    outbox.put_notice({"type": "move"})
    outbox.put_state("state 3")
    batch = asyncio.run(outbox.get())
    assert batch == ["state 2", json.dumps({"type": "move"}), "state 3"]


@pytest.mark.parametrize(
    ("agent", "label"),
    [
        (
            "Mozilla/5.0 (X11; Linux x86_64) AppleWebKit/537.36 Chrome/120 Safari/537.36",
            "10.0.0.2 · Chrome on Linux",
        ),
        (
            "Mozilla/5.0 (Linux; Android 14) AppleWebKit/537.36 Chrome/120 Mobile Safari/537.36",
            "10.0.0.2 · Chrome on Android",
        ),
        (
            "Mozilla/5.0 (iPhone; CPU iPhone OS 17_0 like Mac OS X) Safari/604.1",
            "10.0.0.2 · Safari on iPhone",
        ),
        (
            "Mozilla/5.0 (Windows NT 10.0) Gecko/20100101 Firefox/121.0",
            "10.0.0.2 · Firefox on Windows",
        ),
        ("python-websockets/12", "10.0.0.2"),
    ],
)
def test_client_labels(agent: str, label: str) -> None:
    assert client_label("10.0.0.2", agent) == label


# ---------------------------------------------------------------------- the picture
def test_singular_rings_are_where_manipulability_equals_the_band() -> None:
    config = default_config()
    arm = config.arm
    (inner0, inner1), (outer0, outer1) = singular_rings(config)
    assert inner0 == pytest.approx(arm.inner_reach) and outer1 == pytest.approx(arm.reach)
    for r in (inner1, outer0):  # on the ring's edge, |sin d| is the band
        alpha, beta = arm.inverse(r, 0.0)
        assert arm.manipulability(alpha, beta) == pytest.approx(config.singular_band, rel=1e-9)
    # inside the rings it is smaller, between them larger
    for r, inside in ((0.5 * (outer0 + outer1), True), (0.5 * (inner1 + outer0), False)):
        alpha, beta = arm.inverse(r, 0.0)
        assert (arm.manipulability(alpha, beta) < config.singular_band) is inside


def _decode(grid: dict) -> np.ndarray:  # type: ignore[type-arg]
    bits = np.unpackbits(np.frombuffer(base64.b64decode(grid["bits"]), dtype=np.uint8))
    return bits[: grid["cols"] * grid["rows"]].reshape(grid["rows"], grid["cols"]).astype(bool)


def _reachable(config, x: float, y: float) -> bool:  # type: ignore[no-untyped-def]
    """Independently of the region code: either branch's closed form (TwoLinkArm),
    each angle shifted by whole turns into its range, within the joint ranges and the
    floor (the desk arm has no box and no link-angle limit)."""
    arm = config.arm
    if not arm.inner_reach <= math.hypot(x, y) <= arm.reach or y < config.floor:
        return False
    for sign in (1.0, -1.0):
        angles = arm.inverse(x, y, sign)
        if all(
            any(
                config.joints[name].min_rad - 1e-12
                <= a + 2 * math.pi * k
                <= config.joints[name].max_rad + 1e-12
                for k in (-1, 0, 1)
            )
            for name, a in zip(("alpha", "beta"), angles, strict=True)
        ):
            return True
    return False


def test_reachable_grid_matches_the_workspace_checks() -> None:
    config = default_config()
    grid = reachable_grid(config, cells=64)
    mask = _decode(grid)
    settings = jog_settings(config)
    rng = np.random.default_rng(2345)
    for j, i in zip(
        rng.integers(0, grid["rows"], 200), rng.integers(0, grid["cols"], 200), strict=True
    ):
        x = grid["x_min"] + (i + 0.5) * grid["cell"]
        y = grid["y_min"] + (j + 0.5) * grid["cell"]
        assert mask[j, i] == allowed(settings, (x, y)) == _reachable(config, x, y)
    # the floor at y = 0 cuts the square: the grid covers the upper half only
    assert grid["y_min"] == 0.0 and grid["rows"] * 2 == grid["cols"]
    # the start pose is reachable, points outside the reach are not
    x, y = config.arm.tip(config.start["alpha"], config.start["beta"])
    assert allowed(settings, (x, y))
    assert not allowed(settings, (0.0, config.arm.reach * 1.01))
    assert 0.3 < mask.mean() < 0.8


def test_joint_limits_shape_the_region() -> None:
    settings = jog_settings(default_config())
    # With alpha in [0, 180] deg the elbow is above the base, and with beta >= -30 deg a
    # tip just above the floor right next to the base cannot be reached.
    assert not allowed(settings, (0.0, 0.06))
    assert allowed(settings, (0.0, 0.3))


def test_picture_with_a_box_and_no_floor() -> None:
    base = {
        "arm": {"l1": 0.2, "l2": 0.15},
        "joints": {
            "alpha": {"min_deg": -180, "max_deg": 180},
            "beta": {"min_deg": -180, "max_deg": 180},
        },
        "workspace": {"box": {"x_min_m": -0.1, "x_max_m": 0.3, "y_min_m": -0.2, "y_max_m": 0.25}},
        "start": {"alpha_deg": 45, "beta_deg": -30},
    }
    config = parse_config(base)
    picture = workspace_picture(config)
    assert picture["bounds"] == {"x_min": -0.1, "x_max": 0.3, "y_min": -0.2, "y_max": 0.25}
    mask = _decode(picture["grid"])
    assert mask.any()
    assert math.isclose(picture["reach"], 0.35)
    json.dumps(picture)
