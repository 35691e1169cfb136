r"""Plan a move: check the whole path against the limits, then time it.

:meth:`Planner.plan` takes a path (segments from :mod:`armjog.moves.paths`) and the
arm's pose, and

1. samples the path densely (every :data:`SAMPLE_M` of the reach at most, plus every
   point where an arc is extreme in x, y or distance from the base);
2. solves the inverse kinematics of every sample on the arm's current elbow branch,
   unwrapped continuously (:class:`armjog.moves.limits.PoseLimits`);
3. checks every sample against the joint, link-angle, reach, floor and box limits. If
   one fails it raises :class:`armjog.errors.PathError` saying where (segment,
   fraction along it, point, which limit, by how much) — unless ``route="joint"``, in
   which case each failing stretch is replaced by a straight line *in joint space*
   from the last good sample before it to the first good one after it (on the same
   branch, so its tip curve is again checked, for the floor and box). If the end
   itself is out of this branch's reach but within the other's, the joint-space route
   goes to the other branch through the straight-arm pose (d = β_abs − α = 0), where
   it stops for :data:`DWELL_S` so that the controller takes the new branch there
   (it takes ``elbow_preference`` at a singular pose, so that is the only branch it
   can switch to, and the crossing direction is chosen accordingly);
4. splits the path into runs between stops (sharp corners, the ends of joint-space
   stretches) and gives each run a speed profile (:class:`armjog.moves.profile.Profile`).

The result, a :class:`Plan`, knows its duration, gives the tip point at any time
exactly on the path, and makes :class:`~armjog.moves.trajectory.MoveTrajectory`
objects for :meth:`armjog.control.loop.JogLoop.follow`.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from armjog.config import ArmConfig
from armjog.control.settings import jog_settings
from armjog.errors import PathError
from armjog.moves.limits import BRANCH_SWITCH, OK, PoseLimits
from armjog.moves.paths import Point, Segment, smooth_join
from armjog.moves.profile import Dwell, Limits, Profile, TimeLaw

if TYPE_CHECKING:
    from armjog.moves.trajectory import MoveTrajectory

Array = NDArray[np.float64]
Route = Literal["cartesian", "joint"]
ROUTES: tuple[str, ...] = ("cartesian", "joint")

#: Moves cruise at most at this fraction of ``workspace.max_tip_speed_mps``, so the
#: controller's own tip-speed check never has to cut a step (which would cost accuracy).
SPEED_MARGIN = 0.98

#: Longest path the planner samples, in reaches (at SAMPLE_M: 150,000 samples).
MAX_PATH_REACHES = 300

#: Largest distance between check samples, as a fraction of the reach.
SAMPLE_M = 0.002

#: Good stretches shorter than this fraction of the reach, between two failing ones,
#: are routed through joint space together with them (no stop-and-go).
MERGE_GAP = 0.01

#: |sin(β − α)| below which an interior sample counts as singular for the branch check.
SINGULAR_SIN = 1e-5

#: Samples of a joint-space stretch (for checking its tip curve and timing it).
JOINT_SAMPLES = 400

#: Share of the acceleration limits a pause or resume may use on top of the plan
#: (the planner leaves 1 − ACCEL_MARGIN unused).
RAMP_SHARE = 0.2

#: Shortest pause/resume ramp, s.
MIN_RAMP_S = 0.05

#: Rest at the straight-arm pose when changing elbow branch, s.
DWELL_S = 0.1


@dataclass(frozen=True)
class Run:
    """One rest-to-rest piece of a plan, with its speed profile.

    Attributes:
        kind: "cartesian" (along the given path), "joint" (straight in joint space) or
            "dwell" (standing still).
        profile: Its time law; the parameter is the path's arc length (m) for
            "cartesian" and the fraction 0…1 of the joint motion for "joint".
        point: Exact tip point (m) at a parameter value.
        xy: The tip at the profile's samples, shape (n, 2), m.
        joints: Joint angles (α, β) at the samples, shape (n, 2), rad.
        first_segment: Index of the path segment the run starts in (for messages).
    """

    kind: str
    profile: TimeLaw
    point: Callable[[float], Point]
    xy: Array
    joints: Array
    first_segment: int

    @property
    def duration_s(self) -> float:
        return self.profile.duration_s


@dataclass(frozen=True)
class Plan:
    """A checked, timed move from ``start_pose`` to ``end_pose``.

    Attributes:
        runs: Rest-to-rest pieces, in order.
        start_pose: (α, β) at the start, rad; end_pose: at the end.
        start_point: The tip at the start, m; end_point: at the end.
        routed: True if some stretch goes through joint space.
        ramp_s: Time a pause needs to slow from the planned speed to a standstill
            within the limits, s: max over joints of ċ_peak / (RAMP_SHARE · a), and the
            same for the tip.
    """

    runs: tuple[Run, ...]
    start_pose: tuple[float, float]
    end_pose: tuple[float, float]
    start_point: Point
    end_point: Point
    routed: bool = False
    ramp_s: float = MIN_RAMP_S
    _starts: list[float] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        t = 0.0
        for run in self.runs:
            self._starts.append(t)
            t += run.duration_s

    @property
    def duration_s(self) -> float:
        """Total time, s."""
        return float(sum(r.duration_s for r in self.runs))

    def run_ends_s(self) -> list[float]:
        """Times at which a run ends (the tip is at rest, exactly on a planned point), s."""
        return [t + r.duration_s for t, r in zip(self._starts, self.runs, strict=True)]

    def point_at(self, t_s: float) -> Point:
        """The tip reference at time ``t_s`` from the start (clamped to the ends), m."""
        if not self.runs:
            return self.end_point
        k = max(0, bisect.bisect_right(self._starts, t_s) - 1)
        run = self.runs[k]
        return run.point(run.profile.param_at(t_s - self._starts[k]))

    def polyline(self) -> Array:
        """The tip path at the check samples, shape (n, 2), m (for drawing)."""
        if not self.runs:
            return np.asarray([self.start_point, self.end_point], dtype=float)
        return np.concatenate([r.xy for r in self.runs])

    def speeds(self) -> Array:
        """Planned tip speed at the points of :meth:`polyline`, m/s."""
        if not self.runs:
            return np.zeros(2)
        return np.concatenate([r.profile.speeds_at_samples() for r in self.runs])

    def trajectory(self) -> MoveTrajectory:
        """A fresh trajectory object for :meth:`JogLoop.follow`."""
        from armjog.moves.trajectory import MoveTrajectory

        return MoveTrajectory(self)


def _grid(segments: Sequence[Segment], step_m: float) -> tuple[Array, Array, NDArray[np.int_]]:
    """Dense samples of a path: global arc length, points (n, 2), segment index.

    Every segment contributes at least 16 cells, its critical points, and both ends;
    the shared end of two segments appears once per segment (so a corner stays sharp).
    """
    s_all, xy_all, seg_all = [], [], []
    offset = 0.0
    for i, seg in enumerate(segments):
        length = seg.length_m
        n = max(16, math.ceil(length / step_m))
        local = np.union1d(np.linspace(0.0, length, n + 1), seg.critical_s())
        local = local[(local >= 0.0) & (local <= length)]
        s_all.append(offset + local)
        xy_all.append(seg.points(local))
        seg_all.append(np.full(len(local), i))
        offset += length
    return np.concatenate(s_all), np.concatenate(xy_all), np.concatenate(seg_all)


class Planner:
    """Checks and times moves for one arm configuration.

    Args:
        config: The arm.
        speed_mps: Default cruise speed of the tip, m/s (default and upper bound: the
            config's ``workspace.max_tip_speed_mps``).
    """

    def __init__(self, config: ArmConfig, speed_mps: float | None = None) -> None:
        self.config = config
        self.limits = PoseLimits(config)
        self.arm = config.arm
        ja, jb = config.joints["alpha"], config.joints["beta"]
        self.joint_rate = (ja.max_rate, jb.max_rate)
        self.joint_accel = (ja.max_accel, jb.max_accel)
        # The same tip acceleration the jog controller allows itself.
        self.tip_accel = jog_settings(config).tip_accel
        self.max_speed = config.max_tip_speed
        self.speed = self.check_speed(speed_mps) if speed_mps is not None else self.max_speed
        self.step_m = SAMPLE_M * self.arm.reach

    def check_speed(self, speed_mps: float) -> float:
        """``speed_mps`` if it is a speed in (0, max_tip_speed], else :class:`PathError`."""
        if not (
            isinstance(speed_mps, (int, float))
            and not isinstance(speed_mps, bool)
            and math.isfinite(speed_mps)
            and speed_mps > 0
        ):
            raise PathError(f"speed must be a positive number in m/s, got {speed_mps!r}")
        if speed_mps > self.max_speed * (1 + 1e-12):
            raise PathError(
                f"speed {speed_mps:g} m/s is above this arm's workspace.max_tip_speed_mps = "
                f"{self.max_speed:g} m/s; use at most that"
            )
        return float(speed_mps)

    def _limits(self, speed: float) -> Limits:
        tip_speed = min(speed, SPEED_MARGIN * self.max_speed)
        return Limits(tip_speed, self.tip_accel, self.joint_rate, self.joint_accel)

    # ------------------------------------------------------------------ public
    def plan(
        self,
        segments: Sequence[Segment],
        start_pose: tuple[float, float],
        *,
        speed_mps: float | None = None,
        route: Route = "cartesian",
        elbow: str | None = None,
    ) -> Plan:
        """Check and time a move along ``segments`` from the pose ``start_pose``.

        The path must begin where the tip is (within 1e-6 of the reach).

        Args:
            segments: The path.
            start_pose: (α, β) of the arm now, rad, in the config's convention.
            speed_mps: Cruise speed, m/s (default: the planner's).
            route: "cartesian" refuses any path that breaks a limit; "joint" goes
                through joint space where the path cannot be followed.
            elbow: "up" or "down": the side of the base-to-tip line the elbow must be
                on at the end (:meth:`PoseLimits.elbow_sign`). If the arm is on the
                other side, the move goes there in joint space through a straight-arm
                pose (needs ``route="joint"``); None keeps the present branch where
                it can, else takes the other.

        Raises:
            PathError: the path breaks a limit (``where`` says where), its start is not
                the tip, or the speed is out of range.
        """
        if route not in ROUTES:
            raise PathError(f"route must be 'cartesian' or 'joint', got {route!r}")
        if elbow not in (None, "up", "down"):
            raise PathError(f"elbow must be 'up' or 'down', got {elbow!r}", where="elbow")
        speed = self.speed if speed_mps is None else self.check_speed(speed_mps)
        a0, b0 = float(start_pose[0]), float(start_pose[1])
        tip0 = self._check_start(a0, b0)
        segs = [s for s in segments if s.length_m > 1e-12]
        if not segs and elbow is not None:  # the elbow to change where the tip is
            wanted = self.limits.elbow_sign(tip0[0], tip0[1], elbow)
            if wanted != self.limits.branch_sign(a0, b0):
                return self._change_elbow(tip0, (a0, b0), tip0, wanted, elbow, speed, route)
        if not segs:
            return Plan((), (a0, b0), (a0, b0), tip0, tip0)
        p_start = segs[0].start
        gap = math.hypot(p_start[0] - tip0[0], p_start[1] - tip0[1])
        if gap > 1e-6 * self.arm.reach:
            raise PathError(
                f"the path starts at ({p_start[0]:.6g}, {p_start[1]:.6g}) m but the tip is at "
                f"({tip0[0]:.6g}, {tip0[1]:.6g}) m ({gap:.3g} m away); start the path at the tip",
                where="start",
            )
        total_m = sum(seg.length_m for seg in segs)
        if total_m > MAX_PATH_REACHES * self.arm.reach:
            # Checked before sampling: a path this long (a typo'd target, an arc through
            # nearly collinear points) would need more samples than memory holds.
            raise PathError(
                f"the path is {total_m:.4g} m long, more than {MAX_PATH_REACHES} times this "
                f"arm's reach ({self.arm.reach:.4g} m); check the target or the arc's points",
                where="whole path",
            )
        sign = self.limits.branch_sign(a0, b0)
        if elbow is not None:
            end = segs[-1].end
            wanted = self.limits.elbow_sign(end[0], end[1], elbow)
            if wanted != sign:
                if len(segs) != 1:
                    raise PathError(
                        f"the elbow is to be {elbow} at ({end[0]:.4g}, {end[1]:.4g}) m but is "
                        "on the other side now; only a move_to can change it",
                        where="elbow",
                    )
                return self._change_elbow(end, (a0, b0), tip0, wanted, elbow, speed, route)
        s, xy, seg_index = _grid(segs, self.step_m)
        xy[0] = tip0  # exactly the present tip
        jp = self.limits.inverse(xy, sign, (a0, b0))
        code = self.limits.violations(jp.alpha, jp.beta, xy, jp.reach)
        self._mark_branch_switches(code, jp.alpha, jp.beta, xy, sign)
        bad = code != OK
        bad[0] = False  # the present pose (checked above)
        q = np.stack([jp.alpha, jp.beta], axis=-1)
        if bad.any() and route == "cartesian":
            k = int(np.argmax(bad))
            raise self._path_error(segs, s, seg_index, xy, q, code, k, route)

        last = len(s) - 1
        tail: list[Run] = []
        end_pose = (float(q[-1, 0]), float(q[-1, 1]))
        if bad[-1] and elbow is not None:  # the other branch is not wanted
            err = self._path_error(segs, s, seg_index, xy, q, code, len(s) - 1, route)
            raise PathError(f"{err}, with the elbow {elbow}", err.where)
        if bad[-1]:  # the end is out of this branch's reach: try the other branch
            last = int(np.flatnonzero(~bad)[-1])
            q_from = (float(q[last, 0]), float(q[last, 1]))
            try:
                tail, end_pose = self._branch_change(q_from, segs[-1].end, -sign, speed)
            except PathError as exc:
                err = self._path_error(segs, s, seg_index, xy, q, code, len(s) - 1, route)
                raise PathError(f"{err}; on the other elbow branch: {exc}", err.where) from None
            tail = [
                Run(r.kind, r.profile, r.point, r.xy, r.joints, int(seg_index[last])) for r in tail
            ]

        runs: list[Run] = []
        for kind, i0, i1 in self._pieces(s, bad, segs, seg_index, last):
            if kind == "cartesian":
                runs.append(self._cartesian_run(segs, s, seg_index, xy, q, i0, i1, speed))
            else:
                q0 = (float(q[i0, 0]), float(q[i0, 1]))
                q1 = (float(q[i1, 0]), float(q[i1, 1]))
                try:
                    runs.append(self._joint_run(q0, q1, speed))
                except PathError as exc:
                    err = self._path_error(
                        segs, s, seg_index, xy, q, code, int(np.argmax(bad[i0:]) + i0), route
                    )
                    raise PathError(f"{err}; {exc}", err.where) from None
        runs += tail
        return Plan(
            tuple(runs),
            (a0, b0),
            end_pose,
            tip0,
            segs[-1].end,
            routed=any(r.kind != "cartesian" for r in runs),
            ramp_s=self._ramp_s(runs),
        )

    def plan_joint(
        self,
        start_pose: tuple[float, float],
        end_pose: tuple[float, float],
        *,
        speed_mps: float | None = None,
    ) -> Plan:
        """A move straight through joint space from ``start_pose`` to ``end_pose``
        (rad, on one elbow branch), its tip curve checked against every limit."""
        speed = self.speed if speed_mps is None else self.check_speed(speed_mps)
        q0 = (float(start_pose[0]), float(start_pose[1]))
        q1 = (float(end_pose[0]), float(end_pose[1]))
        tip0 = self._check_start(*q0)
        if max(abs(q1[0] - q0[0]), abs(q1[1] - q0[1])) <= 1e-12:
            return Plan((), q0, q0, tip0, tip0)
        run = self._joint_run(q0, q1, speed)
        return Plan(
            (run,), q0, q1, tip0, self.arm.tip(*q1), routed=True, ramp_s=self._ramp_s([run])
        )

    # ------------------------------------------------------------------ checking
    def _check_start(self, a0: float, b0: float) -> Point:
        tip0 = self.arm.tip(a0, b0)
        code = self.limits.violations(np.array([a0]), np.array([b0]), np.array([tip0]))[0]
        if code != OK:
            raise PathError(
                "the arm's present pose already breaks a limit: "
                + self.limits.describe(int(code), a0, b0, *tip0),
                where="start",
            )
        return tip0

    def _mark_branch_switches(
        self, code: NDArray[np.int_], alpha: Array, beta: Array, xy: Array, sign: float
    ) -> None:
        """Interior samples at a singular pose where the controller's preferred branch
        is not the one planned on: it would switch branches there."""
        singular = np.abs(np.sin(self.limits.link_angle(alpha, beta))) < SINGULAR_SIN
        singular[0] = singular[-1] = False
        for k in np.flatnonzero(singular & (code == OK)):
            if self.limits.preferred_sign(float(xy[k, 0]), float(xy[k, 1])) != sign:
                code[k] = BRANCH_SWITCH

    def _path_error(
        self,
        segs: Sequence[Segment],
        s: Array,
        seg_index: NDArray[np.int_],
        xy: Array,
        q: Array,
        code: NDArray[np.int_],
        k: int,
        route: str,
    ) -> PathError:
        i = int(seg_index[k])
        seg = segs[i]
        s_before = float(sum(x.length_m for x in segs[:i]))
        local = float(s[k]) - s_before
        frac = local / seg.length_m if seg.length_m > 0 else 0.0
        x, y = float(xy[k, 0]), float(xy[k, 1])
        what = self.limits.describe(int(code[k]), float(q[k, 0]), float(q[k, 1]), x, y)
        where = (
            f"segment {i + 1} of {len(segs)} ({seg.kind}), {100 * frac:.1f}% along it "
            f"(s = {local:.4g} of {seg.length_m:.4g} m), point ({x:.4g}, {y:.4g}) m"
        )
        if route == "cartesian":
            hint = (
                'pass route = "joint" to go through joint space where the path cannot be followed'
            )
        elif k == len(s) - 1:
            hint = "the end point cannot be reached on this elbow branch"
        else:
            hint = "a joint-space route does not get around it either"
        return PathError(f"unreachable at {where}: {what}; {hint}", where=where)

    def _pieces(
        self,
        s: Array,
        bad: NDArray[np.bool_],
        segs: Sequence[Segment],
        seg_index: NDArray[np.int_],
        last: int,
    ) -> list[tuple[str, int, int]]:
        """Samples 0…last as rest-to-rest pieces (kind, first sample, last sample):
        Cartesian stretches split at sharp corners, and joint-space stretches around the
        samples that fail (from the last good sample before to the first good one after;
        failing stretches closer than :data:`MERGE_GAP` are merged)."""
        spans: list[list[int]] = []
        for k in np.flatnonzero(bad[: last + 1]):
            if spans and s[k] - s[spans[-1][1] - 1] <= MERGE_GAP * self.arm.reach:
                spans[-1][1] = int(k) + 1
            else:
                spans.append([int(k) - 1, int(k) + 1])
        # At a sharp corner the join appears twice (end of one segment, start of the
        # next): cut between the two.
        corners = [
            k
            for k in range(1, last + 1)
            if seg_index[k] != seg_index[k - 1]
            and not smooth_join(segs[seg_index[k - 1]], segs[seg_index[k]])
        ]
        pieces: list[tuple[str, int, int]] = []

        def cartesian(a: int, b: int) -> None:
            lo = a
            for k in (k for k in corners if a < k <= b):
                if k - 1 > lo:
                    pieces.append(("cartesian", lo, k - 1))
                lo = k
            if b > lo:
                pieces.append(("cartesian", lo, b))

        cursor = 0
        for a, b in spans:
            cartesian(cursor, a)
            pieces.append(("joint", a, b))
            cursor = b
        cartesian(cursor, last)
        return pieces

    # ------------------------------------------------------------------ runs
    def _cartesian_run(
        self,
        segs: Sequence[Segment],
        s: Array,
        seg_index: NDArray[np.int_],
        xy: Array,
        q: Array,
        i0: int,
        i1: int,
        speed: float,
    ) -> Run:
        """Along the path from sample i0 to i1 (no sharp corner in between); the
        profile's parameter is the path's global arc length, m."""
        keep = np.concatenate([[True], np.diff(s[i0 : i1 + 1]) > 1e-15])
        ss = s[i0 : i1 + 1][keep]
        pts = xy[i0 : i1 + 1][keep]
        qq = q[i0 : i1 + 1][keep]
        if len(ss) < 3:  # a sliver between a corner and a joint-space stretch
            ss, pts, qq = _refine(ss, pts, qq)
        profile = Profile(ss, pts, qq, self._limits(speed))
        offsets = np.concatenate([[0.0], np.cumsum([g.length_m for g in segs])]).tolist()
        final = len(segs) - 1

        def point(param: float) -> Point:
            j = min(final, max(0, bisect.bisect_right(offsets, param) - 1))
            return segs[j].point(param - offsets[j])

        return Run("cartesian", profile, point, pts, qq, int(seg_index[i0]))

    def _joint_run(
        self, q0: tuple[float, float], q1: tuple[float, float], speed: float, segment: int = 0
    ) -> Run:
        """Straight through joint space from q0 to q1 (rad); parameter λ ∈ [0, 1].

        Raises:
            PathError: its tip curve breaks a Cartesian limit, or it would pass through
                a singular pose (the controller could take the other branch there).
        """
        lam = np.linspace(0.0, 1.0, JOINT_SAMPLES + 1)
        qa = np.asarray(q0)
        dq = np.asarray(q1) - qa
        q = qa + lam[:, None] * dq
        pts = self.limits.forward(q[:, 0], q[:, 1])
        code = self.limits.violations(q[:, 0], q[:, 1], pts)
        sd = np.sin(self.limits.link_angle(q[:, 0], q[:, 1]))
        inner = np.abs(sd) >= SINGULAR_SIN
        flips = np.flatnonzero(inner & (np.sign(sd) != np.sign(sd[len(sd) // 2])))
        if code.any() or len(flips):
            k = int(np.argmax(code != OK)) if code.any() else int(flips[0])
            x, y = float(pts[k, 0]), float(pts[k, 1])
            what = (
                self.limits.describe(int(code[k]), float(q[k, 0]), float(q[k, 1]), x, y)
                if code.any()
                else "the elbow would pass through a singular pose (straight or folded)"
            )
            raise PathError(
                f"the joint-space route breaks a limit {100 * lam[k]:.1f}% along it, at "
                f"({x:.4g}, {y:.4g}) m: {what}",
                where=f"joint-space route, point ({x:.4g}, {y:.4g}) m",
            )
        profile = Profile(lam, pts, q, self._limits(speed))
        l1, l2, relative = self.arm.l1, self.arm.l2, self.limits.relative
        a0, b0, da, db = float(qa[0]), float(qa[1]), float(dq[0]), float(dq[1])

        def point(param: float) -> Point:
            lam_ = min(1.0, max(0.0, param))
            a = a0 + lam_ * da
            b = b0 + lam_ * db
            bb = a + b if relative else b
            return l1 * math.cos(a) + l2 * math.cos(bb), l1 * math.sin(a) + l2 * math.sin(bb)

        return Run("joint", profile, point, pts, q, segment)

    def _change_elbow(
        self,
        end: Point,
        q0: tuple[float, float],
        tip0: Point,
        sign: float,
        elbow: str,
        speed: float,
        route: Route,
    ) -> Plan:
        """A move to ``end`` that must arrive on the other elbow branch: through joint
        space, by way of a straight-arm pose."""
        if route != "joint":
            raise PathError(
                f"the elbow is to be {elbow} at ({end[0]:.4g}, {end[1]:.4g}) m but is on "
                'the other side now; changing it needs route = "joint" (the default of '
                "move_to): it swings through a straight-arm pose instead of following a line",
                where="elbow",
            )
        try:
            runs, end_pose = self._branch_change(q0, end, sign, speed)
        except PathError as exc:
            raise PathError(
                f"cannot bring the elbow {elbow} at ({end[0]:.4g}, {end[1]:.4g}) m: {exc}",
                where="elbow",
            ) from None
        return Plan(tuple(runs), q0, end_pose, tip0, end, routed=True, ramp_s=self._ramp_s(runs))

    def _branch_change(
        self, q0: tuple[float, float], target: Point, sign: float, speed: float
    ) -> tuple[list[Run], tuple[float, float]]:
        """Joint-space runs from q0 to ``target`` on branch ``sign`` through a straight-arm
        pose, with a dwell there. Returns the runs and the final pose.

        In (α, d) coordinates the straight line from (α0, d0) to (α1, d1) crosses d = 0
        at λ = d0 / (d0 − d1); the crossing pose (α*, d = 0) must be one where the
        controller prefers ``sign`` and within every limit, so α* is the allowed angle
        nearest that crossing (in 1° steps).
        """
        lim = self.limits
        q1s = lim.inverse(np.asarray([target], dtype=float), sign, q0)
        # The same pose a turn away may be the one inside the joint limits.
        q1 = (
            _into(float(q1s.alpha[0]), lim.a_lo, lim.a_hi),
            _into(float(q1s.beta[0]), lim.b_lo, lim.b_hi),
        )
        q1s = type(q1s)(np.array([q1[0]]), np.array([q1[1]]), q1s.reach)
        code = lim.violations(q1s.alpha, q1s.beta, np.asarray([target]), q1s.reach)[0]
        if code != OK:
            raise PathError(lim.describe(int(code), q1[0], q1[1], *target))
        d0 = float(lim.link_angle(np.array(q0[0]), np.array(q0[1])))
        d1 = float(lim.link_angle(np.array(q1[0]), np.array(q1[1])))
        k = math.floor(max(d0, d1) / (2 * math.pi))
        d_star = 2 * math.pi * k
        if not min(d0, d1) <= d_star <= max(d0, d1):
            raise PathError("the way there does not pass the straight-arm pose")
        lam = (d0 - d_star) / (d0 - d1) if d0 != d1 else 0.0
        a_cross = q0[0] + lam * (q1[0] - q0[0])
        candidates = sorted(
            np.arange(math.ceil(math.degrees(lim.a_lo)), math.floor(math.degrees(lim.a_hi)) + 1),
            key=lambda deg: abs(math.radians(float(deg)) - a_cross),
        )
        problem = "no straight-arm pose where the controller would take that branch"
        for deg in candidates[:40]:
            a_star = math.radians(float(deg))
            x, y = lim.r_max * math.cos(a_star), lim.r_max * math.sin(a_star)
            if lim.preferred_sign(x, y) != sign:
                continue
            q_star = (a_star, d_star if lim.relative else a_star + d_star)
            pose_code = lim.violations(
                np.array([q_star[0]]), np.array([q_star[1]]), np.array([[x, y]])
            )[0]
            if pose_code != OK:
                problem = lim.describe(int(pose_code), q_star[0], q_star[1], x, y)
                continue
            try:
                first = self._joint_run(q0, q_star, speed)
                second = self._joint_run(q_star, q1, speed)
            except PathError as exc:
                problem = str(exc)
                continue
            p_star = first.point(1.0)
            dwell = Run(
                "dwell",
                Dwell(DWELL_S),
                lambda _p, p=p_star: p,  # type: ignore[misc]
                np.array([p_star]),
                np.array([q_star]),
                0,
            )
            return [first, dwell, second], q1
        raise PathError(problem)

    def _ramp_s(self, runs: Sequence[Run]) -> float:
        ramp = MIN_RAMP_S
        for run in runs:
            for w, a in zip(run.profile.peak_joint_rate(), self.joint_accel, strict=True):
                ramp = max(ramp, float(w) / (RAMP_SHARE * a))
            v = float(np.max(run.profile.speeds_at_samples()))
            ramp = max(ramp, v / (RAMP_SHARE * self.tip_accel))
        return ramp


def _into(angle: float, lo: float, hi: float) -> float:
    """``angle`` if it is in [lo, hi]; else shifted by whole turns into it if a shift
    fits; else unchanged."""
    if lo <= angle <= hi:
        return angle
    k = math.ceil((lo - angle) / (2 * math.pi) - 1e-12)
    shifted = angle + 2 * math.pi * k
    return shifted if shifted <= hi + 1e-12 else angle


def _refine(s: Array, xy: Array, q: Array) -> tuple[Array, Array, Array]:
    """Two samples made three, by linear interpolation (a profile needs three)."""
    mid = 0.5 * (s[0] + s[-1])
    return (
        np.array([s[0], mid, s[-1]]),
        np.array([xy[0], 0.5 * (xy[0] + xy[-1]), xy[-1]]),
        np.array([q[0], 0.5 * (q[0] + q[-1]), q[-1]]),
    )
