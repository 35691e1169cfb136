r"""Solve one tick's :class:`~armjog.control.step.Problem`.

The step is the unique minimiser of the strictly convex ½(Δq − Δq*)ᵀW(Δq − Δq*) over
the rows G·Δq ≤ h. Most ticks it is found in closed form:

- **nothing binds:** the target Δq* keeps every row, and is the answer exactly (the
  exact inverse kinematics of the reference, no solver);
- **one or two rows bind:** the W-closest point to Δq* on the plane of one row, or on
  the intersection of two, x = Δq* − W⁻¹Gₐᵀλ with (GₐW⁻¹Gₐᵀ)λ = Gₐ·Δq* − hₐ. It is the
  answer when it keeps every row and λ ≥ 0 (the KKT conditions, which for a convex
  problem make it the minimiser). The candidates tried are each row the target breaks,
  then each such row paired with a row its projection breaks: one of the rows of an
  answer with two active rows is broken by the target (⟨Δq* − x, Δq* − x⟩_W =
  Σλᵢ(gᵢ·Δq* − hᵢ) > 0), and the other by the projection on it (or that projection
  would be the answer). On two joints every answer has at most two active rows, so
  this finds it whenever the rows can all hold. The rows that bound one joint (its
  range, rate, acceleration) are checked as a box: per joint the tightest of them. A
  row holds here within DAQP's own tolerance, as it would in DAQP's answer.

  The rows active in the last tick's answer are tried first (they are the same on
  most ticks). Passing the same checks, they give the same minimiser; where more rows
  meet at the answer within the tolerance than it needs (a near tie), the rows named
  are last tick's, so the report does not flicker between equal answers.

Otherwise (three or more rows active on a longer arm, or rows that cannot all hold)
the small QP goes to DAQP, a dual active-set solver for dense problems of this size.
If the rows cannot all hold, they give way in order: first a rule's (the jog rule
no_going_back), by as little as the rest allows and no more than the rule's
``give_way`` (its bound is raised by a slack 0 ≤ s ≤ give weighed
:data:`SLACK_WEIGHT`·s² in the objective: the least s, to within the weight), and the
result says ``yielded``; then, if the rest still cannot hold, the soft ones
(accelerations: solved with the hard rows alone, the rule's among them, and the result
says ``relaxed``). The rows at their bounds in the answer (non-zero multipliers) are
the active limits.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from typing import NamedTuple

import daqp
import numpy as np

from armjog.control.limits.limit import Rows, Vec, dot, tuple_new
from armjog.control.step import Problem

#: A row holds when G·Δq ≤ h + ROW_TOL (rad or m per tick).
ROW_TOL = 1e-13

#: DAQP's tolerance on the rows, rad or m per tick.
PRIMAL_TOL = 1e-12

#: Two rows whose Gram determinant (in W⁻¹) is below this share of the product of
#: their squared norms are nearly parallel: their intersection, far off and ill
#: conditioned, is left to DAQP (which may find the rows cannot all hold).
PARALLEL = 1e-8

_NO_LOWER = -1e30

#: The weight of a row's slack s (m or rad), against the step's distance from the target
#: in the metric (m² per m² or rad²): 1 mm of slack costs as much as 1 km of distance,
#: so the slack is the least the other rows allow, to within ~1e-12.
SLACK_WEIGHT = 1e12

#: A row of a solve with slacks holds within this (m or rad per tick): DAQP's own test
#: is off there, the slacks' weight being what it is, so the answer is checked.
SLACK_TOL = 1e-10

# dot's sum for vectors longer than the planar pair's, written where a tick calls it
# most (a call of dot costs more than the sum)
_sum, _mul, _minus = sum, operator.mul, operator.sub


class Solution(NamedTuple):
    """The step to take, rad; the keys of the rows active in it (in row order, each
    once); whether the soft rows were given up; whether a QP was solved at all; the
    rows of a closed-form answer, as :data:`RowIds` (the next tick's warm start); and
    whether a rule's rows were given up (the soft ones kept)."""

    step: Vec
    active: tuple[str, ...]
    relaxed: bool
    solved: bool
    rows: RowIds = ((), (), ())
    yielded: bool = False


#: Rows named across ticks (their indices change as limits' rows come and go): the
#: problem's keys, the rows' indices among them, and the rows' keys (each once).
RowIds = tuple[tuple[str, ...], tuple[int, ...], tuple[str, ...]]

_NO_ROWS: RowIds = ((), (), ())


def keeps(problem: Problem, step: Sequence[float], tol: float = ROW_TOL) -> bool:
    """Whether ``step`` keeps every row of the problem."""
    return all(dot(g, step) <= h + tol for g, h in zip(problem.G, problem.h, strict=True))


def breaks(problem: Problem, rows: Sequence[int], step: Sequence[float], tol: float) -> bool:
    """Whether ``step`` breaks one of the problem's rows ``rows`` by more than ``tol``
    (a row that bounds one joint read off the joint's step: the same value its dot
    product gives)."""
    G, h, bounds = problem.G, problem.h, problem.bounds
    for r in rows:
        side = bounds[r]
        if side is None:
            value = dot(G[r], step)
        else:
            value = -step[side >> 1] if side & 1 else step[side >> 1]
        if value > h[r] + tol:
            return True
    return False


def solve(problem: Problem, warm: RowIds = ((), (), ())) -> Solution:
    """The step closest to the target in the problem's metric that keeps its rows.
    ``warm``: the rows active in the last tick's answer, tried first."""
    target = problem.target
    checks = _checks(problem)
    broken = _broken_by(checks, target, ROW_TOL)
    if not broken:
        return tuple_new(Solution, (target, (), False, False, _NO_ROWS, False))  # (Solution(...))
    W = problem.weigh()
    closed = _closed_form(problem, W, checks, broken, _find(problem, warm))
    if closed is not None:
        x, rows = closed
        # (the rows found by their keys as they were: last tick's names)
        names = warm[2] if rows is warm[1] else _names(problem, sorted(rows))
        found = (x, names, False, True, (problem.keys, rows, names), False)
        return tuple_new(Solution, found)  # (Solution(*found))
    step, lam = _qp(problem, W, None)
    yielding = problem.layout.yielding
    if step is None and yielding:
        step, lam = _qp_slack(problem, W, yielding, problem.give)
        if step is not None:
            return Solution(step, _names(problem, _rows(lam > 0.0)), False, True, _NO_ROWS, True)
    relaxed = False
    if step is None:
        relaxed = True
        step, lam = _qp(problem, W, problem.hard)
    if step is None:  # the hard rows keep Δq = 0 feasible; only rounding gets here
        zero = (0.0,) * len(target)
        return Solution(zero, _names(problem, _rows(problem.hard)), True, True)
    return Solution(step, _names(problem, _rows(lam > 0.0)), relaxed, True)


def _closed_form(
    problem: Problem,
    W: Rows,
    checks: _Checks,
    broken: list[tuple[int, float]],
    warm: tuple[int, ...],
) -> tuple[Vec, tuple[int, ...]] | None:
    """The answer with no, one or two active rows (see the module), and those rows (a
    pair in the order it was found); None when there is none. ``broken``: the rows the
    target breaks by more than :data:`ROW_TOL`, each with its value g·Δq*. Rows hold
    within DAQP's own tolerance here.

    ``warm`` (the rows active last tick: they repeat on most ticks) is tried first.
    Passing the same checks, it is the same minimiser, but where more rows meet at the
    answer within the tolerance (a near tie) the rows named are last tick's, and the
    step may differ from the one the search would give by the rounding of those
    rows'."""
    t, G, h = problem.target, problem.G, problem.h
    winv = _inverse(W)
    wg: dict[int, tuple[Vec, float]] = {}
    # The planar pair's arithmetic is written out below (the same operations as dot
    # and _matvec, in the same order); for longer vectors, dot's sum, and x − λ·d as
    # maps.
    two = len(t) == 2
    if two:
        t0, t1 = t
        (m00, m01), (m10, m11) = winv

    def w(r: int) -> tuple[Vec, float]:  # W⁻¹gᵣ and gᵣᵀW⁻¹gᵣ
        got = wg.get(r)
        if got is None:
            g = G[r]
            if two:
                g0, g1 = g
                w0, w1 = 0.0 + m00 * g0 + m01 * g1, 0.0 + m10 * g0 + m11 * g1
                got = wg[r] = ((w0, w1), 0.0 + g0 * w0 + g1 * w1)
            else:
                wr = _matvec(winv, g)
                got = wg[r] = (wr, _sum(map(_mul, g, wr)))
        return got

    def on_one(i: int) -> tuple[Vec, list[tuple[int, float]]]:
        """The projection on row i, and the rows it breaks."""
        x: Vec
        wi, a = w(i)
        gi, hi = G[i], h[i]
        if two:
            g0, g1 = gi
            w0, w1 = wi
            lam = ((0.0 + g0 * t0 + g1 * t1) - hi) / a
            x0, x1 = t0 - lam * w0, t1 - lam * w1
            lam = ((0.0 + g0 * x0 + g1 * x1) - hi) / a
            x = (x0 - lam * w0, x1 - lam * w1)
        else:
            lam = (_sum(map(_mul, gi, t)) - hi) / a
            x = tuple(map(_minus, t, map(lam.__mul__, wi)))  # (x = t − λ·wᵢ)
            # once more from there: a target far past the row leaves a rounding error
            lam = (_sum(map(_mul, gi, x)) - hi) / a
            x = tuple(map(_minus, x, map(lam.__mul__, wi)))
        return x, _broken_by(checks, x, PRIMAL_TOL, i)

    def on_two(i: int, j: int) -> Vec | None:
        """The projection on rows i and j if it is the answer (λ ≥ 0, every row kept)."""
        x: Vec
        (wi, a), (wj, c) = w(i), w(j)
        gi, gj = G[i], G[j]
        hi, hj = h[i], h[j]
        if two:
            gi0, gi1 = gi
            gj0, gj1 = gj
            wi0, wi1 = wi
            wj0, wj1 = wj
            b = 0.0 + gi0 * wj0 + gi1 * wj1
            det = a * c - b * b
            if det <= PARALLEL * a * c:
                return None
            ri = (0.0 + gi0 * t0 + gi1 * t1) - hi
            rj = (0.0 + gj0 * t0 + gj1 * t1) - hj
            li, lj = (c * ri - b * rj) / det, (a * rj - b * ri) / det
            if li < 0.0 or lj < 0.0:
                return None
            x0, x1 = (t0 - li * wi0) - lj * wj0, (t1 - li * wi1) - lj * wj1
            ri = (0.0 + gi0 * x0 + gi1 * x1) - hi
            rj = (0.0 + gj0 * x0 + gj1 * x1) - hj
            li, lj = (c * ri - b * rj) / det, (a * rj - b * ri) / det
            x = ((x0 - li * wi0) - lj * wj0, (x1 - li * wi1) - lj * wj1)
        else:
            b = _sum(map(_mul, gi, wj))
            det = a * c - b * b
            if det <= PARALLEL * a * c:
                return None
            ri, rj = _sum(map(_mul, gi, t)) - hi, _sum(map(_mul, gj, t)) - hj
            li, lj = (c * ri - b * rj) / det, (a * rj - b * ri) / det
            if li < 0.0 or lj < 0.0:
                return None
            # x = t − λᵢ·wᵢ − λⱼ·wⱼ
            x = tuple(map(_minus, map(_minus, t, map(li.__mul__, wi)), map(lj.__mul__, wj)))
            ri, rj = _sum(map(_mul, gi, x)) - hi, _sum(map(_mul, gj, x)) - hj
            li, lj = (c * ri - b * rj) / det, (a * rj - b * ri) / det
            x = tuple(map(_minus, map(_minus, x, map(li.__mul__, wi)), map(lj.__mul__, wj)))
        return None if _broken_by(checks, x, PRIMAL_TOL, i, j) else x

    past_tol = [(r, v) for r, v in broken if v > h[r] + PRIMAL_TOL]
    if not past_tol:
        return t, ()
    if len(warm) == 1:
        i = warm[0]
        if dot(G[i], t) > h[i] + PRIMAL_TOL:  # (λ > 0)
            x, past = on_one(i)
            if not past:
                return x, warm
    elif len(warm) == 2:
        x2 = on_two(*warm)
        if x2 is not None:
            return x2, warm
    # (the search, where last tick's rows do not give the answer)
    norms: dict[int, float] = {}

    def distance(rv: tuple[int, float]) -> float:  # (hᵣ − gᵣ·x)/‖gᵣ‖ in W⁻¹
        r = rv[0]
        n = norms.get(r)
        if n is None:
            n = norms[r] = math.sqrt(w(r)[1])
        return (h[r] - rv[1]) / n

    def furthest_first(rows: list[tuple[int, float]]) -> list[int]:
        # in W's distance from x to each row's plane: the order DAQP takes rows in,
        # which names the rows where more of them meet at the answer than are needed
        if len(rows) > 1:
            rows = sorted(rows, key=distance)
        return [r for r, _ in rows]

    pairs = []
    for i in furthest_first(past_tol):
        x, past = on_one(i)
        if not past:
            return x, (i,)
        pairs += [(i, j) for j in furthest_first(past)]
    for i, j in pairs:
        x2 = on_two(i, j)
        if x2 is not None:
            return x2, (i, j)
    return None


def _find(problem: Problem, warm: RowIds) -> tuple[int, ...]:
    """The rows ``warm`` names in this problem, each found by its key and how many rows
    before it have that key; () when one of them is not in it."""
    keys, rows, _ = warm
    if keys == problem.keys:  # (on most ticks: the same rows)
        return rows
    found = []
    for r in rows:
        key = keys[r]
        try:
            at = problem.keys.index(key)
            for _ in range(keys[:r].count(key)):
                at = problem.keys.index(key, at + 1)
        except ValueError:
            return ()
        found.append(at)
    return tuple(found)


#: The rows the closed form checks, in row order: (row, G row, h) of every row that
#: does not bound one joint alone, and of the tightest upper and lower bound on each
#: joint among those that do (a bound row that is not the tightest cannot be broken
#: alone, nor be active but in a tie).
_Checks = list[tuple[int, Vec, float]]


def _checks(problem: Problem) -> _Checks:
    G, h = problem.G, problem.h
    layout = problem.layout
    rows: Sequence[int] = layout.checked  # (every box side one row: the layout's)
    if layout.shared:
        rows = list(rows)
        for side in layout.shared:  # the first of its rows with the least h
            k = side[0]
            for r in side:
                if h[r] < h[k]:
                    k = r
            rows.append(k)
        rows.sort()
    return [(r, G[r], h[r]) for r in rows]


def _broken_by(checks: _Checks, x: Vec, tol: float, *on: int) -> list[tuple[int, float]]:
    """The rows that ``x`` breaks by more than ``tol``, each with its value g·x, in row
    order (ties go to the first), but for those it was put on (``on``); of the rows
    that bound one joint, the tightest."""
    if len(x) == 2:  # (the planar pair's dot written out: the same comparisons)
        x0, x1 = x
        return [
            (r, v) for r, g, hr in checks if (v := g[0] * x0 + g[1] * x1) > hr + tol and r not in on
        ]
    return [
        (r, v) for r, g, hr in checks if (v := _sum(map(_mul, g, x))) > hr + tol and r not in on
    ]


def _inverse(W: Rows) -> Rows:
    """W⁻¹ of a small symmetric positive definite matrix, by Gauss–Jordan elimination
    (no pivoting is needed for one that is positive definite)."""
    n = len(W)
    if n == 2:
        (a, b), (c, d) = W
        det = a * d - b * c
        return ((d / det, -b / det), (-c / det, a / det))
    m = [list(row) + [1.0 if j == i else 0.0 for j in range(n)] for i, row in enumerate(W)]
    for k in range(n):
        pivot = m[k][k]
        m[k] = [v / pivot for v in m[k]]
        for i in range(n):
            if i != k and m[i][k] != 0.0:
                f = m[i][k]
                m[i] = [v - f * w for v, w in zip(m[i], m[k], strict=True)]
    return tuple(tuple(row[n:]) for row in m)


def _matvec(M: Rows, v: Sequence[float]) -> Vec:
    return tuple([_sum(map(_mul, row, v)) for row in M])


def _qp(
    problem: Problem, metric: Rows, rows: Sequence[bool] | None
) -> tuple[Vec | None, np.ndarray]:
    """DAQP on the problem's rows (``rows``: a mask of those to keep; None: all) in
    the metric W."""
    W = np.array(metric)
    G, h = np.array(problem.G), np.array(problem.h)
    if rows is not None:
        mask = np.array(rows, dtype=bool)
        G, h = G[mask], h[mask]
    x, _, exitflag, info = daqp.solve(
        W, -np.dot(W, problem.target), G, h, _no_lower(len(h)), primal_tol=PRIMAL_TOL
    )
    if exitflag < 1:
        return None, np.zeros(len(problem.h))
    step = tuple(np.asarray(x, dtype=float).tolist())
    if rows is None:
        return step, np.asarray(info["lam"])
    lam = np.zeros(len(problem.h))
    lam[np.flatnonzero(mask)] = info["lam"]
    return step, lam


def _qp_slack(
    problem: Problem, metric: Rows, rows: Sequence[int], most: Sequence[float]
) -> tuple[Vec | None, np.ndarray]:
    """DAQP on every row, the rows ``rows`` each raised by a slack sᵣ ≤ ``most``ᵣ weighed
    :data:`SLACK_WEIGHT`·sᵣ² (never negative in the answer: that would only tighten its
    row). Variables: the step, then the slacks; the multipliers returned are the rows'."""
    n, k, m = len(problem.target), len(rows), len(problem.h)
    W = np.array(metric)
    H = np.zeros((n + k, n + k))
    H[:n, :n] = W
    H[range(n, n + k), range(n, n + k)] = SLACK_WEIGHT
    f = np.zeros(n + k)
    f[:n] = -np.dot(W, problem.target)
    G = np.zeros((m + k, n + k))
    G[:m, :n] = problem.G
    G[list(rows), range(n, n + k)] = -1.0
    G[range(m, m + k), range(n, n + k)] = 1.0
    h = np.concatenate([problem.h, most])
    x, _, exitflag, info = daqp.solve(H, f, G, h, _no_lower(len(h)), primal_tol=PRIMAL_TOL)
    # (the slacks' weight puts DAQP's own test of the rows off: they are checked here)
    if exitflag < 1 or np.max(G @ x - h) > SLACK_TOL:
        return None, np.zeros(m)
    return tuple(np.asarray(x[:n], dtype=float).tolist()), np.asarray(info["lam"][:m])


_LOWER: dict[int, np.ndarray] = {}


def _no_lower(m: int) -> np.ndarray:
    """No lower bounds on m rows (shared: DAQP does not write its inputs)."""
    lower = _LOWER.get(m)
    if lower is None:
        lower = _LOWER[m] = np.full(m, _NO_LOWER)
    return lower


def _rows(mask: Sequence[bool] | np.ndarray) -> list[int]:
    return [r for r, on in enumerate(list(mask)) if on]


def _names(problem: Problem, rows: Sequence[int]) -> tuple[str, ...]:
    """The keys of the rows ``rows`` (in row order), each once."""
    keys = problem.keys
    return tuple(dict.fromkeys([keys[r] for r in rows]))
