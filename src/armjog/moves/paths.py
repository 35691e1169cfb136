r"""Tip paths: straight lines, circular arcs, and waypoint polylines with rounded corners,
in the plane (points [x, y], the planar arm) or in space (points [x, y, z]).

A path is a tuple of :class:`Segment` objects, each parametrised by its arc length
s ∈ [0, L] in metres, so that |dp/ds| = 1:

* :class:`Line` from p0 to p1:  p(s) = p0 + s·u,  u = (p1 − p0)/L,  L = |p1 − p0|.
* :class:`Arc` about centre c, radius R, in the plane spanned by the orthonormal pair
  (e1, e2), from angle θ0 sweeping Δθ (positive: from e1 toward e2):
  p(s) = c + R·(cos θ(s)·e1 + sin θ(s)·e2),  θ(s) = θ0 + sign(Δθ)·s/R,  L = R|Δθ|.
  In the plane e1 = (1, 0), e2 = (0, 1): counter-clockwise is positive. In space an arc
  about a centre turns about an axis n (right-handed: counter-clockwise seen from the
  tip of n; default +z), and the arc through three points lies in their plane.
* :class:`Still`: the tip held at one point while the tool's pitch turns (a length of
  its own stands for the turn, so that the move has a parameter).

:func:`waypoint_path` joins waypoints by lines and rounds every corner by the arc tangent
to both lines (in their plane) whose midpoint is ``corner_m`` from the corner. For a turn
by θ, that arc has radius R = e / (sec(θ/2) − 1) and touches each line T = R·tan(θ/2)
from the corner (T is capped at half of the shorter neighbouring line, so arcs never
overlap). A corner that is not rounded (``corner_m = 0``) is a stop: the speed profile
comes to rest there.

Geometry only: no arm, no time. Points are metres in the arm's base frame.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from armjog.errors import InputError

#: A point in m: (x, y) in the plane or (x, y, z) in space.
Point = tuple[float, ...]

#: Turns smaller than this (rad) are straight: no corner arc, no stop.
STRAIGHT_RAD = 1e-9

#: Two unit tangents closer than this angle (rad) join smoothly (no stop between).
SMOOTH_RAD = 1e-6

_SHAPES = {2: "[x, y]", 3: "[x, y, z]"}


def check_point(name: str, value: object, dims: int | None = None) -> Point:
    """``value`` as a point of finite floats in m — [x, y] or [x, y, z], or exactly
    ``dims`` coordinates when given — or :class:`InputError` naming ``name``."""
    want = _SHAPES.get(dims or 0, "[x, y] or [x, y, z]")
    if (
        isinstance(value, (str, bytes))
        or not isinstance(value, Sequence)
        or len(value) not in ((dims,) if dims else (2, 3))
        or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)
    ):
        raise InputError(f"{name} must be a point {want} in m, got {value!r}", name)
    p = tuple(float(v) for v in value)
    if not all(math.isfinite(v) for v in p):
        raise InputError(f"{name} must be finite {want} in m, got {value!r}", name)
    return p


def _same_dims(name: str, p: Point, dims: int) -> Point:
    if len(p) != dims:
        raise InputError(
            f"{name} {list(p)} has {len(p)} coordinates but the path's points have {dims} "
            f"({_SHAPES[dims]}); give every point of a path the same form",
            name,
        )
    return p


def _norm(v: Sequence[float]) -> float:
    return math.sqrt(sum(c * c for c in v))


def _cross(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _angle(a: Sequence[float], b: Sequence[float]) -> float:
    """The angle between two vectors, rad (0 to π), accurate for small angles."""
    dot = sum(x * y for x, y in zip(a, b, strict=True))
    cross = abs(a[0] * b[1] - a[1] * b[0]) if len(a) == 2 else _norm(_cross(a, b))
    return math.atan2(cross, dot)


class Segment(ABC):
    """One piece of a tip path, parametrised by arc length s in m (0 ≤ s ≤ length_m)."""

    #: "line", "arc" or "still".
    kind: str = "segment"
    #: Coordinates per point: 2 (x, y) or 3 (x, y, z).
    dims: int = 2

    @property
    @abstractmethod
    def length_m(self) -> float:
        """Arc length L, m."""

    @abstractmethod
    def points(self, s_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """Points p(s) for an array of arc lengths (m); shape (n, dims), m."""

    @abstractmethod
    def point(self, s_m: float) -> Point:
        """One point p(s), m (the fast scalar path used every control tick)."""

    @abstractmethod
    def tangent(self, s_m: float) -> Point:
        """Unit tangent dp/ds at s."""

    @abstractmethod
    def distance_m(self, xy: NDArray[np.float64]) -> NDArray[np.float64]:
        """Distance of each point of ``xy`` (shape (n, dims), m) from the segment, m."""

    def critical_s(self) -> list[float]:
        """Arc lengths where a coordinate or the distance from the base is extreme inside
        the segment (checked exactly, not just on the sampling grid)."""
        return []

    @property
    def start(self) -> Point:
        return self.point(0.0)

    @property
    def end(self) -> Point:
        return self.point(self.length_m)


class Line(Segment):
    """Straight line from ``start`` to ``end`` (m; both [x, y] or both [x, y, z])."""

    kind = "line"

    def __init__(self, start: Sequence[float], end: Sequence[float]) -> None:
        self._p0 = check_point("start", start)
        self.dims = len(self._p0)
        self._p1 = _same_dims("end", check_point("end", end), self.dims)
        d = [b - a for a, b in zip(self._p0, self._p1, strict=True)]
        self._length = _norm(d)
        if self._length > 0.0:
            self._u: Point = tuple(c / self._length for c in d)
        else:
            self._u = (1.0,) + (0.0,) * (self.dims - 1)

    def __repr__(self) -> str:
        return f"Line({self._p0!r}, {self._p1!r})"

    @property
    def length_m(self) -> float:
        return self._length

    def points(self, s_m: NDArray[np.float64]) -> NDArray[np.float64]:
        s = np.asarray(s_m, dtype=float)
        return np.stack([p + s * u for p, u in zip(self._p0, self._u, strict=True)], axis=-1)

    def point(self, s_m: float) -> Point:
        if s_m >= self._length:
            return self._p1
        return tuple(p + s_m * u for p, u in zip(self._p0, self._u, strict=True))

    def tangent(self, s_m: float) -> Point:
        return self._u

    def distance_m(self, xy: NDArray[np.float64]) -> NDArray[np.float64]:
        """|p − (p0 + clip(u·(p − p0), 0, L)·u)|."""
        d = np.asarray(xy, dtype=float) - np.asarray(self._p0)
        along = np.clip(d @ np.asarray(self._u), 0.0, self._length)
        return np.asarray(np.linalg.norm(d - np.outer(along, self._u), axis=1))


class Still(Segment):
    """The tip held at ``point`` over a parameter of ``length_m`` (a turn of the tool's
    pitch in place: the planner gives the pitch along it)."""

    kind = "still"

    def __init__(self, point: Sequence[float], length_m: float) -> None:
        self._p = check_point("point", point)
        self.dims = len(self._p)
        if not (math.isfinite(length_m) and length_m > 0.0):
            raise InputError(f"length_m must be a positive length, got {length_m!r}", "length_m")
        self._length = float(length_m)

    @property
    def length_m(self) -> float:
        return self._length

    def points(self, s_m: NDArray[np.float64]) -> NDArray[np.float64]:
        s = np.asarray(s_m, dtype=float)
        return np.stack([np.full(s.shape, c) for c in self._p], axis=-1)

    def point(self, s_m: float) -> Point:
        return self._p

    def tangent(self, s_m: float) -> Point:
        return (0.0,) * self.dims

    def distance_m(self, xy: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(np.linalg.norm(np.asarray(xy, dtype=float) - self._p, axis=1))


class Arc(Segment):
    """Circular arc about ``center`` (m) of ``radius_m``, from ``start_angle_rad``
    sweeping ``sweep_rad`` (|sweep| ≤ 2π) in the plane of ``basis`` = (e1, e2), two
    orthonormal vectors (default: the x and y axes, so that in the plane the sweep is
    counter-clockwise positive)."""

    kind = "arc"

    def __init__(
        self,
        center: Sequence[float],
        radius_m: float,
        start_angle_rad: float,
        sweep_rad: float,
        *,
        basis: tuple[Sequence[float], Sequence[float]] | None = None,
    ) -> None:
        self.center = check_point("center", center)
        self.dims = len(self.center)
        if not (math.isfinite(radius_m) and radius_m > 0.0):
            raise InputError(
                f"radius_m must be a positive length in m, got {radius_m!r}", "radius_m"
            )
        if not (math.isfinite(sweep_rad) and 0.0 < abs(sweep_rad) <= 2.0 * math.pi + 1e-12):
            raise InputError(
                f"sweep must be nonzero and at most one full turn (2π rad), got {sweep_rad!r}",
                "sweep_rad",
            )
        if basis is None:
            z = (0.0,) * (self.dims - 2)
            basis = ((1.0, 0.0, *z), (0.0, 1.0, *z))
        self.e1: Point = tuple(float(v) for v in basis[0])
        self.e2: Point = tuple(float(v) for v in basis[1])
        self.radius_m = float(radius_m)
        self.theta0 = float(start_angle_rad)
        self.sweep = float(sweep_rad)
        self._dir = 1.0 if sweep_rad > 0 else -1.0
        self._end_theta = self.theta0 + self.sweep
        self._planar = self.dims == 2 and self.e1 == (1.0, 0.0) and self.e2 == (0.0, 1.0)

    def __repr__(self) -> str:
        basis = "" if self._planar else f", basis=({self.e1!r}, {self.e2!r})"
        return (
            f"Arc(center={self.center!r}, radius_m={self.radius_m!r}, "
            f"start_angle_rad={self.theta0!r}, sweep_rad={self.sweep!r}{basis})"
        )

    # ------------------------------------------------------------------ constructors
    @classmethod
    def about(
        cls,
        start: Sequence[float],
        center: Sequence[float],
        end: Sequence[float] | None = None,
        *,
        direction: str = "ccw",
        sweep_rad: float | None = None,
        axis: Sequence[float] | None = None,
        tolerance_m: float = 1e-4,
    ) -> Arc:
        """The arc from ``start`` about ``center``: to ``end`` going ``direction``
        ("ccw" or "cw"), or by ``sweep_rad`` (ccw positive) instead of an end.

        In space the arc turns about ``axis`` through the centre (default +z, the yaw
        axis' direction; "ccw" is right-handed about it), and ``start`` (and ``end``)
        must lie in the plane through the centre at right angles to it. ``end`` must
        be as far from the centre as ``start`` (within ``tolerance_m``); ``end ==
        start`` with an ``end`` given means a full circle.
        """
        p0 = check_point("start", start)
        dims = len(p0)
        c = _same_dims("center", check_point("center", center, None), dims)
        rel = [a - b for a, b in zip(p0, c, strict=True)]
        if (end is None) == (sweep_rad is None):
            raise InputError("give the arc either an end point or a sweep angle, not both", "to")
        if direction not in ("ccw", "cw"):
            raise InputError(f"direction must be 'ccw' or 'cw', got {direction!r}", "direction")
        basis = None
        if dims == 3:
            n = check_point("axis", (0.0, 0.0, 1.0) if axis is None else axis, 3)
            n_len = _norm(n)
            if n_len <= 1e-12:
                raise InputError(f"axis must be a direction [x, y, z], got {list(n)}", "axis")
            n = tuple(v / n_len for v in n)
            off = sum(a * b for a, b in zip(rel, n, strict=True))
            if abs(off) > tolerance_m:
                raise InputError(
                    f"the start is {off:.6g} m off the arc's plane (through the center at right "
                    f"angles to the axis {[round(v, 6) for v in n]}); move the center or the "
                    "axis, or use 'via' for an arc through three points",
                    "center",
                )
            r = _norm(rel)
            if r <= 1e-9:
                raise InputError(
                    "the arc's center is its start point; give a center off the path", "center"
                )
            e1 = tuple(v / r for v in rel)
            basis = (e1, _cross(n, e1))
            a0 = 0.0
        else:
            if axis is not None:
                raise InputError("an arc in the plane has no axis; leave it out", "axis")
            r = math.hypot(rel[0], rel[1])
            if r <= 1e-9:
                raise InputError(
                    "the arc's center is its start point; give a center off the path", "center"
                )
            a0 = math.atan2(rel[1], rel[0])
        if sweep_rad is not None:
            return cls(c, r, a0, sweep_rad, basis=basis)
        assert end is not None
        p1 = _same_dims("to", check_point("to", end), dims)
        rel1 = [a - b for a, b in zip(p1, c, strict=True)]
        if basis is not None:
            off1 = sum(a * b for a, b in zip(rel1, _cross(basis[0], basis[1]), strict=True))
            if abs(off1) > tolerance_m:
                raise InputError(
                    f"the end point is {off1:.6g} m off the arc's plane (through the center at "
                    "right angles to its axis); both ends must lie in it",
                    "to",
                )
            u1 = sum(a * b for a, b in zip(rel1, basis[0], strict=True))
            v1 = sum(a * b for a, b in zip(rel1, basis[1], strict=True))
        else:
            u1, v1 = rel1[0], rel1[1]
        r1 = math.hypot(u1, v1)
        if abs(r1 - r) > tolerance_m:
            raise InputError(
                f"the end point is {r1:.6g} m from the center but the start is {r:.6g} m: "
                "both must lie on one circle (move the end, or use 'via' for a three-point arc)",
                "to",
            )
        a1 = math.atan2(v1, u1)
        sweep = (a1 - a0) % (2.0 * math.pi)
        if direction == "cw":
            sweep = sweep - 2.0 * math.pi
        if abs(sweep) < 1e-12 or abs(abs(sweep) - 2.0 * math.pi) < 1e-12:
            sweep = 2.0 * math.pi if direction == "ccw" else -2.0 * math.pi
        return cls(c, r, a0, sweep, basis=basis)

    @classmethod
    def through(cls, start: Sequence[float], via: Sequence[float], end: Sequence[float]) -> Arc:
        """The arc from ``start`` through ``via`` to ``end`` (the circumcircle), in the
        plane of the three points.

        With b, c taken relative to a: in the plane, D = 2·(b × c) and the centre is
        a + (c_y|b|² − b_y|c|², b_x|c|² − c_x|b|²) / D, counter-clockwise iff D > 0; in
        space, with w = b × c, the centre is a + ((|b|²c − |c|²b) × w) / (2|w|²) and the
        arc turns about w. Collinear points (D or |w| ≈ 0) have no arc.
        """
        a = check_point("start", start)
        dims = len(a)
        b = _same_dims("via", check_point("via", via), dims)
        c = _same_dims("to", check_point("to", end), dims)
        bv = [p - q for p, q in zip(b, a, strict=True)]
        cv = [p - q for p, q in zip(c, a, strict=True)]
        scale = max(_norm(bv), _norm(cv), 1e-300)
        collinear = InputError(
            "start, via and to are on one line (or two coincide), so no arc passes "
            "through them; use line_to, or move 'via' off the line",
            "via",
        )
        if dims == 3:
            w = _cross(bv, cv)
            w2 = sum(v * v for v in w)
            if math.sqrt(w2) <= 1e-9 * scale * scale:
                raise collinear
            b2, c2 = sum(v * v for v in bv), sum(v * v for v in cv)
            m = [b2 * cc - c2 * bb for bb, cc in zip(bv, cv, strict=True)]
            o = tuple(v / (2.0 * w2) for v in _cross(m, w))
            center = tuple(p + q for p, q in zip(a, o, strict=True))
            r = _norm(o)
            n = tuple(v / math.sqrt(w2) for v in w)
            e1 = tuple(-v / r for v in o)
            e2 = _cross(n, e1)
            rel = [p - q for p, q in zip(c, center, strict=True)]
            u = sum(x * y for x, y in zip(rel, e1, strict=True))
            v = sum(x * y for x, y in zip(rel, e2, strict=True))
            sweep = math.atan2(v, u) % (2.0 * math.pi)
            return cls(center, r, 0.0, sweep, basis=(e1, e2))
        bx, by = bv
        cx, cy = cv
        d = 2.0 * (bx * cy - by * cx)
        if abs(d) <= 1e-9 * scale * scale:
            raise collinear
        b2, c2 = bx * bx + by * by, cx * cx + cy * cy
        ux = (cy * b2 - by * c2) / d
        uy = (bx * c2 - cx * b2) / d
        center2 = (a[0] + ux, a[1] + uy)
        r = math.hypot(ux, uy)
        a0 = math.atan2(a[1] - center2[1], a[0] - center2[0])
        a1 = math.atan2(c[1] - center2[1], c[0] - center2[0])
        ccw = d > 0  # via is on the left of start→end: counter-clockwise
        tau = 2.0 * math.pi
        sweep = (a1 - a0) % tau if ccw else -((a0 - a1) % tau)
        return cls(center2, r, a0, sweep)

    # ------------------------------------------------------------------ geometry
    @property
    def length_m(self) -> float:
        return self.radius_m * abs(self.sweep)

    def _theta(self, s: float) -> float:
        return self.theta0 + self._dir * s / self.radius_m

    def points(self, s_m: NDArray[np.float64]) -> NDArray[np.float64]:
        th = self.theta0 + self._dir * np.asarray(s_m, dtype=float) / self.radius_m
        co, si = self.radius_m * np.cos(th), self.radius_m * np.sin(th)
        if self._planar:
            return np.stack([self.center[0] + co, self.center[1] + si], axis=-1)
        return np.stack(
            [c + co * a + si * b for c, a, b in zip(self.center, self.e1, self.e2, strict=True)],
            axis=-1,
        )

    def point(self, s_m: float) -> Point:
        th = self._end_theta if s_m >= self.length_m else self._theta(s_m)
        co, si = self.radius_m * math.cos(th), self.radius_m * math.sin(th)
        if self._planar:
            return (self.center[0] + co, self.center[1] + si)
        return tuple(
            c + co * a + si * b for c, a, b in zip(self.center, self.e1, self.e2, strict=True)
        )

    def tangent(self, s_m: float) -> Point:
        th = self._theta(s_m)
        co, si = -self._dir * math.sin(th), self._dir * math.cos(th)
        if self._planar:
            return (co, si)
        return tuple(co * a + si * b for a, b in zip(self.e1, self.e2, strict=True))

    def _on_arc(self, theta: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether angles ``theta`` lie within the sweep."""
        rel = (theta - self.theta0) * self._dir % (2.0 * math.pi)
        return np.asarray(rel <= abs(self.sweep) + 1e-12)

    def distance_m(self, xy: NDArray[np.float64]) -> NDArray[np.float64]:
        """√(h² + (ρ − R)²) where the direction of p from c, in the arc's plane, lies in
        the sweep (ρ: the distance from c in the plane, h: from the plane), else the
        distance to the nearer end point."""
        p = np.asarray(xy, dtype=float)
        d = p - np.asarray(self.center)
        a1, a2 = d @ np.asarray(self.e1), d @ np.asarray(self.e2)
        h2 = np.maximum(np.sum(d * d, axis=1) - a1 * a1 - a2 * a2, 0.0) if self.dims == 3 else 0.0
        radial = np.sqrt(h2 + (np.hypot(a1, a2) - self.radius_m) ** 2)
        e0, e1 = np.asarray(self.start), np.asarray(self.end)
        ends = np.minimum(np.linalg.norm(p - e0, axis=1), np.linalg.norm(p - e1, axis=1))
        return np.where(self._on_arc(np.arctan2(a2, a1)), radial, ends)

    def critical_s(self) -> list[float]:
        """Where the arc is extreme in a coordinate (in the plane: angles kπ/2) or in
        distance from the base (the direction of the base ± π), within the sweep."""
        angles = []
        for a, b in zip(self.e1, self.e2, strict=True):
            if a != 0.0 or b != 0.0:
                th = math.atan2(b, a)
                angles += [th, th + math.pi]
        ca = sum(c * a for c, a in zip(self.center, self.e1, strict=True))
        cb = sum(c * b for c, b in zip(self.center, self.e2, strict=True))
        if math.hypot(ca, cb) > 0.0:
            away = math.atan2(cb, ca)
            angles += [away, away + math.pi]
        out = set()
        for th in angles:
            rel = (th - self.theta0) * self._dir % (2.0 * math.pi)
            if 0.0 < rel < abs(self.sweep):
                out.add(rel * self.radius_m)
        return sorted(out)


def smooth_join(a: Segment, b: Segment) -> bool:
    """True if ``b`` starts in the direction ``a`` ends (no corner between them); a
    :class:`Still` joins nothing smoothly."""
    ta, tb = a.tangent(a.length_m), b.tangent(0.0)
    if not any(ta) or not any(tb):
        return False
    return _angle(ta, tb) <= SMOOTH_RAD


def waypoint_path(points: Sequence[Sequence[float]], corner_m: float = 0.0) -> tuple[Segment, ...]:
    """Lines through ``points`` (m, all [x, y] or all [x, y, z]), each corner rounded so
    the path passes within ``corner_m`` of it (0: sharp corners, where the move stops).

    Repeated points are dropped. See the module docstring for the corner arcs.
    """
    if not (math.isfinite(corner_m) and corner_m >= 0.0):
        raise InputError(f"corner_m must be a length >= 0 in m, got {corner_m!r}", "corner_m")
    pts: list[Point] = []
    for i, p in enumerate(points):
        q = check_point(f"points[{i}]", p)
        if pts:
            _same_dims(f"points[{i}]", q, len(pts[0]))
        if not pts or _norm([a - b for a, b in zip(q, pts[-1], strict=True)]) > 1e-12:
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
        if len(u1) == 2:
            turn = math.atan2(u1[0] * u2[1] - u1[1] * u2[0], u1[0] * u2[0] + u1[1] * u2[1])
        else:
            turn = _angle(u1, u2)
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
        a = tuple(c - u * tangent_len for c, u in zip(v, u1, strict=True))
        if len(u1) == 2:
            side = 1.0 if turn > 0 else -1.0  # the centre is left of u1 for a left turn
            center: Point = (a[0] - side * u1[1] * radius, a[1] + side * u1[0] * radius)
            a0 = math.atan2(a[1] - center[1], a[0] - center[0])
            arcs[i] = Arc(center, radius, a0, turn)
        else:
            # In the lines' plane: n points from u1 toward u2, the centre is R along it.
            dot = sum(x * y for x, y in zip(u1, u2, strict=True))
            n = [y - dot * x for x, y in zip(u1, u2, strict=True)]
            n_len = _norm(n)
            n = [c / n_len for c in n]
            center = tuple(c + radius * k for c, k in zip(a, n, strict=True))
            e1 = tuple(-k for k in n)
            arcs[i] = Arc(center, radius, 0.0, turn, basis=(e1, u1))
        trim_out[i] = tangent_len
        trim_in[i + 1] = tangent_len
    out: list[Segment] = []
    for i, line in enumerate(lines):
        p0 = line.point(trim_in[i])
        p1 = line.point(line.length_m - trim_out[i])
        if _norm([b - a for a, b in zip(p0, p1, strict=True)]) > 1e-12:
            out.append(Line(p0, p1))
        arc = arcs[i] if i < len(arcs) else None
        if arc is not None:
            out.append(arc)
    return tuple(out)


def path_length_m(path: Sequence[Segment]) -> float:
    """Total arc length of a path, m."""
    return float(sum(seg.length_m for seg in path))


def distance_to_path_m(path: Sequence[Segment], xy: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance of each point of ``xy`` (shape (n, dims), m) from the nearest segment, m."""
    dims = path[0].dims if path else np.asarray(xy).shape[-1]
    p = np.asarray(xy, dtype=float).reshape(-1, dims)
    if not path:
        return np.full(len(p), np.inf)
    return np.min(np.stack([seg.distance_m(p) for seg in path]), axis=0)
