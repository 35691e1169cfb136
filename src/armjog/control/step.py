r"""Build one tick's problem: the joint step wanted, the metric, and every limit's rows.

The tick's target is the joint step Δq* to the exact inverse kinematics of the next
reference point (:class:`~armjog.control.controller.JogController` computes it). The
step sent is the Δq closest to it that every limit allows:

    minimise  ½ (Δq − Δq*)ᵀ W (Δq − Δq*),   W = JₜᵀJₜ + μ·I
    subject to G_k Δq ≤ h_k  for every limit k,

with Jₜ the Jacobian of the tool point (and of the pitch, scaled by the reach, on a
wrist arm) and μ = (:data:`NULL_WEIGHT`·reach)²: "closest" is measured where the tip
goes, so a limit that stops one joint lets the others carry on the tip's motion as far
as they can, and μ decides along directions the tip does not see (bending out of the
stretched pose). Since Δq = 0 keeps every hard limit (a limit already passed allows
no step further out, and none toward it), the closest allowed step is never a step
back against the target to first order: ⟨Δq, Δq*⟩_W ≥ ‖Δq‖²_W.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import NamedTuple

from armjog.control.limits.limit import Bound, Limit, Rows, StepContext, Vec, dot, tuple_new
from armjog.core.model import ArmModel

#: μ = (NULL_WEIGHT · reach)² (m²): the weight of joint motion the tip does not see.
NULL_WEIGHT = 1e-3


class Layout(NamedTuple):
    """What a problem's rows are, by the limits that made them (the same on most
    ticks: :class:`Builder` keeps each it meets). ``keys[i]`` names row i's limit,
    ``owner[i]`` is the index of the limit that made it, ``soft`` lists the rows the
    solve may give up, ``yielding`` those it lets give way first (a rule's), and
    ``bounds[i]`` is the box side it is, for a row that bounds one joint (else None).
    ``checked`` lists, in row order, the other rows and those alone on their box side;
    ``shared`` the rows of each box side of more than one (in row order, the sides in
    the order they first come)."""

    keys: tuple[str, ...]
    owner: tuple[int, ...]
    soft: tuple[int, ...]
    yielding: tuple[int, ...]
    bounds: tuple[Bound | None, ...]
    checked: tuple[int, ...]
    shared: tuple[tuple[int, ...], ...]


class Problem(NamedTuple):
    """One tick's step problem (see the module), in plain floats: rows ``G·Δq ≤ h``
    and what each is (:class:`Layout`; ``keys``, ``owner``, ``soft`` and ``bounds`` are
    its)."""

    target: Vec
    #: W, worked out when the solve needs it (when the target breaks a row)
    weigh: Callable[[], Rows]
    G: Rows
    h: Vec
    keys: tuple[str, ...]
    owner: tuple[int, ...]
    soft: tuple[int, ...]
    bounds: tuple[Bound | None, ...]
    layout: Layout
    #: For each of the layout's yielding rows, the most its bound may be raised.
    give: Vec = ()

    @property
    def hard(self) -> tuple[bool, ...]:
        """Per row, whether the solve must keep it."""
        soft = self.soft
        return tuple(r not in soft for r in range(len(self.h)))

    def with_h(self, h: Vec) -> Problem:
        """The same problem with other bounds."""
        return self._replace(h=h)


#: What made a problem's rows: per limit that gave some, its index and its rows' keys
#: and bounds.
_Made = tuple[tuple[int, tuple[str, ...], tuple[Bound, ...] | None], ...]

#: A builder keeps at most this many layouts (then it starts again: a few recur).
LAYOUTS = 1024


class Metric:
    """W = JₜᵀJₜ + μ·I for a model's task rows ``task_rows`` (each scaled by
    ``scale``): ``Metric(model, task_rows, scale)(jac)``, with what does not change from
    tick to tick worked out once."""

    def __init__(self, model: ArmModel, task_rows: Sequence[int], scale: Sequence[float]):
        self.rows, self.scale = list(task_rows), list(scale)
        self.mu = (NULL_WEIGHT * model.reach) ** 2
        #: The Jacobian's rows are the task rows as they are (no scale, in order).
        self.plain = self.rows == list(range(len(self.rows))) and all(x == 1.0 for x in scale)

    def __call__(self, jac: Rows) -> Rows:
        mu = self.mu
        if self.plain and len(jac) == len(self.rows):
            jt: Sequence[Sequence[float]] = jac
        else:
            jt = [
                jac[r] if s == 1.0 else [s * x for x in jac[r]]
                for r, s in zip(self.rows, self.scale)  # noqa: B905 (strict costs a tick µs)
            ]
        if len(jt) == 2 and len(jt[0]) == 2:  # the planar pair's, written out (as dot sums)
            (a0, b0), (a1, b1) = jt
            w01 = 0.0 + a0 * b0 + a1 * b1
            return ((0.0 + a0 * a0 + a1 * a1 + mu, w01), (w01, 0.0 + b0 * b0 + b1 * b1 + mu))
        columns = list(zip(*jt))  # noqa: B905
        w = [[dot(a, b) for b in columns] for a in columns]
        for i, row in enumerate(w):
            row[i] += mu
        return tuple(map(tuple, w))


class Builder:
    """Builds a tick's problem for one set of limits, in their order: ``Builder(limits)
    (ctx, target, weigh)``. What does not change from tick to tick (each limit's
    constraint and whether it yields, the layouts of the rows met, last tick's) is kept."""

    def __init__(self, limits: Sequence[Limit]) -> None:
        self.limits = tuple(limits)
        #: Per limit, its index, its constraint, and the limit where it yields.
        self._each = [
            (i, lim.constraint, lim if lim.yields else None) for i, lim in enumerate(self.limits)
        ]
        self._layouts: dict[_Made, Layout] = {}
        #: The last tick's rows and layout (the next has the same on most ticks).
        self._last: tuple[_Made, Layout] | None = None

    def __call__(self, ctx: StepContext, target: Vec, weigh: Callable[[], Rows]) -> Problem:
        """Gather every limit's rows for the step from ``ctx.q`` toward ``ctx.q +
        target``; ``weigh`` gives the metric W (:class:`Metric`) when the solve needs it."""
        G: list[Vec] = []
        h: list[float] = []
        made = []
        give: list[float] = []
        for i, constraint, yielding in self._each:
            c = constraint(ctx)
            if c is None:
                continue
            G += c.G
            h += c.h
            if yielding is not None:
                give += [yielding.give_way(ctx)] * len(c.h)
            made.append((i, c.keys, c.bounds))
        what = tuple(made)
        last = self._last
        if last is not None and last[0] == what:  # (an equality costs less than a hash)
            layout = last[1]
        else:
            kept = self._layouts.get(what)
            if kept is None:
                kept = self._layout(what)
                if len(self._layouts) >= LAYOUTS:
                    self._layouts.clear()
                self._layouts[what] = kept
            layout = kept
            self._last = (what, layout)
        return tuple_new(
            Problem,
            (
                target,
                weigh,
                tuple(G),
                tuple(h),
                layout.keys,
                layout.owner,
                layout.soft,
                layout.bounds,
                layout,
                tuple(give),
            ),
        )

    def _layout(self, made: _Made) -> Layout:
        """The layout of the rows ``made`` says of (:meth:`__call__`)."""
        keys: list[str] = []
        owner: list[int] = []
        soft: list[int] = []
        yielding: list[int] = []
        bounds: list[Bound | None] = []
        for i, c_keys, c_bounds in made:
            limit = self.limits[i]
            hard, yields = limit.hard, limit.yields
            m = len(c_keys)
            if not hard:
                soft += range(len(keys), len(keys) + m)
            if yields:
                yielding += range(len(keys), len(keys) + m)
            keys += c_keys
            owner += (i,) * m
            bounds += c_bounds or (None,) * m
        sides: dict[int, list[int]] = {}
        free = []
        for r, side in enumerate(bounds):
            if side is None:
                free.append(r)
            else:
                sides.setdefault(side, []).append(r)
        alone = [rows[0] for rows in sides.values() if len(rows) == 1]
        return Layout(
            tuple(keys),
            tuple(owner),
            tuple(soft),
            tuple(yielding),
            tuple(bounds),
            tuple(sorted(free + alone)),
            tuple(tuple(rows) for rows in sides.values() if len(rows) > 1),
        )


def build(
    ctx: StepContext, target: Vec, weigh: Callable[[], Rows], limits: Sequence[Limit]
) -> Problem:
    """:class:`Builder` of ``limits`` on one tick (a controller keeps its builders)."""
    return Builder(limits)(ctx, target, weigh)
