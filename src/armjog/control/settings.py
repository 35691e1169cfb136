"""What the controller and the planner need of an arm file: the model and the limits.

:func:`jog_settings` reads an :class:`~armjog.config.ArmConfig` once; the layers below
it (the controller, the planner) see only :class:`JogSettings`, not the file format.
The default tip acceleration is worked out here and nowhere else.
"""

from __future__ import annotations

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
    Limit,
    LinkAngle,
    Reach,
)
from armjog.core.model import ArmModel
from armjog.core.planar import PlanarModel

#: Default tip acceleration, as a share of what the weaker joint gives through the
#: shorter link (so the joints can follow it everywhere but near a singularity).
TIP_ACCEL_SHARE = 0.9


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
    """

    model: ArmModel
    limits: tuple[Limit, ...]
    max_rate: np.ndarray
    max_accel: np.ndarray
    max_tip_speed: float
    tip_accel: float
    elbow_preference: str
    singular_band: float


def default_tip_accel(max_accel: np.ndarray, pair: tuple[float, float]) -> float:
    """Most of what the weaker joint gives through the shorter link, m/s²."""
    return TIP_ACCEL_SHARE * float(np.min(max_accel)) * min(pair)


def jog_settings(config: ArmConfig, extra: Sequence[Limit] = ()) -> JogSettings:
    """The model and every limit of ``config``, plus ``extra`` limits (a backend's
    calibrated motor ranges)."""
    model = PlanarModel(config.arm, ARM_JOINTS)
    joints = [config.joints[name] for name in model.joint_names]
    max_rate = np.array([j.max_rate for j in joints])
    max_accel = np.array([j.max_accel for j in joints])
    tip_accel = config.max_tip_accel or default_tip_accel(max_accel, model.pair)
    lo = np.array([j.min_rad for j in joints])
    hi = np.array([j.max_rad for j in joints])
    limits: list[Limit] = [JointPosition(model.joint_names, lo, hi, max_accel, max_rate)]
    pair_accel = float(np.min(max_accel[np.abs(model.pair_angle) > 0.0]))
    if config.link_angle_min is not None or config.link_angle_max is not None:
        limits.append(
            LinkAngle(model.pair_angle, config.link_angle_min, config.link_angle_max, pair_accel)
        )
    limits.extend(extra)
    if config.floor is not None:
        limits.append(Floor(config.floor, tip_accel, config.max_tip_speed))
    if config.box is not None:
        b = config.box
        limits.append(
            Box([(0, b.x_min, b.x_max), (1, b.y_min, b.y_max)], tip_accel, config.max_tip_speed)
        )
    limits.append(Reach(pair_accel))
    limits.append(JointRate(model.joint_names, max_rate))
    limits.append(JointAccel(model.joint_names, max_accel))
    return JogSettings(
        model,
        tuple(limits),
        max_rate,
        max_accel,
        config.max_tip_speed,
        tip_accel,
        config.elbow_preference,
        config.singular_band,
    )
