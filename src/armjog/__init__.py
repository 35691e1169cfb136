"""armjog: drive a robot arm's tip in Cartesian space.

The core (``armjog.core``) maps a tip velocity to joint rates for a planar two-link arm;
the layers around it (``armjog.control``, ``armjog.backends``, ``armjog.server``,
``armjog.cli``) import it and never the reverse. ``import armjog`` imports numpy only.
"""

from armjog.core import STATUSES, JointRates, JointRatesArray, TwoLinkArm
from armjog.errors import ArmjogError, InputError

__version__ = "0.1.0"

__all__ = [
    "STATUSES",
    "ArmjogError",
    "InputError",
    "JointRates",
    "JointRatesArray",
    "TwoLinkArm",
    "__version__",
]
