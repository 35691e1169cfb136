"""The core: kinematics and the velocity map. Knows nothing of time, I/O or screens."""

from armjog.core.kinematics import (
    DEFAULT_SINGULAR_BAND,
    SINGULAR_EPS,
    STATUSES,
    JointRates,
    JointRatesArray,
    TwoLinkArm,
)
from armjog.core.spatial import AXIS_STATUSES, CylindricalArm, SpatialRates, SpatialRatesArray

__all__ = [
    "AXIS_STATUSES",
    "DEFAULT_SINGULAR_BAND",
    "SINGULAR_EPS",
    "STATUSES",
    "CylindricalArm",
    "JointRates",
    "JointRatesArray",
    "SpatialRates",
    "SpatialRatesArray",
    "TwoLinkArm",
]
