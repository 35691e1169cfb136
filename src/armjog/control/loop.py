"""The jog loop: the controller, a clock, a backend, a watchdog and telemetry.

Thread model: :meth:`JogLoop.run` (or the thread :meth:`JogLoop.start` makes) owns the
controller and the backend; :meth:`JogLoop.jog`, :meth:`JogLoop.stop` and
:meth:`JogLoop.reject` may be called from any thread and only leave the latest
command in a mailbox. Listeners get each tick's telemetry, in the loop's thread.
"""

from __future__ import annotations

import contextlib
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from armjog.backends.base import Backend
from armjog.config import ARM_JOINTS, ArmConfig
from armjog.control.clock import Clock, RateLimiter, set_realtime_priority
from armjog.control.controller import JogController, Tick
from armjog.control.limits import Limit, MotorRange
from armjog.control.settings import jog_model, jog_settings
from armjog.errors import BackendError, BackendIOError, CommandError

log = logging.getLogger(__name__)

#: Seconds between reconnect attempts after a backend fault.
RECONNECT_INTERVAL_S = 1.0

#: The fault message after a reconnect while a jog was still held.
RELEASE_TO_RESUME = (
    "the backend is back; release the controls (or press STOP) to move again: "
    "a command held through a fault does not restart the arm"
)

#: :meth:`JogLoop.shutdown` waits for ``timeout_s`` of loop time (that many seconds'
#: ticks), but at most this many times ``timeout_s`` on the real clock.
SHUTDOWN_WALL_FACTOR = 5.0

#: Ticks between refreshes of the backend's status in telemetry.
STATUS_EVERY_TICKS = 20

#: Once a caller has sent :meth:`JogLoop.heartbeat`, a path being followed is stopped
#: when the last heartbeat is older than this, s (the server sends one per state period,
#: 20 ms; a loaded machine delays some by a few hundred ms).
MOVE_HEARTBEAT_TIMEOUT_S = 0.5

#: Command states the telemetry's status shows over any the motion has, at_limit too:
#: the watchdog stopped the arm, or a command was refused. (A plain stop, or hobby
#: servos still starting, give way to at_limit, which says more then.)
NEWS_STATUSES = ("timeout", "rejected")
#: Tick statuses of the motion alone, which any command state overrides.
MOTION_STATUSES = ("ok", "scaled", "stopped", "near_singular")

Telemetry = dict[str, Any]


class Trajectory(Protocol):
    """A planned tip path the loop can follow (see :meth:`JogLoop.follow`)."""

    def sample(self, dt: float) -> tuple[float, ...] | None:
        """Advance by ``dt`` s and return the reference task point (the model's task
        coordinates: (x, y) m planar; (x, y, z), or (x, y, z, pitch rad) with a wrist), or
        None when the move is over. Pausing, speed changes and waits are the trajectory's
        own."""

    def progress(self) -> float:
        """Fraction done, 0 to 1."""


@dataclass(frozen=True)
class Command:
    """The latest command in the mailbox (velocity m/s; times on the loop's clock)."""

    vx: float
    vy: float
    received: float
    seq: int
    #: "jog", "stop" or "rejected".
    kind: str = "jog"
    #: A scripted command holds until the next one; the watchdog ignores it.
    hold: bool = False
    source: str = ""
    #: A cylindrical arm's vertical velocity, m/s, and the tool's pitch rate, rad/s.
    vz: float = 0.0
    pitch: float = 0.0

    @property
    def still(self) -> bool:
        """No motion commanded (every component zero)."""
        return self.vx == 0.0 and self.vy == 0.0 and self.vz == 0.0 and self.pitch == 0.0


def check_velocity(vx: Any, vy: Any) -> tuple[float, float]:
    """Return (vx, vy) as floats, or raise :class:`CommandError` saying what is wrong."""
    out = []
    for name, value in (("vx", vx), ("vy", vy)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise CommandError(f"{name} must be a number in m/s, got {value!r}")
        number = float(value)
        if not math.isfinite(number):
            raise CommandError(f"{name} must be finite (m/s), got {value!r}")
        out.append(number)
    return out[0], out[1]


def check_axes(model_task: tuple[str, ...], vz: Any, pitch_dps: Any) -> tuple[float, float]:
    """(vz m/s, pitch rate rad/s) as floats for an arm whose task is ``model_task``, or
    :class:`CommandError` naming the field: not a finite number, or non-zero where the
    arm lacks that axis (zero is accepted on every arm)."""
    out = []
    for name, value, units in (("vz", vz, "m/s"), ("pitch_dps", pitch_dps, "deg/s")):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise CommandError(f"{name} must be a number in {units}, got {value!r}")
        number = float(value)
        if not math.isfinite(number):
            raise CommandError(f"{name} must be finite ({units}), got {value!r}")
        out.append(number)
    if out[0] != 0.0 and "z" not in model_task:
        raise CommandError("vz: this arm is planar: it moves in x and y only; send vx, vy")
    if out[1] != 0.0 and "z" not in model_task:
        raise CommandError("pitch_dps: this arm is planar: it moves in x and y only; send vx, vy")
    if out[1] != 0.0 and "pitch" not in model_task:
        raise CommandError(
            "pitch_dps: this arm has no wrist pitch joint (its tool is kept level by the "
            "linkage); send vx, vy, vz"
        )
    return out[0], math.radians(out[1])


def motor_limits(
    config: ArmConfig, backend: Backend, joints: tuple[str, ...] = ARM_JOINTS
) -> tuple[Limit, ...]:
    """The backend's calibrated motor ranges (where it has them) as limits on the
    model's ``joints``: the motors whose angle depends on those joints only."""
    ranges = getattr(backend, "motor_ranges", None)
    if ranges is None:
        return ()
    out: list[Limit] = []
    for label, keys, coefficients, lo, hi in ranges():
        if not set(coefficients) <= set(joints):
            continue
        c = np.array([coefficients.get(name, 0.0) for name in joints])
        accel = min(config.joints[name].max_accel for name in coefficients)
        out.append(MotorRange(label, keys, c, lo, hi, accel))
    return tuple(out)


class JogLoop:
    """Runs the jog controller at the config's rate against a backend.

    Args:
        config: The arm.
        backend: Where joint targets go (the caller builds it: the simulated arm is
            :func:`armjog.backends.sim.make_sim_backend`), timed by ``clock.now``.
        clock: A :class:`RateLimiter` at ``config.rate_hz`` if None; a
            :class:`~armjog.control.clock.SimClock` runs as fast as possible.
    """

    def __init__(self, config: ArmConfig, backend: Backend, clock: Clock | None = None) -> None:
        if not isinstance(backend, Backend):
            raise TypeError(f"backend must be a Backend, got {backend!r}")
        self.config = config
        self.clock: Clock = clock or RateLimiter(config.rate_hz)
        self.backend = backend
        self.dt = self.clock.dt
        model = jog_model(config)
        self.settings = jog_settings(config, motor_limits(config, self.backend, model.joint_names))
        #: The task's names (x, y[, z[, pitch]]) and the pair's joints' places in q.
        self._task = self.settings.model.task_names
        self._pair = (0, 1) if len(self._task) == 2 else (1, 2)
        self._lock = threading.Lock()
        self._command = Command(0.0, 0.0, self.clock.now(), 0, "stop")
        self._seq = 0
        self._listeners: list[Callable[[Telemetry], None]] = []
        self._stop_event = threading.Event()
        self._thread: threading.Thread | None = None
        #: The ticking thread's scheduling: "normal", or "SCHED_FIFO <priority>".
        self.realtime = "normal"
        #: Reconnected after a fault while a jog was held: wait for a stop or zero jog.
        self._awaiting_release = False
        #: The message of the fault in progress (``fault`` adds the latest reconnect error).
        self._first_fault = ""
        self.rejected = 0
        self.last_rejection: str | None = None
        self.fault: str | None = None
        self._next_reconnect = 0.0
        self.ticks = 0
        self.controller: JogController | None = None
        self.targets: dict[str, float] = dict(config.start)
        self.telemetry: Telemetry = {}
        self._trajectory: Trajectory | None = None
        self._extra_goals: dict[str, float] = {}
        self._status: dict[str, Any] = {}
        self._status_tick = 0
        self._trajectory_seq = -1
        #: Clock time of the latest :meth:`heartbeat`; None: moves need none.
        self._heartbeat_at: float | None = None
        #: The controller was at rest after the last tick (written by the ticking thread).
        self._resting = False
        #: Clock time of the first connect; telemetry's ``t`` counts from it.
        self.t0 = self.clock.now()

    # ------------------------------------------------------------------ commands
    def jog(
        self,
        vx: Any,
        vy: Any,
        vz: Any = 0.0,
        pitch_dps: Any = 0.0,
        *,
        source: str = "",
        hold: bool = False,
        at: float | None = None,
    ) -> int:
        """Command tip velocity (vx, vy[, vz]) in m/s and, on an arm with a wrist pitch
        joint, the tool's pitch rate ``pitch_dps`` in deg/s (0: the pitch is held);
        returns the command's sequence number.

        A malformed velocity, or a non-zero ``vz`` on a planar arm or ``pitch_dps`` on
        one without a wrist pitch joint, is rejected (counted, reported) and treated as
        a stop, and :class:`CommandError` is raised to the caller.
        """
        try:
            fx, fy = check_velocity(vx, vy)
            fz, fw = check_axes(self._task, vz, pitch_dps)
        except CommandError as exc:
            self.reject(str(exc), source=source, at=at)
            raise
        with self._lock:
            return self._post_locked(fx, fy, "jog", source, hold, at, fz, fw)

    def stop(self, *, source: str = "", at: float | None = None) -> int:
        """Stop: decelerate to rest within the acceleration limits."""
        return self._post(0.0, 0.0, "stop", source, True, at)

    def reject(self, reason: str, *, source: str = "", at: float | None = None) -> int:
        """Count and report a malformed command, and stop."""
        with self._lock:
            self.rejected += 1
            self.last_rejection = reason
        log.info("rejected command from %s: %s", source or "?", reason)
        return self._post(0.0, 0.0, "rejected", source, True, at)

    def follow(self, trajectory: Trajectory, *, source: str = "") -> int:
        """Follow a planned path until it ends; any later jog or stop command ends it
        (a stop decelerates from the path's speed). Returns the sequence number."""
        with self._lock:  # one step: a tick between must not see the move without its path
            seq = self._post_locked(0.0, 0.0, "move", source, True, None)
            self._trajectory = trajectory
            self._trajectory_seq = seq
        return seq

    def set_joint(self, name: str, angle_rad: float) -> None:
        """Move a joint outside the planar pair (a gripper, a wrist) to ``angle_rad``,
        at up to its rate limit.

        Raises:
            CommandError: for ``alpha``/``beta`` (jog those), an unknown joint, a
                non-finite angle, or one outside the joint's limits (nothing moves).
        """
        jogged = self.settings.model.joint_names
        if name in jogged or name not in self.config.joints:
            others = [n for n in self.config.joints if n not in jogged]
            what = "the planar pair" if len(jogged) == 2 else "the jogged joints"
            raise CommandError(
                f"joint {name!r} cannot be set directly; joints outside {what}: "
                + (", ".join(others) or "none in this config")
            )
        if not math.isfinite(angle_rad):
            raise CommandError(f"joint {name!r}: angle must be finite, got {angle_rad!r}")
        j = self.config.joints[name]
        if not j.min_rad - 1e-12 <= angle_rad <= j.max_rad + 1e-12:
            raise CommandError(
                f"joint {name!r}: {math.degrees(angle_rad):g} deg is outside joints.{name} "
                f"limits [{math.degrees(j.min_rad):g}, {math.degrees(j.max_rad):g}] deg"
            )
        with self._lock:  # (within rounding of a limit: exactly on it)
            self._extra_goals[name] = min(j.max_rad, max(j.min_rad, float(angle_rad)))

    def heartbeat(self) -> None:
        """The caller is alive. After the first call, a path being followed is stopped
        (as by :meth:`stop`) when no call came for :data:`MOVE_HEARTBEAT_TIMEOUT_S`: a move
        holds no jog for the watchdog to see go stale."""
        self._heartbeat_at = self.clock.now()

    @property
    def moving_on_path(self) -> bool:
        """True while a trajectory given to :meth:`follow` is being followed."""
        return self._trajectory is not None

    def _post(
        self, vx: float, vy: float, kind: str, source: str, hold: bool, at: float | None
    ) -> int:
        with self._lock:
            return self._post_locked(vx, vy, kind, source, hold, at)

    def _post_locked(
        self,
        vx: float,
        vy: float,
        kind: str,
        source: str,
        hold: bool,
        at: float | None,
        vz: float = 0.0,
        pitch: float = 0.0,
    ) -> int:
        self._seq += 1
        received = self.clock.now() if at is None else at
        self._command = Command(vx, vy, received, self._seq, kind, hold, source, vz, pitch)
        return self._seq

    # ------------------------------------------------------------------ lifecycle
    def connect(self) -> None:
        """Connect the backend and start the controller from where the arm is.

        Where the backend reports positions, the controller starts from them (no jump);
        otherwise from the config's start pose. A pose outside the limits is logged as a
        warning; the arm can then be jogged back in (see :class:`JogController`).
        """
        self._refuse_if_threaded("connect()")
        self.backend.connect()
        if self.controller is None:  # (after a reconnect, servos that cannot report
            self.targets = dict(self.config.start)  # keep the last targets)
        controller = self._pose_from_backend()
        self.fault = None
        # Bus servos may power up just past a soft limit, or with the tip on the table
        # below the floor: say so (the telemetry names the limit until it is inside).
        notice = controller.outside_notice()
        if notice is not None:
            log.warning("%s", notice)

    def add_listener(self, callback: Callable[[Telemetry], None]) -> None:
        """Call ``callback(telemetry)`` after every tick, in the loop's thread."""
        with self._lock:
            self._listeners = [*self._listeners, callback]

    def remove_listener(self, callback: Callable[[Telemetry], None]) -> None:
        """Stop calling ``callback``; from any thread."""
        with self._lock:
            self._listeners = [c for c in self._listeners if c is not callback]

    def _refuse_if_threaded(self, what: str) -> None:
        """A caller other than the loop's own thread must not tick or connect it."""
        thread = self._thread
        if thread is not None and thread.is_alive() and threading.current_thread() is not thread:
            raise BackendError(
                f"{what}: the jog loop runs in its own thread (start()); command it with "
                "jog(), stop() and follow(), or call shutdown() first"
            )

    def start(self) -> None:
        """Connect and run the loop in a background thread.

        Raises:
            BackendError: if the loop is already running (one thread owns the backend).
        """
        if self.running:
            raise BackendError("the jog loop is already running; call shutdown() first")
        if self.controller is None:
            self.connect()
        self._stop_event.clear()
        self._thread = threading.Thread(target=self._run_forever, name="armjog-loop", daemon=True)
        self._thread.start()

    @property
    def running(self) -> bool:
        """True while the background thread of :meth:`start` runs."""
        return self._thread is not None and self._thread.is_alive()

    def enter_realtime(self) -> None:
        """Give the calling thread (the one that will tick) the configured
        ``control.realtime_priority``; if the system refuses, say why and go on at the
        normal priority. Does nothing when no priority is configured, or on a simulated
        clock (a thread that never sleeps must not run above everything else)."""
        priority = self.config.realtime_priority
        if priority is None or not isinstance(self.clock, RateLimiter):
            return
        why = set_realtime_priority(priority)
        if why is None:
            self.realtime = f"SCHED_FIFO {priority}"
            log.info("the loop thread runs under SCHED_FIFO at priority %d", priority)
        else:
            log.warning(
                "control.realtime_priority = %d: %s; the loop runs at normal priority",
                priority,
                why,
            )

    def _run_forever(self) -> None:
        self.enter_realtime()
        self.clock.restart()
        while not self._stop_event.is_set():
            self.clock.sleep()
            self.tick()

    def run_until(self, t_end: float) -> None:
        """Run ticks until the clock reaches ``t_end`` (s on the loop's clock).

        Raises:
            BackendError: while the loop's own thread (:meth:`start`) runs.
        """
        self._refuse_if_threaded("run_until()")
        if self.controller is None:
            self.connect()
        while self.clock.now() < t_end - 1e-12 and not self._stop_event.is_set():
            self.clock.sleep()
            self.tick()

    def at_rest(self) -> bool:
        """True when the targets no longer move and nothing (fresh) is commanded: a
        stale jog that the watchdog has stopped counts as nothing."""
        with self._lock:
            cmd = self._command
            moving_on_path = self._trajectory is not None
            extra = bool(self._extra_goals)
        stale = self._stale(cmd, self.clock.now())
        return self._resting and (cmd.still or stale) and not moving_on_path and not extra

    def shutdown(self, timeout_s: float = 2.0) -> None:
        """Stop the arm, decelerating to rest, end the loop, and leave the backend
        stopped and closed.

        It waits for up to ``timeout_s`` of loop time: that many seconds' worth of
        ticks, since a tick moves the arm by one period however late it runs, so a
        loaded machine that ticks late still brakes to rest instead of being cut off
        mid-motion (at most :data:`SHUTDOWN_WALL_FACTOR` × ``timeout_s`` on the real
        clock, for a backend that hangs). A loop whose caller ticks it (``armjog run``,
        ``armjog drive``: no thread of :meth:`start`) is ticked here until it rests;
        it used to be closed at once, moving.
        """
        seq = self.stop(source="shutdown")
        last_tick = self.ticks + max(1, math.ceil(timeout_s / self.dt))
        wall_deadline = time.monotonic() + SHUTDOWN_WALL_FACTOR * timeout_s

        def out_of_time() -> bool:
            return self.ticks >= last_tick or time.monotonic() >= wall_deadline

        try:
            if self._thread is not None and self._thread.is_alive():
                # at rest, and a tick has seen the stop (else its telemetry, e.g. a fault
                # waiting for a release, would be the last word although the stop ends it)
                while (
                    not self.at_rest() or self.telemetry.get("cmd_seq", -1) < seq
                ) and not out_of_time():
                    threading.Event().wait(self.dt)
                self._stop_event.set()
                self._thread.join(timeout=timeout_s)
                if self._thread.is_alive():  # stuck in the backend: it will not reconnect now
                    log.warning(
                        "the jog loop's thread did not end within %g s (a backend call that "
                        "does not return?); closing the backend anyway",
                        timeout_s,
                    )
            elif self.controller is not None and not self._stop_event.is_set():
                while not self.at_rest() and not out_of_time():
                    self.clock.sleep()
                    self.tick()
        finally:  # (a second Ctrl-C while braking still closes the backend)
            self._stop_event.set()
            for action in (self.backend.stop, self.backend.close):
                try:
                    action()
                except BackendError as exc:  # already failing: nothing more to command
                    log.warning("backend %s during shutdown: %s", action.__name__, exc)

    # ------------------------------------------------------------------ the tick
    def tick(self) -> Telemetry:
        """One control step: read the mailbox, step the controller, write the targets.

        Anything unexpected inside it (a bug, an SDK raising what it should not) is a
        fault like a lost cable: motion stops, the telemetry says why, and the loop goes
        on trying to reconnect instead of dying with the arm last commanded to move.
        """
        self._refuse_if_threaded("tick()")
        try:
            return self._tick()
        except Exception as exc:
            if self.controller is None:
                raise  # nothing was ever commanded; the caller sees why connect failed
            log.exception("the jog loop's tick failed")
            now = self.clock.now()
            self._enter_fault(now, f"internal error in the jog loop: {type(exc).__name__}: {exc}")
            return self._faulted(now, self._command)

    def _tick(self) -> Telemetry:
        if self.controller is None:
            self.connect()
        ctl = self.controller
        assert ctl is not None  # set by connect()
        now = self.clock.now()
        beat = self._heartbeat_at
        if (
            self._trajectory is not None
            and beat is not None
            and now - beat > MOVE_HEARTBEAT_TIMEOUT_S
        ):
            log.warning("no heartbeat for %.2f s during a move: stopping it", now - beat)
            self.stop(source="no heartbeat from the server", at=now)
        with self._lock:
            cmd = self._command
            trajectory = self._trajectory if self._trajectory_seq == cmd.seq else None
            if trajectory is None:
                self._trajectory = None
        self.ticks += 1

        if self.fault is not None:
            return self._faulted(now, cmd)

        status_override = None
        vx, vy, vz, pitch = cmd.vx, cmd.vy, cmd.vz, cmd.pitch
        if cmd.kind in ("stop", "move"):
            status_override = "stopped" if cmd.kind == "stop" else None
        elif cmd.kind == "rejected":
            status_override = "rejected"
        elif self._stale(cmd, now):
            vx = vy = vz = pitch = 0.0
            status_override = "timeout"

        # Limp by the stop policy (on_stop = "torque_off" after a fault, and a reconnect
        # since): no targets go out, so nothing takes the joints again by itself, until
        # a motion is commanded; it starts from where they are (a hand may have moved
        # them), and its write takes them. Meanwhile the telemetry follows the hand.
        limp = self.backend.released
        if limp:
            moving = trajectory is not None or bool(self._extra_goals) or not cmd.still
            if moving or (self.backend.can_read and self.ticks % STATUS_EVERY_TICKS == 0):
                try:
                    ctl = self._pose_from_backend()
                except BackendError as exc:
                    return self._io_fault(now, cmd, exc)
            limp = not moving

        point = trajectory.sample(self.dt) if trajectory is not None else None
        if point is not None:
            t = ctl.track(*point, dt=self.dt)
        else:
            if trajectory is not None:  # the move is over: rest where it ended
                with self._lock:
                    self._trajectory = None
                    if self._command.seq == cmd.seq:
                        self._command = Command(0.0, 0.0, now, cmd.seq, "stop", True, "move")
                vx = vy = vz = pitch = 0.0
                status_override = "stopped"
            if self.backend.settling:  # hobby servos still creeping to the start pose
                vx = vy = vz = pitch = 0.0
                status_override = "starting"
            t = ctl.step(*(vx, vy, vz, pitch)[: len(self._task)], dt=self.dt)
        self.targets.update(zip(ctl.model.joint_names, t.q.tolist(), strict=True))
        if self._extra_goals:
            self._step_extra_joints()
        if not limp:
            try:
                self.backend.write_targets(self.targets)
            except BackendError as exc:
                return self._io_fault(now, cmd, exc)

        status = t.status
        # The command's state tells more than the motion's while it decelerates; the
        # watchdog's or a refusal's even at a limit (an arm that started outside is
        # at_limit on every tick), where the limit field still names the limit.
        if status_override is not None and (
            status_override in NEWS_STATUSES or status in MOTION_STATUSES
        ):
            status = status_override
        mode = "move" if trajectory is not None and point is not None else "jog"
        progress = trajectory.progress() if trajectory is not None else None
        telemetry = self._telemetry(now, t, status, cmd, (vx, vy, vz, pitch), None, mode, progress)
        if status_override == "starting":
            telemetry.update(self._driven_now())
        self._publish(telemetry)
        return telemetry

    def _driven_now(self) -> dict[str, Any]:
        """During a slow start the targets are the start pose, but the servos are still
        being driven toward it: the telemetry's angles, tip and joints say where."""
        driven = self.backend.driven_positions()
        model = self.settings.model
        if not driven or self.controller is None or not set(model.joint_names) <= set(driven):
            return {}
        q = [driven[name] for name in model.joint_names]
        p = model.forward(np.array(q)).tolist()
        out = {
            "alpha": q[self._pair[0]],
            "beta": q[self._pair[1]],
            "x": p[0],
            "y": p[1],
            "joints": {**self.targets, **driven},
        }
        if len(p) > 2:
            out.update(z=p[2], yaw=q[0])
        if len(p) > 3:
            out["pitch"] = p[3]
        return out

    def _io_fault(self, now: float, cmd: Command, exc: BackendError) -> Telemetry:
        """Enter the fault state for a backend call that raised; that tick's telemetry."""
        if isinstance(exc, BackendIOError):
            self._enter_fault(now, str(exc))
        else:  # not an I/O hiccup: a setup problem; say so
            self._enter_fault(now, f"{exc} (a setup problem: check the config)")
        return self._faulted(now, cmd)

    def _pose_from_backend(self) -> JogController:
        """Restart the controller at rest from the pose the backend measures (as
        :meth:`connect` does; where it cannot read, from the last targets)."""
        if self.backend.can_read:
            measured = self.backend.read_positions()
            if measured:
                self.targets.update({k: v for k, v in measured.items() if k in self.targets})
        q = [self.targets[name] for name in self.settings.model.joint_names]
        self.controller = JogController(self.settings, q)
        self._resting = True
        return self.controller

    def _telemetry(
        self,
        now: float,
        t: Tick,
        status: str,
        cmd: Command,
        v: tuple[float, float, float, float],
        fault: str | None,
        mode: str,
        progress: float | None,
    ) -> Telemetry:
        """One tick's telemetry: angles rad, rates rad/s, positions m, t in s; ``v`` the
        command as applied (vx, vy, vz m/s, pitch rate rad/s). A cylindrical arm's has
        ``z``, ``ref_z``, ``cmd_vz`` and ``yaw`` as well, and with a wrist pitch joint
        ``pitch`` (the tool's, rad) and ``cmd_pitch_dps``; its ``alpha`` and ``beta``
        are the pair's joints."""
        model = self.settings.model
        ia, ib = self._pair
        q, rate = t.q, t.rate
        out = {
            "t": now - self.t0,
            "tick": self.ticks,
            "alpha": float(q[ia]),
            "beta": float(q[ib]),
            "alpha_rate": float(rate[ia]),
            "beta_rate": float(rate[ib]),
            "x": t.x,
            "y": t.y,
            "ref_x": t.ref_x,
            "ref_y": t.ref_y,
            "cmd_vx": v[0],
            "cmd_vy": v[1],
            "status": status,
            "limit": t.limit,
            "limits": list(t.limits),
            "accel_relaxed": t.relaxed,
            "scale": t.scale,
            "manipulability": model.singularity(q),
            "joints": dict(self.targets),
            "cmd_seq": cmd.seq,
            "rejected": self.rejected,
            "late_ticks": self.clock.late_ticks,
            "fault": fault,
            "backend": self._backend_status(),
            "mode": mode,
            "progress": progress,
        }
        if len(self._task) > 2:
            out.update(z=float(t.p[2]), ref_z=float(t.ref[2]), cmd_vz=v[2], yaw=float(q[0]))
            if len(self._task) > 3:
                out.update(pitch=float(t.p[3]), cmd_pitch_dps=math.degrees(v[3]))
        return out

    def _backend_status(self) -> dict[str, Any]:
        """The backend's own health (clamped joints, warnings, faults), refreshed ten
        times a second: bus backends build it from state they keep, but not for free."""
        if self.ticks - self._status_tick >= STATUS_EVERY_TICKS or not self._status:
            self._status_tick = self.ticks
            try:
                self._status = dict(self.backend.status())
            except BackendError as exc:
                self._status = {"kind": self.backend.kind, "error": str(exc)}
        return self._status

    def _step_extra_joints(self) -> None:
        with self._lock:
            goals = dict(self._extra_goals)
        for name, goal in goals.items():
            step = self.config.joints[name].max_rate * self.dt
            q = self.targets[name]
            self.targets[name] = q + max(-step, min(step, goal - q))
            if self.targets[name] == goal:
                with self._lock:
                    if self._extra_goals.get(name) == goal:
                        del self._extra_goals[name]

    def _enter_fault(self, now: float, message: str) -> None:
        log.error("backend fault: %s; motion stopped, reconnecting", message)
        self.fault = self._first_fault = message
        self._awaiting_release = False
        self._next_reconnect = now + RECONNECT_INTERVAL_S
        with self._lock:  # a fault cancels the command: nothing resumes by itself
            self._trajectory = None
            self._seq += 1
            self._command = Command(0.0, 0.0, now, self._seq, "stop", True, "fault")
        try:
            self.backend.stop()
        except BackendError as exc:
            log.warning("backend stop failed too: %s", exc)

    def _faulted(self, now: float, cmd: Command) -> Telemetry:
        """A tick in the fault state: stopped, reconnecting every
        :data:`RECONNECT_INTERVAL_S`; once reconnected, still stopped until the controls
        are released (a stop, or a zero jog): a stick held through the fault must not
        set the arm moving the moment the cable is back."""
        if self._awaiting_release:
            if not self._held(cmd, now):
                self._awaiting_release = False
                self.fault = None
                log.info("controls released after the fault; jogging again")
        elif now >= self._next_reconnect and not self._stop_event.is_set():
            # (not once shutdown has begun: it closes the backend, which must stay closed)
            self._next_reconnect = now + RECONNECT_INTERVAL_S
            with contextlib.suppress(BackendError):
                self.backend.close()
            try:
                self.connect()
                log.info("backend reconnected")
                if self._held(cmd, now):
                    self._awaiting_release = True
                    self.fault = RELEASE_TO_RESUME
            except BackendError as exc:
                # The first fault, and the latest reconnect error (not every one).
                self.fault = f"{self._first_fault} (reconnect failed: {exc})"
        ctl = self.controller
        assert ctl is not None
        still = ctl.held()
        status = "fault" if self.fault else "stopped"
        zero = (0.0, 0.0, 0.0, 0.0)
        telemetry = self._telemetry(now, still, status, cmd, zero, self.fault, "jog", None)
        self._publish(telemetry)
        return telemetry

    def _held(self, cmd: Command, now: float) -> bool:
        """Whether ``cmd`` is a motion someone is still commanding (not stale)."""
        moving = cmd.kind == "jog" and not cmd.still
        return moving and not self._stale(cmd, now)

    def _stale(self, cmd: Command, now: float) -> bool:
        """A live (not held) command older than ``command_timeout_s``: the watchdog's."""
        return not cmd.hold and now - cmd.received > self.config.command_timeout

    def _publish(self, telemetry: Telemetry) -> None:
        self.telemetry = telemetry
        ctl = self.controller
        self._resting = ctl is not None and ctl.at_rest()
        for callback in self._listeners:  # (replaced, never changed in place: a snapshot)
            try:
                callback(telemetry)
            except Exception:  # a broken listener must not stop the arm's loop
                log.exception("telemetry listener failed; removing it")
                self.remove_listener(callback)


__all__ = ["ARM_JOINTS", "Command", "JogLoop", "Trajectory", "check_velocity"]
