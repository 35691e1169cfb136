r"""Solve one tick's :class:`~armjog.control.step.Problem`.

When the target step keeps every row it is the answer, exactly (the closed form: the
exact inverse kinematics of the reference, no solver). Otherwise the small QP goes to
DAQP, a dual active-set solver for dense problems of this size; if the hard rows and
the soft ones (accelerations) cannot all hold, it is solved again with the hard rows
alone, and the result says so (``relaxed``). The rows at their bounds in the answer
(non-zero multipliers) are the active limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import daqp
import numpy as np

from armjog.control.limits.limit import Array
from armjog.control.step import Problem

#: A row holds when G·Δq ≤ h + ROW_TOL (rad or m per tick).
ROW_TOL = 1e-13

#: DAQP's tolerance on the rows, rad or m per tick.
PRIMAL_TOL = 1e-12

_NO_LOWER = -1e30


@dataclass(frozen=True)
class Solution:
    """The step to take, rad; the keys of the rows active in it (in row order, each
    once); whether the soft rows were given up; whether a QP was solved at all."""

    step: Array
    active: tuple[str, ...]
    relaxed: bool
    solved: bool


def keeps(problem: Problem, step: Array, tol: float = ROW_TOL) -> bool:
    """Whether ``step`` keeps every row of the problem."""
    return bool((np.dot(problem.G, step) <= problem.h + tol).all())


def solve(problem: Problem) -> Solution:
    """The step closest to the target in the problem's metric that keeps its rows."""
    if keeps(problem, problem.target):
        return Solution(problem.target, (), False, False)
    step, lam = _qp(problem, None)
    relaxed = False
    if step is None:
        relaxed = True
        step, lam = _qp(problem, problem.hard)
    if step is None:  # the hard rows keep Δq = 0 feasible; only rounding gets here
        return Solution(np.zeros_like(problem.target), _names(problem, problem.hard), True, True)
    return Solution(step, _names(problem, lam > 0.0), relaxed, True)


def _qp(problem: Problem, rows: np.ndarray | None) -> tuple[Array | None, np.ndarray]:
    """DAQP on the problem's rows (``rows``: a mask of those to keep; None: all)."""
    W = problem.W
    G, h = (problem.G, problem.h) if rows is None else (problem.G[rows], problem.h[rows])
    x, _, exitflag, info = daqp.solve(
        W, -np.dot(W, problem.target), G, h, _no_lower(len(h)), primal_tol=PRIMAL_TOL
    )
    if exitflag < 1:
        return None, np.zeros(len(problem.h))
    if rows is None:
        return np.asarray(x, dtype=float), np.asarray(info["lam"])
    lam = np.zeros(len(problem.h))
    lam[np.flatnonzero(rows)] = info["lam"]
    return np.asarray(x, dtype=float), lam


_LOWER: dict[int, np.ndarray] = {}


def _no_lower(m: int) -> np.ndarray:
    """No lower bounds on m rows (shared: DAQP does not write its inputs)."""
    lower = _LOWER.get(m)
    if lower is None:
        lower = _LOWER[m] = np.full(m, _NO_LOWER)
    return lower


def _names(problem: Problem, mask: np.ndarray) -> tuple[str, ...]:
    """The keys of the rows in ``mask``, in row order, each once."""
    return tuple(dict.fromkeys(k for k, on in zip(problem.keys, mask.tolist(), strict=True) if on))
