"""A cylindrical arm's reachable region: the vectorised inverse against the scalar one,
the limits' vectorised excess against their own, and the plane grid the page draws
against the per-point check, on every spatial example arm (and the core tests' odd
geometries: a shoulder behind the axis, a tool 10 mm off the arm's plane)."""

from __future__ import annotations

import base64
import math
import sys
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from armjog.config import ArmConfig, load_config, parse_config
from armjog.control.limits import Box, JointPosition
from armjog.control.settings import jog_settings
from armjog.core.spatial import CylindricalArm
from armjog.errors import InputError
from armjog.moves.planner import Planner
from armjog.moves.reach import allowed, allowed_many, pose_limits
from armjog.server.region import plane_point, plane_settings, reachable_grid, workspace_picture
from browser_support import TIMEOUT_S, running_server
from test_spatial_core import CASES, IDS, make

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SPATIAL = ("so101_feetech.toml", "mearm_pca9685.toml", "pincherx100_dynamixel.toml")
TAU = 2.0 * math.pi


def _example(name: str) -> ArmConfig:
    return load_config(EXAMPLES / name)


def _points(arm: CylindricalArm, lo: np.ndarray, hi: np.ndarray, n: int, seed: int) -> np.ndarray:
    """n task points: half the tool points of random poses over [lo, hi] widened by
    half a turn (each reachable), half uniform over the reach's bounding box."""
    rng = np.random.default_rng(seed)
    k = n // 2
    q = rng.uniform(lo - 0.5 * math.pi, hi + 0.5 * math.pi, (k, len(lo)))
    posed = arm.forward(q)
    extent = arm.reach + abs(arm.shoulder_radial) + arm.tool_length + abs(arm.tool_radial) + 0.02
    box = np.column_stack(
        [
            rng.uniform(-extent, extent, n - k),
            rng.uniform(-extent, extent, n - k),
            arm.shoulder_height + rng.uniform(-extent, extent, n - k),
        ]
        + ([rng.uniform(-math.pi, math.pi, n - k)] if arm.has_wrist else [])
    )
    return np.concatenate([posed, box])


def _check_inverse_many(arm: CylindricalArm, points: np.ndarray) -> int:
    """inverse_many against inverse on every branch and side; the reachable count."""
    near = np.zeros(len(arm.joint_names))
    reached = 0
    for branch in (1.0, -1.0, 0.0):
        for side in (None, 1.0, -1.0):
            many = arm.inverse_many(points, branch, side)
            assert many.shape == (len(points), len(arm.joint_names))
            for p, q in zip(points, many, strict=True):
                try:
                    want = arm.inverse(p, branch, near, side)
                except InputError:
                    assert np.isnan(q).all(), (p, branch, side, q)
                    continue
                reached += 1
                assert np.isfinite(q).all(), (p, branch, side)
                turns = (q - want) / TAU
                assert np.abs(turns - np.round(turns)).max() < 1e-9, (p, branch, side, q, want)
                assert arm.forward(q) == pytest.approx(p, abs=1e-12)
    return reached


@pytest.mark.parametrize("name", SPATIAL)
def test_inverse_many_is_the_scalar_inverse_on_each_example(name: str) -> None:
    config = _example(name)
    arm = config.spatial_model
    assert arm is not None
    ranges = next(x for x in jog_settings(config).limits if isinstance(x, JointPosition))
    points = _points(arm, ranges.lo, ranges.hi, 2000, seed=1201)
    reached = _check_inverse_many(arm, points)
    assert reached > 0.3 * 9 * len(points)  # both kinds of point, most of the posed ones


@pytest.mark.parametrize(("geometry", "elbow"), CASES, ids=IDS)
def test_inverse_many_is_the_scalar_inverse_on_odd_geometries(
    geometry: dict[str, Any], elbow: str
) -> None:
    arm = make(geometry, elbow)
    n = len(arm.joint_names)
    points = _points(arm, np.full(n, -math.pi), np.full(n, math.pi), 600, seed=1202)
    points[:5, :2] = 0.0  # on the yaw axis (unreachable with a lateral offset)
    assert _check_inverse_many(arm, points) > 0


def test_inverse_many_refuses_a_wrong_shape() -> None:
    arm = make(CASES[0][0], CASES[0][1])
    with pytest.raises(InputError, match=r"shape \(n, 4\)"):
        arm.inverse_many(np.zeros((3, 3)), 1.0)


def _limits_config(name: str) -> ArmConfig:
    """An example with every pose limit a spatial arm can have: a box, a floor, a
    keep-out and a link-angle range."""
    data = tomllib.loads((EXAMPLES / name).read_text(encoding="utf-8"))
    space = data.setdefault("workspace", {})
    space["floor_m"] = space.get("floor_m", -0.02)
    space["keep_out_radius_m"] = space.get("keep_out_radius_m", 0.06)
    space["box"] = {
        "x_min_m": -0.1, "x_max_m": 0.34, "y_min_m": -0.2, "y_max_m": 0.15, "z_min_m": -0.05,
        "z_max_m": 0.3,
    }  # fmt: skip
    data["arm"].setdefault("link_angle_min_deg", -150.0)
    data["arm"].setdefault("link_angle_max_deg", 10.0)
    return parse_config(data, name)


@pytest.mark.parametrize("name", SPATIAL)
def test_each_limits_excess_many_is_its_excess_on_a_spatial_arm(name: str) -> None:
    config = _limits_config(name)
    settings = jog_settings(config)
    model = settings.model
    kinds = {type(x).__name__ for x in pose_limits(settings)}
    assert {"JointPosition", "LinkAngle", "Floor", "Box", "KeepOut"} <= kinds
    rng = np.random.default_rng(1203)
    q = rng.uniform(-math.pi, math.pi, (500, len(model.joint_names)))
    p = model.forward(q)
    for limit in pose_limits(settings):
        many = limit.excess_many(model, q, p)
        one = [limit.excess(model, qi, pi) for qi, pi in zip(q, p, strict=True)]
        assert many == pytest.approx(one, abs=1e-15), type(limit).__name__
        assert (many > 0).any() and (many < 0).any(), type(limit).__name__


def _mask(grid: dict[str, Any]) -> np.ndarray:
    bits = np.unpackbits(np.frombuffer(base64.b64decode(grid["bits"]), dtype=np.uint8))
    return bits[: grid["cols"] * grid["rows"]].reshape(grid["rows"], grid["cols"]).astype(bool)


@pytest.mark.parametrize("name", SPATIAL)
def test_the_plane_grid_is_the_per_point_check(name: str) -> None:
    """Every cell of the page's plane grid (its vectorised check) against
    :func:`allowed` on the cell's centre, reached from the cell's side of the yaw axis;
    the start pose's own plane point is in it."""
    config = _example(name)
    grid = reachable_grid(config)
    mask = _mask(grid)
    settings = plane_settings(config)
    assert grid["axes"] == ["u", "z"] and ("pitch" in grid) == config.spatial_model.has_wrist
    for j in range(grid["rows"]):
        for i in range(grid["cols"]):
            u = grid["x_min"] + (i + 0.5) * grid["cell"]
            z = grid["y_min"] + (j + 0.5) * grid["cell"]
            side = -1.0 if u < 0.0 else 1.0
            assert mask[j, i] == allowed(settings, plane_point(grid, u, z), side), (u, z)
    assert 0.03 < mask.mean() < 0.6
    model = settings.model
    q0 = np.array([config.start.get(n, 0.0) for n in model.joint_names])
    u0, z0 = (float(v) for v in model.plane_points(q0)["tool"])
    i0 = math.floor((u0 - grid["x_min"]) / grid["cell"])
    j0 = math.floor((z0 - grid["y_min"]) / grid["cell"])
    assert mask[j0 - 1 : j0 + 2, i0 - 1 : i0 + 2].any()


@pytest.mark.parametrize("name", SPATIAL)
def test_allowed_many_is_allowed_on_random_points(name: str) -> None:
    """Both with the inverse's own side (a near in front) and with each side given."""
    config = _limits_config(name)
    settings = jog_settings(config)
    arm = settings.model
    assert isinstance(arm, CylindricalArm)
    ranges = next(x for x in settings.limits if isinstance(x, JointPosition))
    points = _points(arm, ranges.lo, ranges.hi, 800, seed=1204)
    for side in (None, 1.0, -1.0):
        many = allowed_many(settings, points, side)
        one = [allowed(settings, p, side) for p in points]
        assert many.tolist() == one, side
        if side is None:
            assert 0 < many.sum() < len(points)


def test_the_plane_region_leaves_the_box_to_its_own_drawing() -> None:
    """With a box, the plane region is the one without it (the same at every yaw), and
    the picture says the plane: yaw, lateral offset, pitch."""
    name = "so101_feetech.toml"
    boxed = _limits_config(name)
    settings = jog_settings(boxed)
    assert any(isinstance(x, Box) for x in settings.limits)
    assert not any(isinstance(x, Box) for x in plane_settings(boxed).limits)
    picture = workspace_picture(boxed)
    grid = picture["grid"]
    assert grid["lateral"] == boxed.spatial_model.tool_lateral
    mask = _mask(grid)
    # a cell the arm reaches outside the box: x beyond x_max_m at the start yaw (0)
    assert grid["yaw"] == 0.0
    us = grid["x_min"] + (np.arange(grid["cols"]) + 0.5) * grid["cell"]
    assert mask[:, us > 0.35].any()


def test_the_server_gives_a_wrist_arms_region_at_another_pitch() -> None:
    """``POST /api/region`` (a real server): the plane grid at the pitch asked for; bad
    bodies and an arm without a pitch get a 422 that says why."""
    config = _example("so101_feetech.toml")
    with running_server(config=config) as server:
        url = server.base + "/api/region"
        answer = httpx.post(url, json={"pitch_deg": 30}, timeout=TIMEOUT_S)
        assert answer.status_code == 200, answer.text
        grid = answer.json()["grid"]
        assert grid == reachable_grid(config, pitch=math.radians(30.0))
        assert grid["pitch"] == pytest.approx(math.radians(30.0))
        assert grid["bits"] != reachable_grid(config)["bits"]  # the pitch changes it
        for body, words in (
            ({"pitch_deg": "up"}, "pitch_deg"),
            ({}, "missing 'pitch_deg'"),
            ({"pitch_deg": 10, "yaw": 1}, "unknown key 'yaw'"),
        ):
            refused = httpx.post(url, json=body, timeout=TIMEOUT_S)
            assert refused.status_code == 422 and words in refused.json()["error"], body
    with running_server(config=_example("mearm_pca9685.toml")) as server:
        refused = httpx.post(server.base + "/api/region", json={"pitch_deg": 5}, timeout=TIMEOUT_S)
        assert refused.status_code == 422 and "no pitch" in refused.json()["error"]


@pytest.mark.parametrize("name", SPATIAL)
def test_the_planners_path_inverse_on_arrays_is_the_per_sample_one(name: str) -> None:
    """The planner's inverse of a cylindrical arm's path (each sample from the side of
    the yaw axis the one before is on, unwrapped next to it) through ``inverse_many``,
    against the per-sample scalar inverse: random straight paths between random poses
    (some through the other side of the axis, some out of reach)."""
    config = _example(name)
    planner = Planner(config)
    model = planner.model
    assert isinstance(model, CylindricalArm)
    ranges = next(x for x in jog_settings(config).limits if isinstance(x, JointPosition))
    rng = np.random.default_rng(1214)
    vectorised = 0
    for _ in range(60):
        q0, q1 = rng.uniform(ranges.lo - 0.5, ranges.hi + 0.5, (2, len(model.joint_names)))
        s = np.linspace(0.0, 1.0, 200)[:, None]
        p0, p1 = model.forward(q0), model.forward(q1)
        points = p0 + s * (p1 - p0)
        for branch in (1.0, -1.0):
            each, out = planner._inverse_each(points, branch, q0)
            sided = planner._inverse_sided(model, points, branch, q0)
            if sided is None:
                assert out.any()
                continue
            vectorised += 1
            assert not out.any()
            assert np.abs(sided - each).max() < 1e-9
            assert np.array_equal(np.sign(model.radial(sided)), np.sign(model.radial(each)))
    assert vectorised > 40
