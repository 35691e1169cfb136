"""Paths in space: lines, arcs through three points in any plane, arcs about a centre
and an axis, waypoints with rounded corners — checked against the geometry directly."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from armjog.errors import InputError
from armjog.moves.paths import Arc, Line, Still, distance_to_path_m, smooth_join, waypoint_path


def _random_frame(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A random origin and an orthonormal pair spanning a random plane."""
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return rng.normal(scale=0.2, size=3), q[:, 0], q[:, 1]


def test_three_point_arcs_in_random_planes_pass_through_their_points() -> None:
    rng = np.random.default_rng(11)
    for _ in range(200):
        o, e1, e2 = _random_frame(rng)
        r = rng.uniform(0.02, 0.3)
        angles = np.sort(rng.uniform(0.0, 2 * math.pi, 3))
        if np.min(np.diff(angles)) < 0.05 or angles[2] - angles[0] > 2 * math.pi - 0.05:
            continue
        a, b, c = (o + r * (math.cos(t) * e1 + math.sin(t) * e2) for t in angles)
        arc = Arc.through(tuple(a), tuple(b), tuple(c))
        assert arc.radius_m == pytest.approx(r, rel=1e-9)
        assert np.allclose(arc.center, o, atol=1e-9)
        assert np.allclose(arc.start, a, atol=1e-12) and np.allclose(arc.end, c, atol=1e-9)
        pts = arc.points(np.linspace(0.0, arc.length_m, 4001))
        assert np.min(np.linalg.norm(pts - b, axis=1)) < 1e-3 * r  # it passes through via
        # every point on the circle, in the plane
        assert np.allclose(np.linalg.norm(pts - o, axis=1), r, atol=1e-9)
        assert np.allclose((pts - o) @ np.cross(e1, e2), 0.0, atol=1e-9)
        # the arc's length is the angle it sweeps from a to c through b
        assert arc.length_m == pytest.approx(r * (angles[2] - angles[0]), rel=1e-9)


def test_three_point_arc_in_the_xy_plane_matches_the_planar_one() -> None:
    a, b, c = (0.2, 0.0), (0.1, 0.15), (-0.05, 0.1)
    planar = Arc.through(a, b, c)
    spatial = Arc.through((*a, 0.07), (*b, 0.07), (*c, 0.07))
    s = np.linspace(0.0, planar.length_m, 50)
    assert spatial.length_m == pytest.approx(planar.length_m, rel=1e-12)
    assert np.allclose(spatial.points(s)[:, :2], planar.points(s), atol=1e-12)
    assert np.allclose(spatial.points(s)[:, 2], 0.07)


def test_collinear_points_have_no_arc_in_space() -> None:
    with pytest.raises(InputError, match="on one line"):
        Arc.through((0, 0, 0), (1, 1, 1), (2, 2, 2))


@pytest.mark.parametrize(("direction", "sign"), [("ccw", 1.0), ("cw", -1.0)])
def test_arc_about_the_yaw_axis_turns_the_asked_way(direction: str, sign: float) -> None:
    arc = Arc.about((0.2, 0.0, 0.1), (0.0, 0.0, 0.1), (0.0, 0.2, 0.1), direction=direction)
    mid = arc.point(0.5 * arc.length_m)
    # ccw about +z (seen from above) is the quarter turn, cw the three quarters the other way
    expected_angle = math.pi / 4 if direction == "ccw" else -3 * math.pi / 4
    assert math.atan2(mid[1], mid[0]) == pytest.approx(expected_angle)
    assert mid[2] == pytest.approx(0.1)
    assert arc.length_m == pytest.approx(0.2 * (math.pi / 2 if sign > 0 else 1.5 * math.pi))


def test_arc_about_a_tilted_axis_and_by_a_sweep() -> None:
    axis = (0.0, 1.0, 1.0)
    arc = Arc.about((0.1, 0.0, 0.0), (0.0, 0.0, 0.0), sweep_rad=math.pi, axis=axis)
    n = np.array(axis) / math.sqrt(2)
    pts = arc.points(np.linspace(0.0, arc.length_m, 101))
    assert np.allclose(pts @ n, 0.0, atol=1e-12)  # in the plane at right angles to the axis
    assert np.allclose(arc.end, (-0.1, 0.0, 0.0), atol=1e-12)
    # right-handed about the axis: the first quarter goes toward n × start
    quarter = np.array(arc.point(arc.length_m / 2))
    assert np.allclose(quarter, 0.1 * np.cross(n, (1.0, 0.0, 0.0)), atol=1e-12)


def test_arc_about_refuses_points_off_its_plane() -> None:
    with pytest.raises(InputError, match="off the arc's plane"):
        Arc.about((0.2, 0.0, 0.15), (0.0, 0.0, 0.1), (0.0, 0.2, 0.1))
    with pytest.raises(InputError, match="off the arc's plane"):
        Arc.about((0.2, 0.0, 0.1), (0.0, 0.0, 0.1), (0.0, 0.2, 0.2))
    with pytest.raises(InputError, match="in the plane has no axis"):
        Arc.about((0.2, 0.0), (0.0, 0.0), sweep_rad=1.0, axis=(0.0, 0.0, 1.0))


def test_tangents_are_derivatives_in_space() -> None:
    arc = Arc.through((0.1, 0.0, 0.2), (0.0, 0.1, 0.25), (-0.1, 0.02, 0.1))
    h = 1e-7
    for s in np.linspace(0.0, arc.length_m - h, 7):
        d = (np.array(arc.point(s + h)) - np.array(arc.point(s))) / h
        assert np.allclose(d, arc.tangent(s), atol=1e-5)


def test_critical_points_find_each_coordinate_s_extremes() -> None:
    rng = np.random.default_rng(5)
    for _ in range(50):
        o, e1, e2 = _random_frame(rng)
        arc = Arc(tuple(o), 0.1, 0.0, 2 * math.pi, basis=(tuple(e1), tuple(e2)))
        crit = np.array([arc.point(s) for s in arc.critical_s()])
        dense = arc.points(np.linspace(0.0, arc.length_m, 20001))
        for axis in range(3):
            assert crit[:, axis].min() <= dense[:, axis].min() + 1e-12
            assert crit[:, axis].max() >= dense[:, axis].max() - 1e-12


def test_waypoint_corners_in_space_are_rounded_within_corner_m_and_smooth() -> None:
    rng = np.random.default_rng(8)
    for _ in range(30):
        pts = [tuple(p) for p in rng.uniform(-0.2, 0.2, size=(5, 3))]
        path = waypoint_path(pts, corner_m=0.004)
        for a, b in itertools.pairwise(path):
            assert np.allclose(a.end, b.start, atol=1e-12)
            assert smooth_join(a, b) or a.kind == b.kind == "line"  # a near reversal stops
        for corner in pts[1:-1]:
            d = distance_to_path_m(path, np.array([corner]))[0]
            assert d <= 0.004 * (1 + 1e-9)
        # the path stays within corner_m of the polyline through the waypoints
        lines = [Line(p, q) for p, q in itertools.pairwise(pts)]
        samples = np.concatenate([s.points(np.linspace(0, s.length_m, 50)) for s in path])
        assert distance_to_path_m(lines, samples).max() <= 0.004 * (1 + 1e-9)


def test_a_path_keeps_one_form_of_point() -> None:
    with pytest.raises(InputError, match="same form"):
        Line((0.0, 0.0), (0.1, 0.2, 0.3))
    with pytest.raises(InputError, match="same form"):
        waypoint_path([(0.0, 0.0, 0.0), (0.1, 0.0)])
    with pytest.raises(InputError, match=r"\[x, y\] or \[x, y, z\]"):
        Line((0.0,), (0.1, 0.2))


def test_still_holds_its_point() -> None:
    still = Still((0.1, 0.2, 0.3), 0.05)
    assert still.length_m == 0.05 and still.point(0.02) == (0.1, 0.2, 0.3)
    assert np.allclose(still.points(np.array([0.0, 0.05])), [[0.1, 0.2, 0.3]] * 2)
