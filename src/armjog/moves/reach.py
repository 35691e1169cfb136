r"""Where the arm may be: the model's reach and the controller's own limits, at a point.

A task point is allowed when the model reaches it and, on one of the two elbow
branches, the pose the model's inverse kinematics gives (each angle shifted by whole
turns into its joint's range where that fits) is within every limit of
:func:`~armjog.control.settings.jog_settings` (:meth:`~armjog.control.limits.Limit.excess`
≤ 0). For drawing the reachable region (the page, the plots); the planner checks whole
paths on one branch (:mod:`armjog.moves.planner`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from armjog.control.limits import TOL, JointPosition, Limit
from armjog.control.settings import JogSettings
from armjog.errors import InputError

_TAU = 2.0 * math.pi


def pose_limits(settings: JogSettings) -> list[Limit]:
    return [lim for lim in settings.limits if type(lim).excess is not Limit.excess]


def allowed(settings: JogSettings, p: Any, side: float | None = None) -> bool:
    """Whether the arm may be at the task point ``p`` on some elbow branch; a
    cylindrical arm reaches it from the side of the yaw axis its inverse picks, or
    with ``side`` (+1 in front of the axis, −1 over it) from that side only."""
    model = settings.model
    point = np.asarray(p, dtype=float)
    if float(np.max(np.abs(model.project_reach(point) - point))) > 1e-9 * model.reach:
        return False
    ranges = next((lim for lim in settings.limits if isinstance(lim, JointPosition)), None)
    near = np.zeros(len(model.joint_names))
    if ranges is not None:
        near = 0.5 * (ranges.lo + ranges.hi)
    limits = pose_limits(settings)
    for branch in (1.0, -1.0):
        try:
            if side is None:
                q = model.inverse(point, branch, near)
            else:
                q = model.inverse(point, branch, near, side)  # type: ignore[call-arg]
        except InputError:
            continue
        if ranges is not None:
            q = np.array(
                [
                    _into(v, lo, hi)
                    for v, lo, hi in zip(q.tolist(), ranges.lo, ranges.hi, strict=True)
                ]
            )
        p_q = model.forward(q)
        if all(lim.excess(model, q, p_q) <= TOL for lim in limits):
            return True
    return False


def allowed_many(
    settings: JogSettings, points: NDArray[np.float64], side: Any = None
) -> NDArray[np.bool_]:
    """:func:`allowed` for many task points (n, task) at once, for a model with a
    vectorised inverse (``inverse_many``); ``side`` (a cylindrical arm's: one value or
    one per point) as :func:`allowed`'s. Where the inverse's own side is used, it is the
    one a ``near`` in front of the yaw axis picks."""
    model = settings.model
    ranges = next((lim for lim in settings.limits if isinstance(lim, JointPosition)), None)
    limits = pose_limits(settings)
    out = np.zeros(len(points), dtype=bool)
    for branch in (1.0, -1.0):
        if side is None:
            q = model.inverse_many(points, branch)  # type: ignore[attr-defined]
        else:
            q = model.inverse_many(points, branch, side)  # type: ignore[attr-defined]
        ok = np.isfinite(q).all(axis=1)
        q = np.where(ok[:, None], q, 0.0)
        if ranges is not None:  # shift by whole turns into the range where that fits
            shifted = q + _TAU * np.ceil((ranges.lo - q) / _TAU - 1e-12)
            inside = (ranges.lo <= q) & (q <= ranges.hi)
            fits = ~inside & (shifted <= ranges.hi + 1e-12)
            q = np.where(fits, shifted, q)
        for lim in limits:  # where the inverse reached it, the pose's task point is p
            ok &= lim.excess_many(model, q, points) <= TOL
        out |= ok
    return out


def _into(angle: float, lo: float, hi: float) -> float:
    """``angle`` shifted by whole turns into [lo, hi] where a shift fits."""
    if lo <= angle <= hi:
        return angle
    shifted = angle + _TAU * math.ceil((lo - angle) / _TAU - 1e-12)
    return shifted if shifted <= hi + 1e-12 else angle
