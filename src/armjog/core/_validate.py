"""Checks at the boundary of the core: convert once, name the bad argument, trust inside."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from armjog.errors import InputError


def check_length(name: str, value: Any) -> float:
    """Return ``value`` as a float if it is a finite, strictly positive number."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(
            f"{name} must be a positive finite number (a link length), got {value!r}", name
        ) from None
    if not math.isfinite(number) or number <= 0.0:
        raise InputError(
            f"{name} must be a positive finite number (a link length), got {number!r}", name
        )
    return number


def check_finite_scalar(name: str, value: Any, what: str) -> float:
    """Return ``value`` as a float if it is finite; ``what`` describes it for the message."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a finite number ({what}), got {value!r}", name) from None
    if not math.isfinite(number):
        raise InputError(f"{name} must be a finite number ({what}), got {number!r}", name)
    return number


def as_float_arrays(**arrays: Any) -> list[NDArray[np.float64]]:
    """Convert keyword arguments to float64 arrays broadcast to one shape, all finite.

    Raises:
        InputError: naming the argument that does not convert, does not broadcast, or
            holds NaN/inf (with the index of its first bad element).
    """
    converted: dict[str, NDArray[np.float64]] = {}
    for name, value in arrays.items():
        try:
            converted[name] = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            raise InputError(
                f"{name} must be a number or an array of numbers, got {value!r}", name
            ) from None
    try:
        shape = np.broadcast_shapes(*(a.shape for a in converted.values()))
    except ValueError:
        shapes = ", ".join(f"{n}{a.shape}" for n, a in converted.items())
        raise InputError(
            f"the arguments' shapes do not broadcast to one shape: {shapes}; "
            "give arrays of equal shape or scalars",
            next(iter(converted)),
        ) from None
    for name, array in converted.items():
        # A sum of finite numbers is finite unless it overflows: one fast pass in the
        # common case, the exact (slower) test only when the sum says to look.
        with np.errstate(over="ignore", invalid="ignore"):
            total = float(np.sum(array))
        if not math.isfinite(total) and not np.isfinite(array).all():
            bad = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
            raise InputError(
                f"{name} must be finite, but element {bad} is {float(array[bad])!r}", name, bad
            )
    return [np.broadcast_to(a, shape) for a in converted.values()]


def check_max_rate(max_rate: Any) -> tuple[float, float] | None:
    """Turn ``max_rate`` (None, a scalar, or one value per joint, rad/s) into a pair."""
    if max_rate is None:
        return None
    return check_max_rate_pair(max_rate)


def check_max_rate_pair(max_rate: Any) -> tuple[float, float]:
    """Turn ``max_rate`` (a scalar, or one value per joint, rad/s) into a pair.

    Each value must be positive; ``math.inf`` means no limit on that joint.
    """
    try:
        values = [float(v) for v in np.asarray(max_rate, dtype=np.float64).reshape(-1)]
    except (TypeError, ValueError, OverflowError):
        values = []
    if len(values) == 1:
        values = values * 2
    if len(values) != 2:
        raise InputError(
            "max_rate must be None, one number, or two numbers (one per joint, rad/s), "
            f"got {max_rate!r}",
            "max_rate",
        )
    if not (values[0] > 0.0 and values[1] > 0.0):  # also rejects NaN
        raise InputError(
            f"max_rate must be positive (rad/s; inf for no limit), got {max_rate!r}",
            "max_rate",
        )
    return values[0], values[1]
