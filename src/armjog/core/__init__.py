"""The core: kinematics and the velocity map. Knows nothing of time, I/O or screens."""

from armjog.core.kinematics import (
    DEFAULT_SINGULAR_BAND,
    SINGULAR_EPS,
    STATUSES,
    JointRates,
    JointRatesArray,
    TwoLinkArm,
)

__all__ = [
    "DEFAULT_SINGULAR_BAND",
    "SINGULAR_EPS",
    "STATUSES",
    "JointRates",
    "JointRatesArray",
    "TwoLinkArm",
]
