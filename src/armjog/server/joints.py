"""Jogging one joint from the page, through the same jog loop and limits as a tip jog.

The loop takes tip velocities (:meth:`~armjog.control.loop.JogLoop.jog`) and joint goals
for joints outside the planar pair (:meth:`~armjog.control.loop.JogLoop.set_joint`).
A joint jog is turned into one of those:

- **a joint of the planar pair** (α, β): the tip velocity v = J(q) · q̇ that this joint's
  rate would give, with the other joint's rate chosen to hold it where it was when the
  jog began (q̇_other = (q_held − q_other) / :data:`HOLD_S`: the tip moves along a
  straight line between two resends, not along the joint's arc, and this pulls the
  other joint back). The controller then maps v back to joint rates and applies every
  limit (joint, reach, floor, box, speed, rate, acceleration), and the watchdog as for
  any jog;
- **another joint** (a gripper, a wrist): a goal ahead of its target by the rate times
  the time since the previous joint jog (at most the jog lease), so it advances at the
  rate on average and, when the jogs stop coming, stops within one resend's worth.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from armjog.config import ARM_JOINTS, ArmConfig
from armjog.errors import CommandError

#: The other joint of the pair is pulled back to where it was over this time, s.
HOLD_S = 0.2


def known_joint(config: ArmConfig, joint: str) -> None:
    """Raise :class:`CommandError` if ``joint`` is not one of the arm's joints."""
    if joint not in config.joints:
        raise CommandError(
            f"joint_jog: unknown joint {joint!r}; this arm's joints: {', '.join(config.joints)}"
        )


def capped_rate(config: ArmConfig, joint: str, rate_rad_s: float) -> float:
    """``rate_rad_s`` within ± the joint's ``max_rate_dps``."""
    top = config.joints[joint].max_rate
    return max(-top, min(top, rate_rad_s))


def pair_tip_velocity(
    config: ArmConfig,
    pose: Mapping[str, float],
    joint: str,
    rate_rad_s: float,
    held: Mapping[str, float],
) -> tuple[float, float]:
    """The tip velocity (vx, vy), m/s, that turns ``joint`` (α or β) at ``rate_rad_s``
    from ``pose`` (rad) and holds the other joint of the pair at ``held``'s angle."""
    rates = {}
    for name in ARM_JOINTS:
        if name == joint:
            rates[name] = capped_rate(config, name, rate_rad_s)
        else:
            pull = (held.get(name, pose[name]) - pose[name]) / HOLD_S
            rates[name] = capped_rate(config, name, pull)
    jac = config.arm.jacobian(pose["alpha"], pose["beta"])
    v = jac @ np.array([rates["alpha"], rates["beta"]])
    return float(v[0]), float(v[1])


def other_joint_goal(
    config: ArmConfig, angle_rad: float, joint: str, rate_rad_s: float, since_s: float
) -> float:
    """The goal for a joint outside the pair: ``angle_rad`` moved by the rate for
    ``since_s`` seconds, within the joint's limits, rad."""
    j = config.joints[joint]
    goal = angle_rad + capped_rate(config, joint, rate_rad_s) * max(0.0, since_s)
    return min(j.max_rad, max(j.min_rad, goal)) if math.isfinite(goal) else angle_rad


def gripper_angle(config: ArmConfig, action: str) -> tuple[str, float]:
    """The gripper joint and its angle for ``action`` ("open": the joint's maximum,
    "close": its minimum, as a program's ``[gripper]`` table has by default), rad.

    Raises:
        CommandError: the arm has no joint named ``gripper``.
    """
    j = config.joints.get("gripper")
    if j is None:
        raise CommandError("gripper: this arm has no joint named 'gripper'")
    return "gripper", j.max_rad if action == "open" else j.min_rad


#: The step of a joint outside the pair on the first jog of a press: one resend at 40 Hz, s.
FIRST_STEP_S = 0.025


class JointJogs:
    """The joint jog in progress on one loop: which joint, the pair's angles when it
    began (to hold the other joint there), and when the latest one came.

    Args:
        loop: The jog loop (``config``, ``targets``, ``clock``, ``jog``, ``stop``,
            ``set_joint``, ``moving_on_path``).
        lease_s: How long a jog holds (the server's ``jog_timeout_s``), s.
    """

    def __init__(self, loop: Any, lease_s: float) -> None:
        self.loop = loop
        self.lease_s = lease_s
        self.joint: str | None = None
        self.held: dict[str, float] = {}
        self.last_s = -math.inf

    def jog(self, joint: str, rate_rad_s: float, source: str, at: float) -> None:
        """Turn ``joint`` at ``rate_rad_s``; ``at`` is the jog's received time for the
        loop (see :meth:`~armjog.control.loop.JogLoop.jog`).

        Raises:
            CommandError: an unknown joint (nothing moves).
        """
        config = self.loop.config
        known_joint(config, joint)
        now = self.loop.clock.now()
        fresh = joint == self.joint and now - self.last_s <= self.lease_s
        if not fresh:
            self.joint = joint
            self.held = dict(self.loop.targets)
        since = min(now - self.last_s, self.lease_s) if fresh else FIRST_STEP_S
        self.last_s = now
        pose = dict(self.loop.targets)
        if joint in ARM_JOINTS:
            vx, vy = pair_tip_velocity(config, pose, joint, rate_rad_s, self.held)
            self.loop.jog(vx, vy, source=source, at=at)
            return
        if self.loop.moving_on_path:  # a joint jog ends a move, as a jog does
            self.loop.stop(source=source)
        self.loop.set_joint(joint, other_joint_goal(config, pose[joint], joint, rate_rad_s, since))

    def end(self) -> None:
        """Another command came: the next joint jog starts afresh."""
        self.joint = None
