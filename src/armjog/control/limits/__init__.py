"""The limits, one per file; each gives the linear inequality it puts on the next step
(:class:`~armjog.control.limits.limit.Limit`)."""

from armjog.control.limits.box import Box
from armjog.control.limits.floor import Floor
from armjog.control.limits.joint_accel import JointAccel
from armjog.control.limits.joint_position import JointPosition
from armjog.control.limits.joint_rate import JointRate
from armjog.control.limits.keep_out import KeepOut
from armjog.control.limits.limit import (
    TOL,
    Constraint,
    Limit,
    StepContext,
    TipWall,
    braking_speed,
    stopping_distance,
)
from armjog.control.limits.link_angle import LinkAngle
from armjog.control.limits.motor_range import MotorRange
from armjog.control.limits.reach import Reach

__all__ = [
    "TOL",
    "Box",
    "Constraint",
    "Floor",
    "JointAccel",
    "JointPosition",
    "JointRate",
    "KeepOut",
    "Limit",
    "LinkAngle",
    "MotorRange",
    "Reach",
    "StepContext",
    "TipWall",
    "braking_speed",
    "stopping_distance",
]
