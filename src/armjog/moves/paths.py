r"""Tip paths: straight lines, circular arcs, and waypoint polylines with rounded corners.

A path is a tuple of :class:`Segment` objects, each parametrised by its arc length
s ∈ [0, L] in metres, so that |dp/ds| = 1:

* :class:`Line` from p0 to p1:  p(s) = p0 + s·u,  u = (p1 − p0)/L,  L = |p1 − p0|.
* :class:`Arc` about centre c, radius R, from angle θ0 sweeping Δθ (counter-clockwise
  positive):  p(s) = c + R·(cos θ(s), sin θ(s)),  θ(s) = θ0 + sign(Δθ)·s/R,  L = R|Δθ|.

:func:`waypoint_path` joins waypoints by lines and rounds every corner by the arc tangent
to both lines whose midpoint is ``corner_m`` from the corner. For a turn by θ, that arc
has radius R = e / (sec(θ/2) − 1) and touches each line T = R·tan(θ/2) from the corner
(T is capped at half of the shorter neighbouring line, so arcs never overlap). A corner
that is not rounded (``corner_m = 0``) is a stop: the speed profile comes to rest there.

Geometry only: no arm, no time. Points are metres in the arm's base frame.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from armjog.errors import InputError

Point = tuple[float, float]

#: Turns smaller than this (rad) are straight: no corner arc, no stop.
STRAIGHT_RAD = 1e-9

#: Two unit tangents closer than this angle (rad) join smoothly (no stop between).
SMOOTH_RAD = 1e-6


def check_point(name: str, value: object) -> Point:
    """``value`` as an (x, y) pair of finite floats in m, or :class:`InputError`."""
    if (
        isinstance(value, (str, bytes))
        or not isinstance(value, Sequence)
        or len(value) != 2
        or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)
    ):
        raise InputError(f"{name} must be a point [x, y] in m, got {value!r}", name)
    x, y = float(value[0]), float(value[1])
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InputError(f"{name} must be finite [x, y] in m, got {value!r}", name)
    return x, y


class Segment(ABC):
    """One piece of a tip path, parametrised by arc length s in m (0 ≤ s ≤ length_m)."""

    #: "line" or "arc".
    kind: str = "segment"

    @property
    @abstractmethod
    def length_m(self) -> float:
        """Arc length L, m."""

    @abstractmethod
    def points(self, s_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """Points p(s) for an array of arc lengths (m); shape (n, 2), m."""

    @abstractmethod
    def point(self, s_m: float) -> Point:
        """One point p(s), m (the fast scalar path used every control tick)."""

    @abstractmethod
    def tangent(self, s_m: float) -> Point:
        """Unit tangent dp/ds at s."""

    @abstractmethod
    def distance_m(self, xy: NDArray[np.float64]) -> NDArray[np.float64]:
        """Distance of each point of ``xy`` (shape (n, 2), m) from the segment, m."""

    def critical_s(self) -> list[float]:
        """Arc lengths where x, y or the distance from the base is extreme inside the
        segment (checked exactly, not just on the sampling grid)."""
        return []

    @property
    def start(self) -> Point:
        return self.point(0.0)

    @property
    def end(self) -> Point:
        return self.point(self.length_m)


class Line(Segment):
    """Straight line from ``start`` to ``end`` (m)."""

    kind = "line"

    def __init__(self, start: Point, end: Point) -> None:
        self._p0 = check_point("start", start)
        self._p1 = check_point("end", end)
        dx, dy = self._p1[0] - self._p0[0], self._p1[1] - self._p0[1]
        self._length = math.hypot(dx, dy)
        if self._length > 0.0:
            self._u = (dx / self._length, dy / self._length)
        else:
            self._u = (1.0, 0.0)

    def __repr__(self) -> str:
        return f"Line({self._p0!r}, {self._p1!r})"

    @property
    def length_m(self) -> float:
        return self._length

    def points(self, s_m: NDArray[np.float64]) -> NDArray[np.float64]:
        s = np.asarray(s_m, dtype=float)
        return np.stack([self._p0[0] + s * self._u[0], self._p0[1] + s * self._u[1]], axis=-1)

    def point(self, s_m: float) -> Point:
        if s_m >= self._length:
            return self._p1
        return self._p0[0] + s_m * self._u[0], self._p0[1] + s_m * self._u[1]

    def tangent(self, s_m: float) -> Point:
        return self._u

    def distance_m(self, xy: NDArray[np.float64]) -> NDArray[np.float64]:
        """|p − (p0 + clip(u·(p − p0), 0, L)·u)|."""
        d = np.asarray(xy, dtype=float) - np.asarray(self._p0)
        along = np.clip(d @ np.asarray(self._u), 0.0, self._length)
        foot = np.outer(along, self._u)
        return np.asarray(np.hypot(d[:, 0] - foot[:, 0], d[:, 1] - foot[:, 1]))


class Arc(Segment):
    """Circular arc about ``center`` (m) of ``radius_m``, from ``start_angle_rad``
    sweeping ``sweep_rad`` (counter-clockwise positive, |sweep| ≤ 2π)."""

    kind = "arc"

    def __init__(
        self, center: Point, radius_m: float, start_angle_rad: float, sweep_rad: float
    ) -> None:
        self.center = check_point("center", center)
        if not (math.isfinite(radius_m) and radius_m > 0.0):
            raise InputError(
                f"radius_m must be a positive length in m, got {radius_m!r}", "radius_m"
            )
        if not (math.isfinite(sweep_rad) and 0.0 < abs(sweep_rad) <= 2.0 * math.pi + 1e-12):
            raise InputError(
                f"sweep must be nonzero and at most one full turn (2π rad), got {sweep_rad!r}",
                "sweep_rad",
            )
        self.radius_m = float(radius_m)
        self.theta0 = float(start_angle_rad)
        self.sweep = float(sweep_rad)
        self._dir = 1.0 if sweep_rad > 0 else -1.0
        self._end_theta = self.theta0 + self.sweep

    def __repr__(self) -> str:
        return (
            f"Arc(center={self.center!r}, radius_m={self.radius_m!r}, "
            f"start_angle_rad={self.theta0!r}, sweep_rad={self.sweep!r})"
        )

    # ------------------------------------------------------------------ constructors
    @classmethod
    def about(
        cls,
        start: Point,
        center: Point,
        end: Point | None = None,
        *,
        direction: str = "ccw",
        sweep_rad: float | None = None,
        tolerance_m: float = 1e-4,
    ) -> Arc:
        """The arc from ``start`` about ``center``: to ``end`` going ``direction``
        ("ccw" or "cw"), or by ``sweep_rad`` (ccw positive) instead of an end.

        ``end`` must be as far from the centre as ``start`` (within ``tolerance_m``);
        ``end == start`` with an ``end`` given means a full circle.
        """
        p0, c = check_point("start", start), check_point("center", center)
        r = math.hypot(p0[0] - c[0], p0[1] - c[1])
        if r <= 1e-9:
            raise InputError(
                "the arc's center is its start point; give a center off the path", "center"
            )
        a0 = math.atan2(p0[1] - c[1], p0[0] - c[0])
        if (end is None) == (sweep_rad is None):
            raise InputError("give the arc either an end point or a sweep angle, not both", "to")
        if sweep_rad is not None:
            return cls(c, r, a0, sweep_rad)
        p1 = check_point("to", end)
        r1 = math.hypot(p1[0] - c[0], p1[1] - c[1])
        if abs(r1 - r) > tolerance_m:
            raise InputError(
                f"the end point is {r1:.6g} m from the center but the start is {r:.6g} m: "
                "both must lie on one circle (move the end, or use 'via' for a three-point arc)",
                "to",
            )
        if direction not in ("ccw", "cw"):
            raise InputError(f"direction must be 'ccw' or 'cw', got {direction!r}", "direction")
        a1 = math.atan2(p1[1] - c[1], p1[0] - c[0])
        sweep = (a1 - a0) % (2.0 * math.pi)
        if direction == "cw":
            sweep = sweep - 2.0 * math.pi
        if abs(sweep) < 1e-12 or abs(abs(sweep) - 2.0 * math.pi) < 1e-12:
            sweep = 2.0 * math.pi if direction == "ccw" else -2.0 * math.pi
        return cls(c, r, a0, sweep)

    @classmethod
    def through(cls, start: Point, via: Point, end: Point) -> Arc:
        """The arc from ``start`` through ``via`` to ``end`` (the circumcircle).

        With b, c taken relative to a and D = 2·(b × c), the centre is
        a + (c_y|b|² − b_y|c|², b_x|c|² − c_x|b|²) / D; the arc runs counter-clockwise
        iff D > 0. Collinear points (D ≈ 0) have no arc.
        """
        a, b, c = check_point("start", start), check_point("via", via), check_point("to", end)
        bx, by = b[0] - a[0], b[1] - a[1]
        cx, cy = c[0] - a[0], c[1] - a[1]
        d = 2.0 * (bx * cy - by * cx)
        scale = max(math.hypot(bx, by), math.hypot(cx, cy), 1e-300)
        if abs(d) <= 1e-9 * scale * scale:
            raise InputError(
                "start, via and to are on one line (or two coincide), so no arc passes "
                "through them; use line_to, or move 'via' off the line",
                "via",
            )
        b2, c2 = bx * bx + by * by, cx * cx + cy * cy
        ux = (cy * b2 - by * c2) / d
        uy = (bx * c2 - cx * b2) / d
        center = (a[0] + ux, a[1] + uy)
        r = math.hypot(ux, uy)
        a0 = math.atan2(a[1] - center[1], a[0] - center[0])
        a1 = math.atan2(c[1] - center[1], c[0] - center[0])
        ccw = d > 0  # via is on the left of start→end: counter-clockwise
        tau = 2.0 * math.pi
        sweep = (a1 - a0) % tau if ccw else -((a0 - a1) % tau)
        return cls(center, r, a0, sweep)

    # ------------------------------------------------------------------ geometry
    @property
    def length_m(self) -> float:
        return self.radius_m * abs(self.sweep)

    def _theta(self, s: float) -> float:
        return self.theta0 + self._dir * s / self.radius_m

    def points(self, s_m: NDArray[np.float64]) -> NDArray[np.float64]:
        th = self.theta0 + self._dir * np.asarray(s_m, dtype=float) / self.radius_m
        return np.stack(
            [
                self.center[0] + self.radius_m * np.cos(th),
                self.center[1] + self.radius_m * np.sin(th),
            ],
            axis=-1,
        )

    def point(self, s_m: float) -> Point:
        th = self._end_theta if s_m >= self.length_m else self._theta(s_m)
        return (
            self.center[0] + self.radius_m * math.cos(th),
            self.center[1] + self.radius_m * math.sin(th),
        )

    def tangent(self, s_m: float) -> Point:
        th = self._theta(s_m)
        return -self._dir * math.sin(th), self._dir * math.cos(th)

    def _on_arc(self, theta: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether angles ``theta`` lie within the sweep."""
        rel = (theta - self.theta0) * self._dir % (2.0 * math.pi)
        return np.asarray(rel <= abs(self.sweep) + 1e-12)

    def distance_m(self, xy: NDArray[np.float64]) -> NDArray[np.float64]:
        """||p − c| − R| where the direction of p from c lies in the sweep, else the
        distance to the nearer end point."""
        p = np.asarray(xy, dtype=float)
        dx, dy = p[:, 0] - self.center[0], p[:, 1] - self.center[1]
        radial = np.abs(np.hypot(dx, dy) - self.radius_m)
        e0, e1 = self.start, self.end
        ends = np.minimum(
            np.hypot(p[:, 0] - e0[0], p[:, 1] - e0[1]), np.hypot(p[:, 0] - e1[0], p[:, 1] - e1[1])
        )
        return np.where(self._on_arc(np.arctan2(dy, dx)), radial, ends)

    def critical_s(self) -> list[float]:
        """Where the arc is extreme in x or y (angles kπ/2) or in distance from the base
        (angle of the base ± π), within the sweep."""
        c = self.center
        angles = [k * math.pi / 2 for k in range(4)]
        if math.hypot(*c) > 0.0:
            away = math.atan2(c[1], c[0])
            angles += [away, away + math.pi]
        out = []
        for th in angles:
            rel = (th - self.theta0) * self._dir % (2.0 * math.pi)
            if 0.0 < rel < abs(self.sweep):
                out.append(rel * self.radius_m)
        return sorted(out)


def smooth_join(a: Segment, b: Segment) -> bool:
    """True if ``b`` starts in the direction ``a`` ends (no corner between them)."""
    ta, tb = a.tangent(a.length_m), b.tangent(0.0)
    cross = ta[0] * tb[1] - ta[1] * tb[0]
    dot = ta[0] * tb[0] + ta[1] * tb[1]
    return abs(math.atan2(cross, dot)) <= SMOOTH_RAD


def waypoint_path(points: Sequence[Point], corner_m: float = 0.0) -> tuple[Segment, ...]:
    """Lines through ``points`` (m), each corner rounded so the path passes within
    ``corner_m`` of it (0: sharp corners, where the move stops).

    Repeated points are dropped. See the module docstring for the corner arcs.
    """
    if not (math.isfinite(corner_m) and corner_m >= 0.0):
        raise InputError(f"corner_m must be a length >= 0 in m, got {corner_m!r}", "corner_m")
    pts: list[Point] = []
    for i, p in enumerate(points):
        q = check_point(f"points[{i}]", p)
        if not pts or math.hypot(q[0] - pts[-1][0], q[1] - pts[-1][1]) > 1e-12:
            pts.append(q)
    if len(pts) < 2:
        return ()
    lines = [Line(pts[i], pts[i + 1]) for i in range(len(pts) - 1)]
    if corner_m == 0.0 or len(lines) == 1:
        return tuple(lines)
    # Trim each line at both ends by the tangent length of its corners.
    trim_in = [0.0] * len(lines)  # trimmed off the start of line i
    trim_out = [0.0] * len(lines)  # trimmed off the end of line i
    arcs: list[Arc | None] = [None] * (len(lines) - 1)
    for i in range(len(lines) - 1):
        u1, u2 = lines[i].tangent(0.0), lines[i + 1].tangent(0.0)
        turn = math.atan2(u1[0] * u2[1] - u1[1] * u2[0], u1[0] * u2[0] + u1[1] * u2[1])
        half = 0.5 * abs(turn)
        if abs(turn) < STRAIGHT_RAD or half > math.radians(89.5):
            continue  # straight on, or a near reversal: a stop is better than a loop
        sec_minus_1 = 1.0 / math.cos(half) - 1.0
        radius = corner_m / sec_minus_1
        t_max = 0.5 * min(lines[i].length_m, lines[i + 1].length_m)
        tangent_len = radius * math.tan(half)
        if tangent_len > t_max:
            tangent_len = t_max
            radius = tangent_len / math.tan(half)
        v = pts[i + 1]
        a = (v[0] - u1[0] * tangent_len, v[1] - u1[1] * tangent_len)
        side = 1.0 if turn > 0 else -1.0  # the centre is left of u1 for a left turn
        center = (a[0] - side * u1[1] * radius, a[1] + side * u1[0] * radius)
        a0 = math.atan2(a[1] - center[1], a[0] - center[0])
        arcs[i] = Arc(center, radius, a0, turn)
        trim_out[i] = tangent_len
        trim_in[i + 1] = tangent_len
    out: list[Segment] = []
    for i, line in enumerate(lines):
        p0 = line.point(trim_in[i])
        p1 = line.point(line.length_m - trim_out[i])
        if math.hypot(p1[0] - p0[0], p1[1] - p0[1]) > 1e-12:
            out.append(Line(p0, p1))
        arc = arcs[i] if i < len(arcs) else None
        if arc is not None:
            out.append(arc)
    return tuple(out)


def path_length_m(path: Sequence[Segment]) -> float:
    """Total arc length of a path, m."""
    return float(sum(seg.length_m for seg in path))


def distance_to_path_m(path: Sequence[Segment], xy: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance of each point of ``xy`` (shape (n, 2), m) from the nearest segment, m."""
    p = np.asarray(xy, dtype=float).reshape(-1, 2)
    if not path:
        return np.full(len(p), np.inf)
    return np.min(np.stack([seg.distance_m(p) for seg in path]), axis=0)
