r"""Plan a move: check the whole path against the arm's limits, then time it.

The planner works on the arm's model (:class:`~armjog.core.model.ArmModel`: joint
vectors q, task points p) and on the very limit objects the jog controller enforces
(:mod:`armjog.control.limits`, from :func:`~armjog.control.settings.jog_settings`).
:meth:`Planner.plan` takes a path (segments from :mod:`armjog.moves.paths`, points [x, y]
for a planar arm and [x, y, z] for a spatial one) and the arm's pose, and

1. samples the path densely (every :data:`SAMPLE_M` of the reach at most, plus every
   point where an arc is extreme in a coordinate or in distance from the base); the
   task point of each sample is the tip point, with the tool's pitch (on an arm with a
   wrist pitch joint) held, or turned in proportion to the distance along the path;
2. solves the model's exact inverse kinematics of every sample on the arm's current
   elbow branch, each sample's angles unwrapped next to the previous one's — exactly
   the joint angles the controller's closed loop will produce;
3. checks every sample against the reach (the model's reachable set) and every limit's
   :meth:`~armjog.control.limits.Limit.excess` at that pose. If one fails it raises
   :class:`armjog.errors.PathError` saying where (segment, fraction along it, point,
   which limit by its config key, by how much) — unless ``route="joint"``, in which
   case each failing stretch is replaced by a straight line *in joint space* from the
   last good sample before it to the first good one after it (on the same branch, so
   its tip curve is again checked against every limit). If the end itself is out of
   this branch's reach but within the other's, the joint-space route goes to the other
   branch through a straight-arm pose (the pair's link angle d = c·q = 0), where it
   stops for :data:`DWELL_S` so that the controller takes the new branch there (it
   takes ``elbow_preference`` at a singular pose, so that is the only branch it can
   switch to, and the crossing is chosen accordingly);
4. splits the path into runs between stops (sharp corners, the ends of joint-space
   stretches) and gives each run a speed profile (:class:`armjog.moves.profile.Profile`).

The result, a :class:`Plan`, knows its duration, gives the task point at any time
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
from armjog.control.limits import JointPosition, Limit, Reach
from armjog.control.settings import JogSettings, jog_settings
from armjog.core.model import ArmModel
from armjog.core.spatial import CylindricalArm
from armjog.errors import InputError, PathError
from armjog.moves.paths import Point, Segment, Still, smooth_join
from armjog.moves.profile import ACCEL_MARGIN, Dwell, Limits, Profile, TimeLaw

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

#: |sin d| (d: the pair's link angle) below which an interior sample counts as
#: singular for the branch check.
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

#: A sample passes a limit when it is at most this far past it (m or rad).
TOL = 1e-9

#: The path parameter a turn of the tool's pitch in place stands for, m per rad (its
#: speed is set by the wrist joint's rate and acceleration limits, not by this).
STILL_M_PER_RAD = 0.05

#: Sample check results besides an index into the planner's limits: reachable and
#: within every limit; out of the model's reach; a singular pose where the controller
#: would take the other branch; reachable only with the arm's plane turned half a turn,
#: reaching over the yaw axis from the other side than the move starts on.
OK, REACH, BRANCH_SWITCH, OTHER_SIDE = -1, -2, -3, -4


@dataclass(frozen=True)
class Run:
    """One rest-to-rest piece of a plan, with its speed profile.

    Attributes:
        kind: "cartesian" (along the given path), "joint" (straight in joint space) or
            "dwell" (standing still).
        profile: Its time law; the parameter is the path's arc length (m) for
            "cartesian" and the fraction 0…1 of the joint motion for "joint".
        point: Exact task point (m, and rad for a pitch) at a parameter value.
        xy: The tip point at the profile's samples, shape (n, 2) or (n, 3), m.
        joints: Joint angles (the model's q) at the samples, shape (n, joints), rad.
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
        start_pose: The model's q at the start, rad; end_pose: at the end.
        start_point: The task point at the start (the model's ``task_names``: (x, y),
            (x, y, z) or (x, y, z, pitch)); end_point: at the end.
        routed: True if some stretch goes through joint space.
        ramp_s: Time a pause needs to slow from the planned speed to a standstill
            within the limits, s: max over joints of ċ_peak / (RAMP_SHARE · a), and the
            same for the tip.
        tip_axes: The indices of the tip's coordinates in a task point.
    """

    runs: tuple[Run, ...]
    start_pose: tuple[float, ...]
    end_pose: tuple[float, ...]
    start_point: Point
    end_point: Point
    routed: bool = False
    ramp_s: float = MIN_RAMP_S
    tip_axes: tuple[int, ...] = (0, 1)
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

    @property
    def end_tip(self) -> Point:
        """The tip point at the end, m."""
        return tuple(self.end_point[i] for i in self.tip_axes)

    def run_ends_s(self) -> list[float]:
        """Times at which a run ends (the tip is at rest, exactly on a planned point), s."""
        return [t + r.duration_s for t, r in zip(self._starts, self.runs, strict=True)]

    def point_at(self, t_s: float) -> Point:
        """The task point at time ``t_s`` from the start (clamped to the ends)."""
        if not self.runs:
            return self.end_point
        k = max(0, bisect.bisect_right(self._starts, t_s) - 1)
        run = self.runs[k]
        return run.point(run.profile.param_at(t_s - self._starts[k]))

    def polyline(self) -> Array:
        """The tip path at the check samples, shape (n, 2) or (n, 3), m (for drawing)."""
        if not self.runs:
            tips = [[p[i] for i in self.tip_axes] for p in (self.start_point, self.end_point)]
            return np.asarray(tips, dtype=float)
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
    """Dense samples of a path: global arc length, points (n, dims), segment index.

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


def elbow_side(model: ArmModel, q: Sequence[float] | Array) -> str | None:
    """Which side of the shoulder-to-tip line the elbow of pose q is on: "up", "down",
    or None at a singular pose (straight or folded), where it is on neither."""
    qa = np.asarray(q, dtype=float)
    b = model.branch(qa)
    if b == 0.0:
        return None
    return "up" if b == model.preferred_branch(model.forward(qa), "up") else "down"


def _fmt(p: Sequence[float]) -> str:
    return "(" + ", ".join(f"{float(v):.4g}" for v in p) + ")"


def _is_pose_limit(lim: Limit) -> bool:
    """Whether a limit says how far a pose is past it (not the rate or acceleration
    limits, which limit motion only)."""
    return type(lim).excess is not Limit.excess


class Planner:
    """Checks and times moves for one arm.

    Args:
        config: The arm.
        speed_mps: Default cruise speed of the tip, m/s (default and upper bound: the
            config's ``workspace.max_tip_speed_mps``).
        settings: The model and limits to plan with (default: ``jog_settings(config)``,
            the controller's own); ``extra_limits`` are added to the default (a
            backend's calibrated motor ranges).
    """

    def __init__(
        self,
        config: ArmConfig,
        speed_mps: float | None = None,
        *,
        settings: JogSettings | None = None,
        extra_limits: Sequence[Limit] = (),
    ) -> None:
        self.config = config
        s = settings if settings is not None else jog_settings(config, extra_limits)
        self.settings = s
        self.model: ArmModel = s.model
        self.tip_axes = tuple(self.model.tip_axes)
        self.dims = len(self.tip_axes)
        rest = [i for i in range(len(self.model.task_names)) if i not in self.tip_axes]
        #: The task point's pitch coordinate (a wrist pitch joint), or None.
        self.pitch_axis: int | None = rest[0] if rest else None
        self.reach = float(self.model.reach)
        # The task-space limits first: no branch can help with those, so they are the
        # reason a point fails.
        pose_limits = [lim for lim in s.limits if _is_pose_limit(lim)]
        self.checks: list[Limit] = [lim for lim in pose_limits if not lim.linear] + [
            lim for lim in pose_limits if lim.linear
        ]
        #: The limits whose braking a run's speed keeps within: the pose limits, and
        #: the reach (the elbow arriving at the straight pose to change branch).
        self.braking: list[Limit] = self.checks + [
            lim for lim in s.limits if isinstance(lim, Reach)
        ]
        self.joint_range = next((lim for lim in s.limits if isinstance(lim, JointPosition)), None)
        self.joint_rate = tuple(float(v) for v in s.max_rate)
        self.joint_accel = tuple(float(v) for v in s.max_accel)
        # The same tip acceleration the jog controller allows itself.
        self.tip_accel = s.tip_accel
        self.max_speed = s.max_tip_speed
        self.preference = s.elbow_preference
        self.speed = self.check_speed(speed_mps) if speed_mps is not None else self.max_speed
        self.step_m = SAMPLE_M * self.reach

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

    # ------------------------------------------------------------------ poses
    def forward(self, q: Array) -> Array:
        """Task points of the poses q (n, joints), shape (n, task)."""
        return np.array([self.model.forward(row) for row in q])

    def tip(self, p: Sequence[float] | Array) -> Point:
        """The tip part of a task point."""
        return tuple(float(p[i]) for i in self.tip_axes)

    def task_point(self, tip: Sequence[float], pitch: float | None) -> Array:
        """The task point of a tip point and the tool's pitch (rad; ignored without one)."""
        p = np.zeros(len(self.model.task_names))
        p[list(self.tip_axes)] = tip
        if self.pitch_axis is not None:
            p[self.pitch_axis] = 0.0 if pitch is None else pitch
        return p

    def branch_of(self, q: Array) -> float:
        """The elbow branch of pose q, ±1; at a singular pose the one the controller
        takes there (``elbow_preference``)."""
        b = self.model.branch(q)
        if b == 0.0:
            return self.model.preferred_branch(self.model.forward(q), self.preference)
        return b

    def elbow_sign(self, p: Sequence[float] | Array, side: str) -> float:
        """The branch that bends the elbow to ``side`` ("up" or "down") at task point p."""
        return self.model.preferred_branch(np.asarray(p, dtype=float), side)

    def _inverse(
        self, points: Array, branch: float, near: Array
    ) -> tuple[Array, NDArray[np.bool_]]:
        """Joint angles for the task points (n, task) on ``branch``, each next to the
        previous one's (the first next to ``near``), and which points are out of reach
        (those get the angles of the nearest reachable point)."""
        model = self.model
        if isinstance(model, CylindricalArm):
            sided = self._inverse_sided(model, points, branch, near)
            if sided is not None:
                return sided, np.zeros(len(points), dtype=bool)
            return self._inverse_each(points, branch, near)
        many = getattr(model, "inverse_many", None)
        if many is not None:  # the planar model's closed form on the whole path at once
            q = many(points, branch)
            out = ~np.isfinite(q).all(axis=1)
            for bad in np.flatnonzero(out).tolist():
                proj = model.project_reach(points[bad])
                q[bad] = model.inverse(proj, branch, np.zeros(q.shape[1]))
            q = np.unwrap(q, axis=0)
            q += 2.0 * math.pi * np.round((np.asarray(near, dtype=float) - q[0]) / (2.0 * math.pi))
            return q, out
        return self._inverse_each(points, branch, near)

    def _inverse_sided(
        self, model: CylindricalArm, points: Array, branch: float, near: Array
    ) -> Array | None:
        """:meth:`_inverse_each` of a cylindrical arm's path with every sample in reach,
        on arrays: each sample from the side of the yaw axis the one before it is on
        where it reaches from there, else from the other; ψ, α and β each within π of
        the sample before (the first: of ``near``), θ from the sample's pitch. None if
        a sample is out of reach from both sides (those take the nearest point: per
        sample)."""
        front = model.inverse_many(points, branch, 1.0)
        back = model.inverse_many(points, branch, -1.0)
        ok_front = np.isfinite(front).all(axis=1)
        ok_back = np.isfinite(back).all(axis=1)
        on_axis = (points[:, 0] == 0.0) & (points[:, 1] == 0.0)  # ψ there is near's own
        if not (ok_front | ok_back).all() or on_axis.any():
            return None
        side = 1.0 if float(model.radial(near)) >= 0.0 else -1.0
        sides = np.empty(len(points))
        for k, (f, b) in enumerate(np.column_stack((ok_front, ok_back)).tolist()):
            if not (f if side > 0.0 else b):
                side = -side
            sides[k] = side
        raw = np.where((sides > 0.0)[:, None], front, back)[:, :3]
        tau = 2.0 * math.pi
        # raw_k + 2π·m_k is within π of the sample before it:
        # m_k = m_(k-1) + round((raw_(k-1) − raw_k) / 2π)
        first = np.round((np.asarray(near, dtype=float)[:3] - raw[0]) / tau)
        turns = np.cumsum(np.round((raw[:-1] - raw[1:]) / tau), axis=0) + first
        q = raw + tau * np.vstack((first, turns))
        if not model.has_wrist:
            return q
        theta = model.wrist_from_pitch(q[:, 1], q[:, 2], points[:, 3])
        return np.column_stack((q, theta))

    def _inverse_each(
        self, points: Array, branch: float, near: Array
    ) -> tuple[Array, NDArray[np.bool_]]:
        """:meth:`_inverse` sample by sample with the model's scalar inverse."""
        model = self.model
        tol = 1e-8 * self.reach
        q = np.empty((len(points), len(near)))
        out = np.zeros(len(points), dtype=bool)
        prev = np.asarray(near, dtype=float)
        for k, p in enumerate(points):
            proj = model.project_reach(p)  # p itself where it is in reach
            if float(np.max(np.abs(proj - p))) > tol:
                out[k] = True
            p = proj  # (within tol of the reach: the model's inverse takes it exactly)
            try:
                prev = model.inverse(p, branch, prev)
            except InputError:
                out[k] = True
            q[k] = prev
        return q, out

    def _check(self, q: Array, p: Array, out: NDArray[np.bool_] | None = None) -> NDArray[np.int_]:
        """The first limit each pose breaks (an index into :attr:`checks`), or
        :data:`REACH`, or :data:`OK`."""
        code = np.full(len(q), OK, dtype=int)
        if out is not None:
            code[out] = REACH
        for i, lim in enumerate(self.checks):
            bad = (code == OK) & (lim.excess_many(self.model, q, p) > TOL)
            code[bad] = i
        return code

    def _describe(self, code: int, q: Array, p: Array) -> str:
        """What check result ``code`` means at pose q (task point p), in words."""
        if code == REACH:
            return self._describe_reach(p)
        if code == OTHER_SIDE:
            return (
                "the tool point is out of reach there from this side of the base; only "
                "reaching over the base from the other side (the arm's plane turned half "
                "a turn) gets there, where the path cannot be followed"
            )
        if code == BRANCH_SWITCH:
            return (
                "the path passes through a singular pose (arm straight or folded) where "
                "the controller would switch to the preferred elbow branch; keep the path "
                "off the edge of the reach"
            )
        lim = self.checks[code]
        words = lim.describe(self.model, q)
        key = lim.breach_key(self.model, q)
        if words is None:
            excess = lim.excess(self.model, q, p)
            words = f"past {key} by {excess:.3g}"
        return f"{words} ({key})" if key not in words else words

    def _describe_reach(self, p: Array) -> str:
        model = self.model
        proj = model.project_reach(p)
        gap = math.dist(self.tip(p), self.tip(proj))
        try:
            q = model.inverse(proj, 1.0, np.zeros(len(model.joint_names)))
            stretched = math.cos(float(np.dot(model.pair_angle, q))) > 0.0
        except InputError:
            stretched = True
        pitch = (
            f" with the tool at pitch {math.degrees(float(p[self.pitch_axis])):.3g}°"
            if self.pitch_axis is not None
            else ""
        )
        if stretched:
            where = f"beyond the reach l1 + l2 = {model.reach:.4g} m"
        else:
            where = f"inside the inner reach |l1 - l2| = {model.inner_reach:.4g} m"
        return (
            f"the point is out of reach{pitch}, {gap:.4g} m {where} (the nearest reachable "
            f"point is {_fmt(self.tip(proj))} m)"
        )

    # ------------------------------------------------------------------ public
    def plan(
        self,
        segments: Sequence[Segment],
        start_pose: Sequence[float] | Array,
        *,
        speed_mps: float | None = None,
        route: Route = "cartesian",
        elbow: str | None = None,
        pitch_rad: float | None = None,
    ) -> Plan:
        """Check and time a move along ``segments`` from the pose ``start_pose``.

        The path must begin where the tip is (within 1e-6 of the reach).

        Args:
            segments: The path.
            start_pose: The arm's q now (the model's joint order), rad.
            speed_mps: Cruise speed, m/s (default: the planner's).
            route: "cartesian" refuses any path that breaks a limit; "joint" goes
                through joint space where the path cannot be followed.
            elbow: "up" or "down": the side of the shoulder-to-tip line the elbow must
                be on at the end. If the arm is on the other side, the move goes there
                in joint space through a straight-arm pose (needs ``route="joint"``);
                None keeps the present branch where it can, else takes the other.
            pitch_rad: The tool's pitch at the end (arms with a wrist pitch joint): it
                turns the shorter way round, in proportion to the distance along the
                path. None: held.

        Raises:
            PathError: the path breaks a limit (``where`` says where), its start is not
                the tip, or the speed is out of range.
        """
        if route not in ROUTES:
            raise PathError(f"route must be 'cartesian' or 'joint', got {route!r}")
        if elbow not in (None, "up", "down"):
            raise PathError(f"elbow must be 'up' or 'down', got {elbow!r}", where="elbow")
        speed = self.speed if speed_mps is None else self.check_speed(speed_mps)
        q0 = self._pose(start_pose)
        p0 = self._check_start(q0)
        tip0 = self.tip(p0)
        pitch0 = float(p0[self.pitch_axis]) if self.pitch_axis is not None else None
        pitch1 = self._pitch_goal(pitch_rad, pitch0)
        segs = [s for s in segments if s.length_m > 1e-12]
        for seg in segs:
            if seg.dims != self.dims:
                raise PathError(
                    f"the path's points have {seg.dims} coordinates but this arm's tip has "
                    f"{self.dims} ({', '.join(self.model.task_names[i] for i in self.tip_axes)})",
                    where="path",
                )
        if not segs and pitch0 is not None and pitch1 is not None and pitch1 != pitch0:
            # A turn of the tool in place.
            segs = [Still(tip0, STILL_M_PER_RAD * abs(pitch1 - pitch0))]
        if not segs and elbow is not None:  # the elbow to change where the tip is
            wanted = self.elbow_sign(p0, elbow)
            if wanted != self.branch_of(q0):
                return self._change_elbow(p0, q0, p0, wanted, elbow, speed, route)
        if not segs:
            return self._plan((), q0, q0, p0, p0)
        gap = math.dist(segs[0].start, tip0)
        if gap > 1e-6 * self.reach:
            raise PathError(
                f"the path starts at {_fmt(segs[0].start)} m but the tip is at "
                f"{_fmt(tip0)} m ({gap:.3g} m away); start the path at the tip",
                where="start",
            )
        total_m = sum(seg.length_m for seg in segs)
        if total_m > MAX_PATH_REACHES * self.reach:
            # Checked before sampling: a path this long (a typo'd target, an arc through
            # nearly collinear points) would need more samples than memory holds.
            raise PathError(
                f"the path is {total_m:.4g} m long, more than {MAX_PATH_REACHES} times this "
                f"arm's reach ({self.reach:.4g} m); check the target or the arc's points",
                where="whole path",
            )

        def pitch_at(s: float) -> float | None:
            if pitch0 is None or pitch1 is None:
                return pitch0
            return pitch0 + (pitch1 - pitch0) * min(1.0, max(0.0, s / total_m))

        p_end = self.task_point(segs[-1].end, pitch_at(total_m))
        sign = self.branch_of(q0)
        if elbow is not None:
            wanted = self.elbow_sign(p_end, elbow)
            if wanted != sign:
                if len(segs) != 1:
                    raise PathError(
                        f"the elbow is to be {elbow} at {_fmt(segs[-1].end)} m but is on "
                        "the other side now; only a move_to can change it",
                        where="elbow",
                    )
                return self._change_elbow(p_end, q0, p0, wanted, elbow, speed, route)
        s, xy, seg_index = _grid(segs, self.step_m)
        xy[0] = tip0  # exactly the present tip
        task = np.zeros((len(s), len(self.model.task_names)))
        task[:, list(self.tip_axes)] = xy
        if self.pitch_axis is not None:
            assert pitch0 is not None
            task[:, self.pitch_axis] = (
                pitch0 if pitch1 is None else pitch0 + (pitch1 - pitch0) * s / total_m
            )
        q, out = self._inverse(task, sign, q0)
        code = self._check(q, task, out)
        self._mark_branch_switches(code, q, task, sign)
        self._mark_side_switches(code, q, q0)
        bad = code != OK
        bad[0] = False  # the present pose (checked above)
        if bad.any() and route == "cartesian":
            k = int(np.argmax(bad))
            raise self._path_error(segs, s, seg_index, task, q, code, k, route)

        last = len(s) - 1
        tail: list[Run] = []
        end_pose = q[-1]
        if bad[-1] and code[-1] == REACH:  # no branch reaches it
            raise self._path_error(segs, s, seg_index, task, q, code, len(s) - 1, route)
        if bad[-1] and elbow is not None:  # the other branch is not wanted
            err = self._path_error(segs, s, seg_index, task, q, code, len(s) - 1, route)
            raise PathError(f"{err}, with the elbow {elbow}", err.where)
        if bad[-1]:  # the end is out of this branch's reach: try the other branch
            last = int(np.flatnonzero(~bad)[-1])
            try:
                tail, end_pose = self._branch_change(q[last], p_end, -sign, speed)
            except PathError as exc:
                err = self._path_error(segs, s, seg_index, task, q, code, len(s) - 1, route)
                raise PathError(f"{err}; on the other elbow branch: {exc}", err.where) from None
            tail = [
                Run(r.kind, r.profile, r.point, r.xy, r.joints, int(seg_index[last])) for r in tail
            ]

        runs: list[Run] = []
        for kind, i0, i1 in self._pieces(s, bad, segs, seg_index, last):
            if kind == "cartesian":
                runs.append(
                    self._cartesian_run(segs, s, seg_index, task, q, i0, i1, speed, pitch_at)
                )
            else:
                try:
                    runs.append(self._joint_run(q[i0], q[i1], speed))
                except PathError as exc:
                    k = int(np.argmax(bad[i0:]) + i0)
                    err = self._path_error(segs, s, seg_index, task, q, code, k, route)
                    raise PathError(f"{err}; {exc}", err.where) from None
        runs += tail
        return self._plan(tuple(runs), q0, end_pose, p0, p_end)

    def _plan(self, runs: tuple[Run, ...], q0: Array, q1: Array, p0: Array, p1: Array) -> Plan:
        return Plan(
            runs,
            tuple(float(v) for v in q0),
            tuple(float(v) for v in q1),
            tuple(float(v) for v in p0),
            tuple(float(v) for v in p1),
            routed=any(r.kind != "cartesian" for r in runs),
            ramp_s=self._ramp_s(runs),
            tip_axes=self.tip_axes,
        )

    def plan_joint(
        self,
        start_pose: Sequence[float] | Array,
        end_pose: Sequence[float] | Array,
        *,
        speed_mps: float | None = None,
    ) -> Plan:
        """A move straight through joint space from ``start_pose`` to ``end_pose``
        (rad, the model's q, on one elbow branch), its tip curve checked against every
        limit."""
        speed = self.speed if speed_mps is None else self.check_speed(speed_mps)
        q0 = self._pose(start_pose)
        q1 = self._pose(end_pose)
        p0 = self._check_start(q0)
        if float(np.max(np.abs(q1 - q0))) <= 1e-12:
            return self._plan((), q0, q0, p0, p0)
        run = self._joint_run(q0, q1, speed)
        return self._plan((run,), q0, q1, p0, self.model.forward(q1))

    # ------------------------------------------------------------------ checking
    def _pose(self, pose: Sequence[float] | Array) -> Array:
        q = np.asarray(pose, dtype=float).reshape(-1)
        names = self.model.joint_names
        if len(q) != len(names) or not np.isfinite(q).all():
            raise PathError(
                f"the pose must be {len(names)} finite joint angles in rad ({', '.join(names)}), "
                f"got {list(np.asarray(pose).reshape(-1))}",
                where="start",
            )
        return q

    def _pitch_goal(self, pitch_rad: float | None, pitch0: float | None) -> float | None:
        if pitch_rad is None:
            return pitch0
        if pitch0 is None:
            raise PathError(
                "pitch_deg: this arm has no wrist pitch joint (its tool is kept level or it "
                "is planar): leave the pitch out",
                where="pitch",
            )
        if not math.isfinite(pitch_rad):
            raise PathError(f"pitch must be a finite angle, got {pitch_rad!r}", where="pitch")
        # The same direction of the tool the shorter way round from where it is.
        return pitch0 + math.remainder(float(pitch_rad) - pitch0, 2.0 * math.pi)

    def _check_start(self, q0: Array) -> Array:
        p0 = self.model.forward(q0)
        code = int(self._check(q0[None, :], p0[None, :])[0])
        if code != OK:
            raise PathError(
                "the arm's present pose already breaks a limit: " + self._describe(code, q0, p0),
                where="start",
            )
        return p0

    def _mark_branch_switches(
        self, code: NDArray[np.int_], q: Array, task: Array, sign: float
    ) -> None:
        """Interior samples at a singular pose where the controller's preferred branch
        is not the one planned on: it would switch branches there."""
        singular = np.abs(np.sin(q @ self.model.pair_angle)) < SINGULAR_SIN
        singular[0] = singular[-1] = False
        for k in np.flatnonzero(singular & (code == OK)):
            if self.model.preferred_branch(task[k], self.preference) != sign:
                code[k] = BRANCH_SWITCH

    def _mark_side_switches(self, code: NDArray[np.int_], q: Array, q0: Array) -> None:
        """Samples the model's inverse reached from the other side of the yaw axis than
        the start pose is on (a cylindrical arm: where the point is out of reach from
        the front, the arm's plane turned half a turn reaches it over the top). The
        joints jump there, so no Cartesian path passes it."""
        radial = getattr(self.model, "radial", None)
        if radial is None:
            return
        side0 = 1.0 if float(radial(q0)) >= 0.0 else -1.0
        u = np.asarray(radial(q), dtype=float)  # every sample's at once
        code[(code == OK) & (side0 * u < 0.0)] = OTHER_SIDE

    def _path_error(
        self,
        segs: Sequence[Segment],
        s: Array,
        seg_index: NDArray[np.int_],
        task: Array,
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
        what = self._describe(int(code[k]), q[k], task[k])
        where = (
            f"segment {i + 1} of {len(segs)} ({seg.kind}), {100 * frac:.1f}% along it "
            f"(s = {local:.4g} of {seg.length_m:.4g} m), point {_fmt(self.tip(task[k]))} m"
        )
        if code[k] == REACH and k == len(s) - 1:
            hint = "no route gets there: give a point within reach"
        elif route == "cartesian":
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
            if spans and s[k] - s[spans[-1][1] - 1] <= MERGE_GAP * self.reach:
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
        task: Array,
        q: Array,
        i0: int,
        i1: int,
        speed: float,
        pitch_at: Callable[[float], float | None],
    ) -> Run:
        """Along the path from sample i0 to i1 (no sharp corner in between); the
        profile's parameter is the path's global arc length, m."""
        keep = np.concatenate([[True], np.diff(s[i0 : i1 + 1]) > 1e-15])
        ss = s[i0 : i1 + 1][keep]
        pts = task[i0 : i1 + 1][keep]
        qq = q[i0 : i1 + 1][keep]
        if len(ss) < 3:  # a sliver between a corner and a joint-space stretch
            ss, pts, qq = _refine(ss, pts, qq)
        tips = pts[:, list(self.tip_axes)]
        profile = Profile(ss, tips, qq, self._limits(speed), self._approach_caps(ss, qq, pts))
        offsets = np.concatenate([[0.0], np.cumsum([g.length_m for g in segs])]).tolist()
        final = len(segs) - 1
        pitch_axis = self.pitch_axis

        def point(param: float) -> Point:
            j = min(final, max(0, bisect.bisect_right(offsets, param) - 1))
            tip = segs[j].point(param - offsets[j])
            if pitch_axis is None:
                return tip
            pitch = pitch_at(param)
            assert pitch is not None
            return (*tip[:pitch_axis], pitch, *tip[pitch_axis:])

        return Run("cartesian", profile, point, tips, qq, int(seg_index[i0]))

    def _joint_run(self, q0: Array, q1: Array, speed: float, segment: int = 0) -> Run:
        """Straight through joint space from q0 to q1 (rad); parameter λ ∈ [0, 1].

        Raises:
            PathError: its tip curve breaks a limit, or it would pass through a singular
                pose (the controller could take the other branch there).
        """
        lam = np.linspace(0.0, 1.0, JOINT_SAMPLES + 1)
        qa = np.asarray(q0, dtype=float)
        dq = np.asarray(q1, dtype=float) - qa
        q = qa + lam[:, None] * dq
        task = self.forward(q)
        code = self._check(q, task)
        sd = np.sin(q @ self.model.pair_angle)
        inner = np.abs(sd) >= SINGULAR_SIN
        flips = np.flatnonzero(inner & (np.sign(sd) != np.sign(sd[len(sd) // 2])))
        failed = code != OK
        if failed.any() or len(flips):
            k = int(np.argmax(failed)) if failed.any() else int(flips[0])
            what = (
                self._describe(int(code[k]), q[k], task[k])
                if failed.any()
                else "the elbow would pass through a singular pose (straight or folded)"
            )
            at = _fmt(self.tip(task[k]))
            raise PathError(
                f"the joint-space route breaks a limit {100 * lam[k]:.1f}% along it, at "
                f"{at} m: {what}",
                where=f"joint-space route, point {at} m",
            )
        tips = task[:, list(self.tip_axes)]
        profile = Profile(lam, tips, q, self._limits(speed), self._approach_caps(lam, q, task))
        model = self.model

        def point(param: float) -> Point:
            lam_ = min(1.0, max(0.0, param))
            return tuple(model.forward(qa + lam_ * dq).tolist())

        return Run("joint", profile, point, tips, q, segment)

    def _change_elbow(
        self,
        end: Array,
        q0: Array,
        p0: Array,
        sign: float,
        elbow: str,
        speed: float,
        route: Route,
    ) -> Plan:
        """A move to the task point ``end`` that must arrive on the other elbow branch:
        through joint space, by way of a straight-arm pose."""
        at = _fmt(self.tip(end))
        if route != "joint":
            raise PathError(
                f"the elbow is to be {elbow} at {at} m but is on "
                'the other side now; changing it needs route = "joint" (the default of '
                "move_to): it swings through a straight-arm pose instead of following a line",
                where="elbow",
            )
        try:
            runs, end_pose = self._branch_change(q0, end, sign, speed)
        except PathError as exc:
            raise PathError(
                f"cannot bring the elbow {elbow} at {at} m: {exc}", where="elbow"
            ) from None
        return self._plan(tuple(runs), q0, end_pose, p0, end)

    def _into_range(self, q: Array) -> Array:
        """q with each angle shifted by whole turns into its joint's range where a shift
        fits (else as it is)."""
        lim = self.joint_range
        if lim is None:
            return q
        return np.array(
            [
                _into(float(v), float(lo), float(hi))
                for v, lo, hi in zip(q, lim.lo, lim.hi, strict=True)
            ]
        )

    def _branch_change(
        self, q0: Array, target: Array, sign: float, speed: float
    ) -> tuple[list[Run], Array]:
        """Joint-space runs from q0 to the task point ``target`` on branch ``sign``
        through a straight-arm pose, with a dwell there. Returns the runs and the final
        pose.

        The pair's link angle d = c·q is linear in q, so the straight line from q0 to
        q1 crosses d* = 2πk at λ = (d0 − d*) / (d0 − d1). The crossing pose must be one
        where the controller prefers ``sign`` and within every limit, so the straight
        poses tried are the crossing moved along the directions that keep d (the null
        space of c), in 1° steps, nearest first.
        """
        model = self.model
        q0 = np.asarray(q0, dtype=float)
        target = np.asarray(target, dtype=float)
        if float(np.max(np.abs(model.project_reach(target) - target))) > 1e-8 * self.reach:
            raise PathError(self._describe_reach(target))
        try:
            q1 = model.inverse(target, sign, q0)
        except InputError as exc:
            raise PathError(str(exc)) from None
        q1 = self._into_range(q1)
        p1 = model.forward(q1)
        code = int(self._check(q1[None, :], p1[None, :])[0])
        if code != OK:
            raise PathError(self._describe(code, q1, p1))
        c = np.asarray(model.pair_angle, dtype=float)
        d0, d1 = float(c @ q0), float(c @ q1)
        k = math.floor(max(d0, d1) / (2 * math.pi))
        d_star = 2 * math.pi * k
        if not min(d0, d1) <= d_star <= max(d0, d1):
            raise PathError("the way there does not pass the straight-arm pose")
        lam = (d0 - d_star) / (d0 - d1) if d0 != d1 else 0.0
        cross = q0 + lam * (q1 - q0)
        cross = cross + (d_star - float(c @ cross)) * c / float(c @ c)
        problem = "no straight-arm pose where the controller would take that branch"
        for q_star in self._straight_candidates(cross, c):
            p_star = model.forward(q_star)
            if model.preferred_branch(p_star, self.preference) != sign:
                continue
            pose_code = int(self._check(q_star[None, :], p_star[None, :])[0])
            if pose_code != OK:
                problem = self._describe(pose_code, q_star, p_star)
                continue
            try:
                first = self._joint_run(q0, q_star, speed)
                second = self._joint_run(q_star, q1, speed)
            except PathError as exc:
                problem = str(exc)
                continue
            p_rest = tuple(p_star.tolist())
            dwell = Run(
                "dwell",
                Dwell(DWELL_S),
                lambda _p, p=p_rest: p,  # type: ignore[misc]
                np.array([self.tip(p_star)]),
                np.array([q_star]),
                0,
            )
            return [first, dwell, second], q1
        raise PathError(problem)

    def _straight_candidates(self, cross: Array, c: Array) -> list[Array]:
        """Straight-arm poses near ``cross``: moved along each direction of the null
        space of c (scaled to at most 1 rad per rad on any joint) by whole degrees within
        the joint ranges, nearest first (at most 40 per direction)."""
        _, _, vt = np.linalg.svd(c[None, :])
        basis = vt[1:]
        lim = self.joint_range
        out: list[tuple[float, Array]] = []
        for w in basis:
            w = w / float(np.max(np.abs(w)))
            lo_d, hi_d = -2 * math.pi, 2 * math.pi
            if lim is not None:
                for v, lo, hi, wi in zip(cross, lim.lo, lim.hi, w, strict=True):
                    if abs(wi) > 1e-12:
                        a, b = (float(lo) - v) / wi, (float(hi) - v) / wi
                        lo_d, hi_d = max(lo_d, min(a, b)), min(hi_d, max(a, b))
            steps = np.arange(math.ceil(math.degrees(lo_d)), math.floor(math.degrees(hi_d)) + 1)
            near = sorted(steps.tolist(), key=abs)[:40]
            out += [(abs(deg), cross + math.radians(deg) * w) for deg in near]
        out.sort(key=lambda item: item[0])
        return [q for _, q in out]

    def _approach_caps(self, s: Array, q: Array, task: Array) -> Array:
        """The largest ṡ at each sample of a run at which no position limit, nor the
        reach, brakes it (:attr:`braking`): the speed toward each within its braking
        speed at :data:`ACCEL_MARGIN` of the deceleration the controller brakes at (so
        the controller follows the plan)."""
        dq = np.gradient(q, s, axis=0, edge_order=2)
        dp = np.gradient(task, s, axis=0, edge_order=2)
        dt = self.config.dt
        cap = np.full(len(s), np.inf)
        for lim in self.braking:
            caps = lim.approach_caps(self.model, q, task, dq, dp, dt, ACCEL_MARGIN)
            cap = np.minimum(cap, caps)
        return cap

    def _ramp_s(self, runs: Sequence[Run]) -> float:
        ramp = MIN_RAMP_S
        for run in runs:
            for w, a in zip(run.profile.peak_joint_rate(), self.joint_accel, strict=False):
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
