"""Path geometry: lines, arcs, waypoints with rounded corners, distances."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from armjog.errors import InputError
from armjog.moves.paths import Arc, Line, distance_to_path_m, smooth_join, waypoint_path


def test_line_is_parametrised_by_arc_length() -> None:
    line = Line((0.1, 0.2), (0.4, 0.6))
    assert line.length_m == pytest.approx(0.5)
    assert line.point(0.25) == pytest.approx((0.25, 0.4))
    assert line.end == (0.4, 0.6)
    pts = line.points(np.linspace(0, 0.5, 11))
    assert np.allclose(np.hypot(*np.diff(pts, axis=0).T), 0.05)


def test_arc_through_three_points_passes_through_them() -> None:
    rng = np.random.default_rng(2345)
    for _ in range(50):
        a, b, c = rng.uniform(-1, 1, (3, 2))
        arc = Arc.through(tuple(a), tuple(b), tuple(c))
        s = np.linspace(0, arc.length_m, 20001)
        pts = arc.points(s)
        assert np.allclose(pts[0], a) and np.allclose(pts[-1], c)
        assert np.min(np.hypot(*(pts - b).T)) < 1e-3 * arc.radius_m
        assert arc.distance_m(np.array([b]))[0] < 1e-9


def test_arc_through_collinear_points_is_refused() -> None:
    with pytest.raises(InputError, match="on one line"):
        Arc.through((0, 0), (1, 1), (2, 2))


@pytest.mark.parametrize(("direction", "sweep_deg"), [("ccw", 90.0), ("cw", -270.0)])
def test_arc_about_center_goes_the_asked_way(direction: str, sweep_deg: float) -> None:
    arc = Arc.about((1.0, 0.0), (0.0, 0.0), (0.0, 1.0), direction=direction)
    assert math.degrees(arc.sweep) == pytest.approx(sweep_deg)
    assert arc.end == pytest.approx((0.0, 1.0))
    assert arc.length_m == pytest.approx(math.radians(abs(sweep_deg)))


def test_arc_about_refuses_an_end_off_the_circle() -> None:
    with pytest.raises(InputError, match="one circle"):
        Arc.about((1.0, 0.0), (0.0, 0.0), (0.0, 1.2))


def test_full_circle() -> None:
    arc = Arc.about((1.0, 0.0), (0.0, 0.0), sweep_rad=2 * math.pi)
    assert arc.length_m == pytest.approx(2 * math.pi)
    assert arc.end == pytest.approx((1.0, 0.0))


def test_arc_tangent_is_the_derivative() -> None:
    arc = Arc((0.1, -0.2), 0.3, 0.4, -2.0)
    h = 1e-6
    for s in (0.0, 0.2, 0.5):
        p0, p1 = np.array(arc.point(s)), np.array(arc.point(s + h))
        assert np.allclose((p1 - p0) / h, arc.tangent(s), atol=1e-5)


def test_critical_points_find_the_extremes() -> None:
    arc = Arc((0.0, 0.2), 0.1, math.radians(200), math.radians(140))  # dips to y = 0.1
    ys = [arc.point(s)[1] for s in arc.critical_s()]
    assert min(ys) == pytest.approx(0.1)


def test_corners_are_rounded_within_corner_m_and_smooth() -> None:
    pts = [(0.0, 0.0), (0.2, 0.0), (0.2, 0.2), (0.0, 0.25)]
    path = waypoint_path(pts, corner_m=0.005)
    assert [s.kind for s in path] == ["line", "arc", "line", "arc", "line"]
    for a, b in itertools.pairwise(path):
        assert smooth_join(a, b)
        assert a.end == pytest.approx(b.start, abs=1e-12)
    # Each corner is missed by exactly corner_m (the arc's midpoint).
    for corner in pts[1:-1]:
        d = distance_to_path_m(path, np.array([corner]))[0]
        assert d == pytest.approx(0.005, rel=1e-9)


def test_sharp_waypoints_are_lines() -> None:
    path = waypoint_path([(0, 0), (1, 0), (1, 1), (1, 1)], corner_m=0.0)
    assert [s.kind for s in path] == ["line", "line"]
    assert not smooth_join(path[0], path[1])


def test_short_segments_cap_the_corner_radius() -> None:
    path = waypoint_path([(0, 0), (0.01, 0), (0.01, 0.01)], corner_m=0.05)
    arc = next(s for s in path if s.kind == "arc")
    assert arc.radius_m == pytest.approx(0.005)  # tangent length = half the short line


def test_distance_to_line_segment() -> None:
    line = Line((0.0, 0.0), (1.0, 0.0))
    d = line.distance_m(np.array([[0.5, 0.3], [-0.4, 0.3], [1.3, -0.4]]))
    assert d == pytest.approx([0.3, 0.5, 0.5])


def test_bad_points_are_named() -> None:
    with pytest.raises(InputError, match="end must be a point"):
        Line((0, 0), (1, "x"))  # type: ignore[arg-type]
    with pytest.raises(InputError, match="finite"):
        Line((0, 0), (math.nan, 1.0))
