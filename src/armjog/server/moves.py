"""The server's side of planned moves: previews, go-to, programs, and the move in progress.

The planning itself is :mod:`armjog.moves.service`'s; this module adds what a server
shared by several clients needs around it:

- **bounds before planning**: a target far outside the workspace, a program of more
  than :data:`MAX_PROGRAM_STEPS` steps or one whose path is longer than
  :data:`MAX_PATH_REACHES` reaches is refused before anything is sampled (the planner
  samples a path every 0.2% of the reach, so its cost grows with the path's length);
- **program text only in the worker process** (:mod:`armjog.server.worker`:
  :func:`check_program` checks its shape, parses, bounds and plans it there, within a
  time and a memory limit); the server plans a program it starts again in a thread,
  once the worker has planned it within those limits, and plans go-to moves in a thread;
- **one plan at a time**, so the event loop never blocks, with at most
  :data:`MAX_WAITING_PLANS` requests waiting (more get :class:`MoveRequestError` "busy");
- **stop wins**: a stop or jog that arrives while a move is being planned cancels it
  (:meth:`Moves.note_command` is called for every command the server gives the loop;
  a plan started before the latest one is stopped as soon as it has started);
- **the move in progress**: what it is, its path, and its state (``running``,
  ``pausing``, ``paused``, ``stopping``, then one of ``finished``, ``stopped`` — by
  ``program_stop`` — or ``cancelled`` — by a jog, a stop, a fault or a hand-over).

Pause, resume and stop call the trajectory's own thread-safe controls.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import logging
import math
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np

from armjog.config import ArmConfig
from armjog.control.loop import JogLoop
from armjog.errors import ArmjogError, InputError, PathError
from armjog.moves.paths import Arc, Line, Point, Segment, waypoint_path
from armjog.moves.planner import Planner, elbow_side
from armjog.moves.program import Program, ProgramError, parse_program, plan_program, shape_problems
from armjog.moves.service import (
    go_to,
    keyframes_to_program,
    polyline,
    pose_vector,
    preview_program,
    preview_target,
)
from armjog.moves.trajectory import Timeline
from armjog.server import schema
from armjog.server.refusal import refusal
from armjog.server.region import region_bounds
from armjog.server.worker import Worker, WorkerError

T = TypeVar("T")

log = logging.getLogger(__name__)

#: Most steps in a program.
MAX_PROGRAM_STEPS = 1000

#: Longest program path, in reaches (ℓ1 + ℓ2) of the arm: 105 m on the desk arm.
MAX_PATH_REACHES = 300.0

#: Targets and program points may lie this far (a fraction of the reach) outside the
#: workspace's bounding box before they are refused unplanned; nearer ones are left to
#: the planner, which says which limit they break.
BOUNDS_MARGIN = 0.1

#: Requests that may wait for the planner; more are refused as busy.
MAX_WAITING_PLANS = 4

#: How long a go-to or a program start waits for the arm to come to rest, s.
REST_WAIT_S = 2.0

#: Drawn points of a move's path.
MAX_PATH_POINTS = 800

#: Move states after which nothing changes.
FINAL_STATES = ("finished", "stopped", "cancelled")


class MoveRequestError(ArmjogError):
    """A move request that cannot be carried out: an HTTP status, a short code, a
    message for people and, for programs, the problems with their lines."""

    def __init__(
        self,
        status: int,
        code: str,
        message: str,
        problems: list[dict[str, Any]] | None = None,
        refused: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(message)
        self.status = status
        self.code = code
        self.message = message
        self.problems = problems
        self.refused = refused

    def body(self) -> dict[str, Any]:
        out: dict[str, Any] = {"ok": False, "code": self.code, "error": self.message}
        if self.problems is not None:
            out["problems"] = self.problems
        if self.refused is not None:
            out["refusal"] = self.refused
        return out


# ---------------------------------------------------------------------- bounds
def outer_bounds(config: ArmConfig) -> tuple[float, ...]:
    """(x_min, x_max, y_min, y_max[, z_min, z_max]), m: the workspace's bounding box,
    widened by :data:`BOUNDS_MARGIN` of the reach."""
    bounds = region_bounds(config)
    pad = BOUNDS_MARGIN * (config.l1 + config.l2)
    return tuple(v + (pad if k % 2 else -pad) for k, v in enumerate(bounds))


def outside(config: ArmConfig, point: Point) -> str | None:
    """Why ``point`` (m) is too far outside the workspace to plan a move to, or None
    (a point of the wrong form is for the planner to refuse)."""
    outer = outer_bounds(config)
    if len(point) * 2 != len(outer):
        return None
    if all(outer[2 * k] <= v <= outer[2 * k + 1] for k, v in enumerate(point)):
        return None
    inner = region_bounds(config)  # the workspace itself, as the page draws it
    at = ", ".join(f"{v:.4g}" for v in point)
    sides = ", ".join(
        f"{name} {inner[2 * k]:.3g} to {inner[2 * k + 1]:.3g} m"
        for k, name in enumerate("xyz"[: len(point)])
    )
    return f"({at}) m is outside the arm's workspace, which lies within {sides}"


def _points_of(step_kind: str, value: Any) -> list[Point]:
    if step_kind in ("move_to", "line_to"):
        return [value]
    if step_kind == "waypoints":
        return list(value)
    if step_kind == "arc":
        return [value[k] for k in ("via", "to", "center") if k in value]
    return []


def _segments(kind: str, value: Any, here: Point) -> list[Segment]:
    """A step's path from ``here`` with sharp corners (at least as long as the planned
    one, whose corners are rounded)."""
    if kind in ("move_to", "line_to"):
        return [Line(here, value)]
    if kind == "waypoints":
        return list(waypoint_path([here, *value]))
    if "via" in value:
        return [Arc.through(here, value["via"], value["to"])]
    axis = value.get("axis")
    if "sweep_deg" in value:
        sweep = math.radians(value["sweep_deg"])
        return [Arc.about(here, value["center"], sweep_rad=sweep, axis=axis)]
    direction = value.get("direction", "ccw")
    return [Arc.about(here, value["center"], value["to"], direction=direction, axis=axis)]


def program_bound_problems(
    config: ArmConfig, program: Program, start: Point
) -> list[dict[str, Any]]:
    """What makes ``program`` too costly to plan: too many steps, a point far outside
    the workspace, or a path longer than :data:`MAX_PATH_REACHES` reaches. Each problem
    is ``{"line", "key", "message"}``, as in a preview."""
    steps = program.steps
    if len(steps) > MAX_PROGRAM_STEPS:
        extra = steps[MAX_PROGRAM_STEPS]
        return [
            {
                "line": extra.line,
                "key": f"step {extra.index}",
                "message": f"a program may have at most {MAX_PROGRAM_STEPS} steps here; "
                f"it has {len(steps)}",
            }
        ]
    problems = []
    for step in steps:
        for point in _points_of(step.kind, step.value):
            why = outside(config, point)
            if why is not None:
                problems.append(
                    {
                        "line": step.line_of(step.kind),
                        "key": f"step {step.index}: {step.kind}",
                        "message": why,
                    }
                )
                break
    if problems:
        return problems
    limit = MAX_PATH_REACHES * (config.l1 + config.l2)
    total, here = 0.0, start
    for step in steps:
        if step.kind not in ("move_to", "line_to", "waypoints", "arc"):
            continue
        try:
            segments = _segments(step.kind, step.value, here)
        except (InputError, PathError):
            break  # the planner says what is wrong with it, with its line
        if not segments:
            continue
        total += sum(s.length_m for s in segments)
        here = segments[-1].end
        if total > limit:
            return [
                {
                    "line": step.line_of(step.kind),
                    "key": f"step {step.index}: {step.kind}",
                    "message": f"the program's path is longer than {limit:.4g} m "
                    f"({MAX_PATH_REACHES:g} times the arm's reach) by here; split it into "
                    "shorter programs",
                }
            ]
    return []


def _problem_dicts(problems: Any) -> list[dict[str, Any]]:
    return [{"line": p.line, "key": p.key, "message": p.message} for p in problems]


def check_program(
    config: ArmConfig,
    text: str,
    source: str,
    start: Point,
    pose: dict[str, float],
    preview: bool,
) -> dict[str, Any]:
    """Everything the server does with a program's text; run in the worker process.

    In order: the text's size, its shape (:func:`~armjog.moves.program.shape_problems`:
    nesting, dotted keys, long numbers), its problems (:func:`parse_program`), its
    bounds (:func:`program_bound_problems`), then the plan from ``pose``. With
    ``preview`` the answer is :func:`~armjog.moves.service.preview_program`'s; without,
    the parsed :class:`Program` (the server plans it again where it runs, once it is
    known to plan within the worker's limits).

    Returns:
        ``{"refused": (status, code, message, problems)}``, ``{"preview": {...}}`` or
        ``{"program": Program}``.
    """
    size = len(text.encode("utf-8", "surrogatepass"))
    if size > schema.MAX_PROGRAM_BYTES:
        message = f"the program is {size} bytes; the limit is {schema.MAX_PROGRAM_BYTES} bytes"
        return {
            "refused": (413, "too_large", message, [{"line": 0, "key": "", "message": message}])
        }
    shape = shape_problems(text)
    if shape:
        return {"refused": (422, "unreadable", shape[0].format(source), _problem_dicts(shape))}
    try:
        program = parse_program(text, source)
    except ProgramError as exc:
        if preview:
            return {
                "preview": {
                    "ok": False,
                    "error": str(exc),
                    "problems": _problem_dicts(exc.problems),
                }
            }
        return {"refused": (422, "invalid_program", str(exc), _problem_dicts(exc.problems))}
    problems = program_bound_problems(config, program, start)
    if problems:
        first = problems[0]
        message = f"{source}:{first['line']}: {first['key']}: {first['message']}"
        if preview:
            return {"preview": {"ok": False, "error": message, "problems": problems}}
        return {"refused": (422, "too_costly", message, problems)}
    if preview:
        return {"preview": preview_program(config, text, pose, source=source)}
    try:
        plan_program(program, config, pose)
    except ProgramError as exc:
        return {"refused": (422, "invalid_program", str(exc), _problem_dicts(exc.problems))}
    return {"program": program}


def warm_up() -> None:
    """The worker's first call: import and run once what :func:`check_program` needs."""
    from armjog.config import default_config

    config = default_config()
    check_program(
        config, "[[step]]\nwait_s = 0.1\n", "warm-up", (0.0, 0.0), dict(config.start), True
    )


def timeline_path(timeline: Timeline) -> list[list[float]]:
    """The planned tip path of a timeline's moves, m, for drawing."""
    plans = [item.plan for item in timeline.items if item.plan is not None]
    if not plans:
        return []
    return polyline(np.concatenate([p.polyline() for p in plans]), MAX_PATH_POINTS)


def _rest_pose(loop: JogLoop) -> dict[str, float]:
    """The pose a move starts from: the loop's targets with the model's joints as the
    controller has them; PathError if the arm is not connected or not at rest."""
    if loop.controller is None:
        raise PathError("the arm is not connected yet", "start")
    if not loop.at_rest():
        raise PathError("the arm is moving; stop it first (a move starts from rest)", "start")
    return _with_model_joints(loop, dict(loop.targets))


def _with_model_joints(loop: JogLoop, pose: dict[str, float]) -> dict[str, float]:
    ctl = loop.controller
    if ctl is not None:
        pose.update(zip(ctl.model.joint_names, ctl.q.tolist(), strict=True))
    return pose


def _z_pitch(request: Any) -> tuple[float | None, float | None]:
    """A target request's z (m) and pitch_deg, where it has them (a spatial arm's)."""
    z = getattr(request, "z", None)
    pitch = getattr(request, "pitch_deg", None)
    return (None if z is None else float(z)), (None if pitch is None else float(pitch))


# ---------------------------------------------------------------------- the move
@dataclass(eq=False)
class ActiveMove:
    """A move started by a client."""

    id: int
    kind: str  # "go_to" or "program"
    name: str
    owner: Any  # the session's Client
    timeline: Timeline
    path: list[list[float]]
    steps: int
    target: list[float] | None = None
    stopping: bool = False
    reason: str | None = None
    final: dict[str, Any] | None = field(default=None, repr=False)


class Moves:
    """Previews, go-to and programs on one jog loop, and the move in progress.

    Args:
        loop: The jog loop; the only calls made on it are ``follow`` (through the
            service functions), ``stop``, ``at_rest``, ``moving_on_path``, ``targets``,
            ``set_joint`` (a program's gripper steps) and ``controller`` (the rest pose).
        worker: The worker process that parses and checks program text (one is made
            if None).
    """

    def __init__(self, loop: JogLoop, worker: Worker | None = None) -> None:
        self.loop = loop
        self.worker = worker or Worker(warm_up=warm_up)
        self.config = loop.config
        self.active: ActiveMove | None = None
        self._ids = itertools.count(1)
        self._planning = asyncio.Lock()
        self._waiting = 0
        #: Bumped for every command the server gives the loop (jog, stop, reject...).
        self._generation = 0
        self._last_reason = ""
        self._planner_cache: Planner | None = None

    # ------------------------------------------------------------------ commands
    def note_command(self, reason: str) -> None:
        """A jog, stop or other command went to the loop: it cancels a move being
        planned, and is the reason if it ends the move in progress."""
        self._generation += 1
        self._last_reason = reason
        move = self.active
        if move is not None and move.final is None and move.reason is None:
            move.reason = reason

    def busy(self) -> ActiveMove | None:
        """The move in progress, if it has not ended."""
        move = self.active
        if move is None or self._state(move) in FINAL_STATES:
            return None
        return move

    def control(self, action: str) -> bool:
        """``pause``, ``resume`` or ``stop`` the move in progress; False if none."""
        move = self.busy()
        if move is None:
            return False
        if action == "pause":
            move.timeline.pause()
        elif action == "resume":
            move.timeline.resume()
        elif action == "stop":
            move.stopping = True
            move.timeline.stop()
        else:  # pragma: no cover - the schema allows only these
            raise ValueError(f"unknown move control {action!r}")
        return True

    # ------------------------------------------------------------------ state
    def _state(self, move: ActiveMove) -> str:
        on_path = self.loop.moving_on_path  # first: the loop ends a path after finishing it
        status = move.timeline.status()
        if move.timeline.finished:
            return "stopped" if status["ended"] == "stopped" else "finished"
        if not on_path:
            return "cancelled"
        if move.stopping:
            return "stopping"
        if status["paused"]:
            return "paused" if status["speed_factor"] == 0.0 else "pausing"
        return "running"

    def describe(self, move: ActiveMove | None = None) -> dict[str, Any] | None:
        """The move in progress (or the last one) for the state messages."""
        move = move or self.active
        if move is None:
            return None
        if move.final is not None:
            return move.final
        state = self._state(move)
        status = move.timeline.status()
        reason = None
        if state == "cancelled":
            reason = move.reason or ("a backend fault" if self.loop.fault else "a new command")
        elif state == "stopped":
            reason = "stopped on its path"
        out = {
            "id": move.id,
            "kind": move.kind,
            "name": move.name,
            "owner": move.owner.id,
            "state": state,
            "reason": reason,
            "step": status["step"],
            "steps": move.steps,
            "label": status["label"],
            "progress": status["progress"],
            "elapsed_s": status["elapsed_s"],
            "duration_s": status["duration_s"],
            "target": move.target,
        }
        if state in FINAL_STATES:
            move.final = out
        return out

    def with_path(self) -> dict[str, Any] | None:
        """:meth:`describe` and the move's path (for ``GET /api/state``)."""
        out = self.describe()
        return None if out is None or self.active is None else {**out, "path": self.active.path}

    # ------------------------------------------------------------------ planning
    @contextlib.asynccontextmanager
    async def _planner(self) -> AsyncIterator[None]:
        if self._waiting >= MAX_WAITING_PLANS:
            raise MoveRequestError(429, "busy", "the planner is busy; try again in a moment")
        self._waiting += 1
        try:
            async with self._planning:
                yield
        finally:
            self._waiting -= 1

    async def _in_thread(self, work: Callable[[], T]) -> T:
        async with self._planner():
            return await asyncio.to_thread(work)

    def _pose(self) -> dict[str, float]:
        return dict(self.loop.targets)

    def _tip_of(self, pose: dict[str, float]) -> Point:
        planner = self._planner_()
        return planner.tip(planner.model.forward(pose_vector(planner, pose)))

    def _planner_(self) -> Planner:
        if self._planner_cache is None:
            self._planner_cache = Planner(self.config)
        return self._planner_cache

    def _tip(self) -> Point:
        return self._tip_of(self._pose())

    def _refusal(
        self, point: Point, error: str, pitch_deg: float | None = None, pose: Any = None
    ) -> dict[str, Any]:
        """Why the tip cannot go to ``point`` (:func:`refusal`), a wrist arm's tool at
        ``pitch_deg`` or else at the pitch of ``pose`` (default: the arm's now), which a
        move holds."""
        planner = self._planner_()
        pitch = None if pitch_deg is None else math.radians(pitch_deg)
        if pitch is None and planner.pitch_axis is not None:
            task = planner.model.forward(pose_vector(planner, pose or self._pose()))
            pitch = float(task[planner.pitch_axis])
        return refusal(self.config, point, error, pitch)

    async def preview_target(self, request: schema.TargetRequest) -> dict[str, Any]:
        """The move to the target from where the arm is: ``preview_target``'s answer,
        with ``start`` (the tip now, m)."""
        start = [round(v, 4) for v in self._tip()]
        x, y = request.x, request.y
        z, pitch = _z_pitch(request)
        point = (x, y) if z is None else (x, y, z)
        why = outside(self.config, point)
        if why is not None:
            refused = self._refusal(point, why, pitch)
            out = {"ok": False, "error": why, "where": "target", "refusal": refused}
            return {**out, "start": start}
        pose = self._pose()
        out = await self._in_thread(
            lambda: preview_target(
                self.config, pose, x, y, z, speed_mps=request.speed_mps, pitch_deg=pitch
            )
        )
        if not out["ok"]:
            out["refusal"] = self._refusal(point, str(out["error"]), pitch)
        return {**out, "start": start}

    # ------------------------------------------------------------------ home
    def _home_plan(self, pose: dict[str, float], speed_mps: float | None) -> Any:
        """The move from ``pose`` to the arm file's start pose: the straight line to its
        tip, ending with the start's elbow (where the start pose is not singular)."""
        planner = self._planner_()
        model = planner.model
        q0, home = pose_vector(planner, pose), pose_vector(planner, self.config.start)
        there = model.forward(home)
        here = planner.tip(model.forward(q0))
        elbow = elbow_side(model, home)
        pitch = float(there[planner.pitch_axis]) if planner.pitch_axis is not None else None
        return planner.plan(
            [Line(here, planner.tip(there))],
            q0,
            speed_mps=speed_mps,
            route="joint",
            elbow=elbow,
            pitch_rad=pitch,
        )

    async def preview_home(self, request: schema.HomeRequest) -> dict[str, Any]:
        """The move to the start pose from where the arm is, as :meth:`preview_target`."""
        start = [round(v, 4) for v in self._tip()]
        pose = self._pose()
        home = self._tip_of(dict(self.config.start))
        try:
            plan = await self._in_thread(lambda: self._home_plan(pose, request.speed_mps))
        except PathError as exc:
            refused = self._refusal(home, str(exc), pose=dict(self.config.start))
            return {"ok": False, "error": str(exc), "start": start, "refusal": refused}
        return {
            "ok": True,
            "duration_s": plan.duration_s,
            "routed": plan.routed,
            "path": polyline(plan.polyline()),
            "start": start,
            "target": [round(v, 4) for v in home],
        }

    async def go_home(self, owner: Any, request: schema.HomeRequest) -> ActiveMove:
        """Start the move to the start pose (and the joints outside the pair to theirs).

        Raises:
            MoveRequestError: as :meth:`go_to`.
        """

        def begin() -> Timeline:
            if not self.loop.at_rest():
                raise PathError("the arm is moving; stop it first (a move starts from rest)")
            pose = _with_model_joints(self.loop, dict(self.loop.targets))
            timeline = self._home_plan(pose, request.speed_mps).trajectory()
            self.loop.follow(timeline, source="home")
            model_joints = self._planner_().model.joint_names
            for name, angle in self.config.start.items():
                if name not in model_joints:
                    self.loop.set_joint(name, angle)
            return timeline

        try:
            move = await self._start(owner, "go_to", "home (the start pose)", begin, 1)
        except PathError as exc:
            raise MoveRequestError(422, "unreachable", str(exc)) from None
        move.target = [*self._tip_of(dict(self.config.start))]
        return move

    async def preview_program(self, request: schema.ProgramRequest) -> dict[str, Any]:
        """``preview_program``'s answer for the program from where the arm is, worked out
        in the worker process.

        Raises:
            MoveRequestError: too large (413), unreadable or too costly to check (422).
        """
        self._refuse_oversize(request.text)
        answer = await self._check(request, preview=True)
        preview: dict[str, Any] = answer["preview"]
        return preview

    def _refuse_oversize(self, text: str) -> None:
        size = len(text) if len(text) * 4 <= schema.MAX_PROGRAM_BYTES else len(text.encode())
        if size > schema.MAX_PROGRAM_BYTES:
            message = f"the program is {size} bytes; the limit is {schema.MAX_PROGRAM_BYTES} bytes"
            raise MoveRequestError(
                413, "too_large", message, [{"line": 0, "key": "", "message": message}]
            )

    async def _check(self, request: schema.ProgramRequest, *, preview: bool) -> dict[str, Any]:
        """:func:`check_program` in the worker process; its refusals raised, each logged
        in one line."""
        args = (self.config, request.text, request.source, self._tip(), self._pose(), preview)
        async with self._planner():
            try:
                answer: dict[str, Any] = await asyncio.to_thread(
                    self.worker.call, check_program, *args
                )
            except WorkerError as exc:
                message = (
                    f"{request.source}: checking the program was stopped: {exc}; "
                    "split it into smaller programs"
                )
                answer = {
                    "refused": (
                        422,
                        "too_costly",
                        message,
                        [{"line": 0, "key": "", "message": message}],
                    )
                }
        if "refused" in answer:
            status, code, message, problems = answer["refused"]
            log.warning("program refused (%s): %s", code, message.splitlines()[0])
            raise MoveRequestError(status, code, message, problems)
        return answer

    async def _ready_to_start(self) -> None:
        """Wait (a little) for the arm to rest; refuse if a move is in progress."""
        move = self.busy()
        if move is not None:
            what = "a program" if move.kind == "program" else "a go-to move"
            raise MoveRequestError(
                409, "busy", f"{what} is {self._state(move)}: stop it first (or press STOP)"
            )
        deadline = asyncio.get_running_loop().time() + REST_WAIT_S
        while not self.loop.at_rest():
            if asyncio.get_running_loop().time() > deadline:
                raise MoveRequestError(
                    409, "moving", "the arm is still moving; let go of every input first"
                )
            await asyncio.sleep(0.02)

    async def _start(
        self, owner: Any, kind: str, name: str, begin: Callable[[], Timeline], steps: int
    ) -> ActiveMove:
        await self._ready_to_start()
        async with self._planner():
            await self._ready_to_start()  # another request may have started one meanwhile
            generation = self._generation

            def work() -> tuple[Timeline, int]:
                timeline = begin()
                checked = self._generation
                if checked != generation:  # a stop or a jog came: it wins
                    self.loop.stop(source="a command during planning")
                    raise MoveRequestError(
                        409,
                        "cancelled",
                        "a stop or jog arrived while the move was being planned; it did not start",
                    )
                return timeline, checked

            timeline, checked = await asyncio.to_thread(work)
        move = ActiveMove(next(self._ids), kind, name, owner, timeline, [], steps)
        if self._generation != checked:  # one came after the check: it ends this move
            move.reason = self._last_reason
        move.path = timeline_path(timeline)
        self.active = move
        return move

    async def go_to(self, owner: Any, request: schema.TargetRequest) -> ActiveMove:
        """Start the move of the tip to the target.

        Raises:
            MoveRequestError: a move is in progress, the arm does not come to rest, a command
                came while planning, or the target cannot be reached (422, saying why).
        """
        x, y = request.x, request.y
        z, pitch = _z_pitch(request)
        point = (x, y) if z is None else (x, y, z)
        why = outside(self.config, point)
        if why is not None:
            refused = self._refusal(point, why, pitch)
            raise MoveRequestError(422, "unreachable", why, refused=refused)
        at = ", ".join(f"{v * 1000:.0f}" for v in point)
        try:
            move = await self._start(
                owner,
                "go_to",
                f"go to ({at}) mm",
                lambda: go_to(self.loop, x, y, z=z, speed_mps=request.speed_mps, pitch_deg=pitch),
                1,
            )
        except PathError as exc:
            refused = self._refusal(point, str(exc), pitch)
            raise MoveRequestError(422, "unreachable", str(exc), refused=refused) from None
        move.target = list(point)
        return move

    async def start_program(self, owner: Any, request: schema.ProgramRequest) -> ActiveMove:
        """Start a program from where the arm rests.

        Raises:
            MoveRequestError: too large or costly, a move is in progress, the arm does not come
                to rest, a command came while planning, or a problem in the program
                (422, with every problem's line and key).
        """
        self._refuse_oversize(request.text)
        program: Program = (await self._check(request, preview=False))["program"]
        loop = self.loop

        def begin() -> Timeline:
            plan = plan_program(program, loop.config, _rest_pose(loop), loop.set_joint)
            timeline = plan.timeline()
            loop.follow(timeline, source="program")
            return timeline

        try:
            move = await self._start(
                owner, "program", program.name or request.source, begin, len(program.steps)
            )
        except ProgramError as exc:
            raise MoveRequestError(
                422, "invalid_program", str(exc), _problem_dicts(exc.problems)
            ) from None
        except PathError as exc:  # the arm was not at rest after all
            raise MoveRequestError(409, "moving", str(exc)) from None
        return move

    def from_keyframes(self, request: schema.KeyframesRequest) -> dict[str, Any]:
        """A program's TOML through the keyframes, and a file name for it."""
        frames = [kf.model_dump(exclude_none=True) for kf in request.keyframes]
        try:
            text = keyframes_to_program(
                frames, name=request.name, speed_mps=request.speed_mps, config=self.config
            )
        except (InputError, ProgramError) as exc:
            raise MoveRequestError(422, "invalid", str(exc)) from None
        stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in request.name).strip("_")
        return {"ok": True, "text": text, "filename": f"{stem or 'keyframes'}.program.toml"}
