"""What the controller and the planner need of an arm file: the model and the limits.

:func:`jog_settings` reads an :class:`~armjog.config.ArmConfig` once; the layers below
it (the controller, the planner) see only :class:`JogSettings`, not the file format.
The default tip acceleration is worked out here and nowhere else.

Both kinds of arm: the planar pair (:class:`~armjog.core.planar.PlanarModel`, task
x, y) and a cylindrical arm (:class:`~armjog.core.spatial.CylindricalArm`, task x, y, z
and, with a wrist pitch joint, the tool's pitch). Every joint of the model has its
range, rate and acceleration limits; the floor bounds the model's vertical coordinate,
the box each axis it gives, the keep-out radius the distance from the yaw axis.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from armjog.config import ARM_JOINTS, ArmConfig
from armjog.control.limits import (
    Box,
    Floor,
    JointAccel,
    JointPosition,
    JointRate,
    KeepOut,
    Limit,
    LinkAngle,
    Reach,
    TipWall,
)
from armjog.core.model import ArmModel
from armjog.core.planar import PlanarModel
from armjog.core.spatial import CylindricalArm

#: Default tip acceleration, as a share of what the weaker joint gives through the
#: shorter link (so the joints can follow it everywhere but near a singularity).
TIP_ACCEL_SHARE = 0.9

#: A wrist arm's pitch turns the wrist point round the tool point: at most at the tip's
#: speed limit, and with this share of the tip's acceleration (the pair follows a
#: translation and a pitch ramp at once: more, and the joints' accelerations bind).
PITCH_ACCEL_SHARE = 0.5


@dataclass(frozen=True)
class JogSettings:
    """The arm as the controller sees it.

    Attributes:
        model: Kinematics on joint vectors.
        limits: Every limit, in the order their names are reported.
        max_rate: Joint rate limits, rad/s, in joint order.
        max_accel: Joint acceleration limits, rad/s², in joint order.
        max_tip_speed: m/s.
        tip_accel: The reference's acceleration, m/s².
        elbow_preference: ``"up"`` or ``"down"``: the branch taken at a straight pose.
        singular_band: The core's damping band, in |sin d| (the pair's link angle d).
        pitch_axis: The task index of the tool's pitch (a wrist arm), or None.
        max_pitch_rate: The pitch's rate limit, rad/s: the wrist joint's (None: no pitch).
        pitch_accel: The pitch reference's acceleration, rad/s² (None: no pitch).
    """

    model: ArmModel
    limits: tuple[Limit, ...]
    max_rate: np.ndarray
    max_accel: np.ndarray
    max_tip_speed: float
    tip_accel: float
    elbow_preference: str
    singular_band: float
    pitch_axis: int | None = None
    max_pitch_rate: float | None = None
    pitch_accel: float | None = None


def default_tip_accel(max_accel: np.ndarray, pair: tuple[float, float]) -> float:
    """Most of what the weaker joint gives through the shorter link, m/s²."""
    return TIP_ACCEL_SHARE * float(np.min(max_accel)) * min(pair)


def jog_model(config: ArmConfig) -> ArmModel:
    """The arm's model: the cylindrical arm's, or the planar pair's."""
    spatial = config.spatial_model
    return spatial if spatial is not None else PlanarModel(config.arm, ARM_JOINTS)


def jog_settings(config: ArmConfig, extra: Sequence[Limit] = ()) -> JogSettings:
    """The model and every limit of ``config``, plus ``extra`` limits (a backend's
    calibrated motor ranges)."""
    model = jog_model(config)
    joints = [config.joints[name] for name in model.joint_names]
    max_rate = np.array([j.max_rate for j in joints])
    max_accel = np.array([j.max_accel for j in joints])
    tip_accel = config.max_tip_accel or default_tip_accel(max_accel, (model.l1, model.l2))
    if config.max_tip_accel is None and isinstance(model, CylindricalArm):
        # A relative elbow turns by the sum of both links' motions: a diagonal push of
        # the wrist point asks up to √2 of it (the planar default is kept as it was).
        tip_accel /= math.sqrt(2.0) if model.elbow == "relative" else 1.0
    lo = np.array([j.min_rad for j in joints])
    hi = np.array([j.max_rad for j in joints])
    joint_position = JointPosition(model.joint_names, lo, hi, max_accel, max_rate)
    limits: list[Limit] = [joint_position]
    pair_accel = float(np.min(max_accel[np.abs(model.pair_angle) > 0.0]))
    if config.link_angle_min is not None or config.link_angle_max is not None:
        limits.append(
            LinkAngle(
                model.pair_angle,
                config.link_angle_min,
                config.link_angle_max,
                pair_accel,
            )
        )
    limits.extend(extra)
    speed = config.max_tip_speed
    if config.floor is not None:
        limits.append(Floor(config.floor, tip_accel, speed, joint_position.push))
    if config.box is not None:
        b = config.box
        bounds = [(0, b.x_min, b.x_max), (1, b.y_min, b.y_max)]
        if b.z_min is not None and b.z_max is not None and len(model.tip_axes) == 3:
            bounds.append((model.up_axis, b.z_min, b.z_max))
        limits.append(Box(bounds, tip_accel, speed, joint_position.push))
    if config.keep_out_radius is not None:
        limits.append(KeepOut(config.keep_out_radius, tip_accel, speed, joint_position.push))
    # A joint's or the link angle's braking for its stop may drive the tip into these
    walls = [lim for lim in limits if isinstance(lim, TipWall)]
    joint_position.set_walls(walls)
    for lim in limits:
        if isinstance(lim, LinkAngle):
            lim.set_walls(walls, max_accel.tolist())
    limits.append(Reach(pair_accel, max_rate))  # (with the rate rows below)
    limits.append(JointRate(model.joint_names, max_rate))
    limits.append(JointAccel(model.joint_names, max_accel))
    pitch_axis = model.task_names.index("pitch") if "pitch" in model.task_names else None
    pitch_rate = pitch_accel = None
    if pitch_axis is not None and isinstance(model, CylindricalArm):
        # The pitch turns the wrist point round the tool point at radius tool_length:
        # its rate is the wrist joint's, and at most what moves the wrist point at the
        # tip's speed limit; its acceleration a share of the tip's at that radius.
        wrist_rate = config.joints[model.joint_names[-1]].max_rate
        pitch_rate = min(wrist_rate, config.max_tip_speed / model.tool_length)
        pitch_accel = PITCH_ACCEL_SHARE * tip_accel / model.tool_length
    return JogSettings(
        model,
        tuple(limits),
        max_rate,
        max_accel,
        speed,
        tip_accel,
        config.elbow_preference,
        config.singular_band,
        pitch_axis,
        pitch_rate,
        pitch_accel,
    )
