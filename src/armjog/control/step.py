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

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from armjog.control.limits.limit import Array, Limit, StepContext

#: μ = (NULL_WEIGHT · reach)² (m²): the weight of joint motion the tip does not see.
NULL_WEIGHT = 1e-3


@dataclass(frozen=True)
class Problem:
    """One tick's step problem (see the module). Rows ``G·Δq ≤ h``; ``keys[i]`` names
    row i's limit, ``owner[i]`` is the index of the limit that made it, and ``hard[i]``
    says whether the solve may give it up."""

    target: Array
    W: Array
    G: Array
    h: Array
    keys: tuple[str, ...]
    owner: np.ndarray
    hard: np.ndarray

    def with_h(self, h: Array) -> Problem:
        """The same problem with other bounds."""
        return Problem(self.target, self.W, self.G, h, self.keys, self.owner, self.hard)


def metric(ctx: StepContext, task_rows: Sequence[int], scale: Array) -> Array:
    """W = JₜᵀJₜ + μ·I for the task rows ``task_rows`` (each scaled by ``scale``)."""
    jt = ctx.jac[list(task_rows)] * scale[:, None]
    w = np.dot(jt.T, jt)
    w += _null_weight(len(ctx.q), ctx.model.reach)
    return w


@functools.lru_cache(maxsize=16)
def _null_weight(n: int, reach: float) -> Array:
    """μ·I (n × n), read-only."""
    mu = np.eye(n) * (NULL_WEIGHT * reach) ** 2
    mu.flags.writeable = False
    return mu


def build(ctx: StepContext, target: Array, W: Array, limits: Sequence[Limit]) -> Problem:
    """Gather every limit's rows for the step from ``ctx.q`` toward ``ctx.q + target``."""
    gs: list[Array] = []
    hs: list[Array] = []
    keys: tuple[str, ...] = ()
    owner: list[int] = []
    hard: list[bool] = []
    for i, limit in enumerate(limits):
        c = limit.constraint(ctx)
        if c is None:
            continue
        gs.append(c.G)
        hs.append(c.h)
        keys += c.keys
        m = len(c.keys)
        owner += [i] * m
        hard += [limit.hard] * m
    if not gs:
        n = len(ctx.q)
        return Problem(target, W, np.zeros((0, n)), np.zeros(0), (), _EMPTY_INT, _EMPTY_BOOL)
    return Problem(
        target,
        W,
        np.concatenate(gs),
        np.concatenate(hs),
        keys,
        np.array(owner),
        np.array(hard),
    )


_EMPTY_INT = np.zeros(0, dtype=int)
_EMPTY_BOOL = np.zeros(0, dtype=bool)
