"""No going back: under a jog command the tip never moves back against it.

Sliding along a limit never includes moving backwards. Once the tip is not already
moving back (as it does, braking, just after a change of command), each step's tip
displacement goes back along the command direction û no further than the reference's
own next point p_ref does, b = max(0, −û·(p_ref − p)): the reference turning round
into a new command under its acceleration limit (it follows the commanded point, the
exact integral of the command) is not going back; anything a limit adds to it is.
Exactly, −û·(tip(q′) − tip(q)) ≤ b; the row, −ûᵀ·Jₜ·Δq ≤ max(b, −ûᵀ·Jₜ·Δq*), admits
the tick's target Δq* (the exact inverse kinematics of p_ref, whose first-order step
differs from the exact one by the second-order term), so the rule alone never changes
the target. Where the only motion left would go back (a joint on its stop, the elbow
kept on its branch), the tip stops instead. Where the rows of the tick cannot all hold
with this one (a wall and the joints' accelerations leave no step that does not go
back), it gives way first, before the accelerations, by as little as the others allow
and at most :data:`GIVE_WAY_MPS`·Δt. Not a key of the arm file: a rule of jogging.
"""

from __future__ import annotations

import operator
from collections.abc import Sequence

from armjog.control.limits.limit import (
    Constraint,
    Limit,
    StepContext,
    Vec,
    dot,
    picker,
    tuple_new,
)

#: How fast the tip may go back, m/s, where the rule gives way (the tick's rows cannot all
#: hold with it): what is left over that, the joints' accelerations give.
GIVE_WAY_MPS = 6e-4

#: How far back one step may go exactly, as a share of the reach: the second-order term
#: of a step along a wall at right angles to the command (straight down onto the floor,
#: the tip sliding along it), which no first-order row can remove (35 nm on a 0.35 m arm).
SLACK = 1e-7


class NoGoingBack(Limit):
    """The tip's step along the unit command direction ``direction`` (task axes
    ``axes``) is ≥ 0."""

    key = "no_going_back"
    _keys = (key,)  # (its row's)
    linear = False
    yields = True

    def __init__(self, axes: tuple[int, ...], direction: Sequence[float]) -> None:
        """``direction``: a unit vector of floats over ``axes`` (not copied)."""
        self.axes = list(axes)
        self.u = direction
        #: The tip's rows of a task vector or of the Jacobian, as a tuple.
        self._tip = picker(self.axes)
        #: How far back the step may go along the command, m (≥ 0): see :meth:`follow`.
        self.allowed = 0.0
        self._target: Sequence[float] | None = None

    def follow(self, reference: Sequence[float], target: Sequence[float]) -> None:
        """The tick's task step to the reference's next point, and its joint step
        (the target) to it: the step may go back as far as the reference does."""
        self.allowed = max(0.0, -dot(self.u, self._tip(reference)))
        self._target = target

    def constraint(self, ctx: StepContext) -> Constraint:
        u = self.u
        jac = self._tip(ctx.jac)
        g: Vec
        if len(u) == 2 and len(jac[0]) == 2:  # (the planar pair's dots written out)
            u0, u1 = u
            (a0, a1), (b0, b1) = jac
            g = (-(0.0 + u0 * a0 + u1 * b0), -(0.0 + u0 * a1 + u1 * b1))
        else:
            g = tuple([-dot(u, column) for column in zip(*jac)])  # noqa: B905
        h = self.allowed if self._target is None else max(self.allowed, dot(g, self._target))
        return tuple_new(Constraint, ((g,), (h,), self._keys, None))

    def give_way(self, ctx: StepContext) -> float:
        return GIVE_WAY_MPS * ctx.dt

    def step_excess(self, ctx: StepContext, q_new: Vec, p_new: Vec) -> float:
        moved = tuple(map(operator.sub, self._tip(p_new), self._tip(ctx.p)))
        back = -dot(self.u, moved)
        return back - self.allowed - SLACK * ctx.model.reach
