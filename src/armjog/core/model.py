r"""The arm-model interface the middle layers work through.

A model owns the arm's joint structure. The controller, the limits and the move planner
see the joints only as a vector ``q`` (rad, in the order of :attr:`ArmModel.joint_names`)
and the tool only as a task point ``p`` (the task coordinates named by
:attr:`ArmModel.task_names`: ``("x", "y")`` for the planar pair, ``("x", "y", "z")`` or
``("x", "y", "z", "pitch")`` for a spatial arm; metres and radians). Nothing outside a
model indexes joints by position or names them.

Every model gives, in closed form:

- ``forward(q) -> p``: the task point of the pose;
- ``jacobian(q) -> J``: ∂p/∂q, shape (len(task_names), len(joint_names));
- ``inverse(p, branch, near) -> q``: the exact inverse kinematics of ``p`` on an elbow
  branch, each angle unwrapped to lie closest to ``near`` (``p`` must be reachable:
  callers bring it into :meth:`ArmModel.project_reach` first);
- ``branch(q)``: the elbow branch of a pose, +1 or −1 (the sign of sin(β_abs − α) of
  the in-plane pair), or 0 within ``BRANCH_EPS`` of a straight or folded pose, where the
  branch is not defined by the pose and the caller's preference decides;
- ``preferred_branch(p, preference)``: the branch that puts the elbow on the side
  ``"up"`` or ``"down"`` named by the arm file, for a task point ``p``;
- ``rates(q, v) -> (q̇, banded)``: the core's velocity map — the exact inverse of the
  Jacobian, selectively damped within the singular bands — and whether q is in a band;
- ``singularity(q)``: |sin(β_abs − α)|, 0 at the straight and folded poses;
- ``project_reach(p) -> p``: the nearest point of the reachable set (the annulus of the
  pair, in the arm's plane);
- ``l1``, ``l2``: the in-plane pair's link lengths (m), and ``pair_angle``: the
  coefficients c with d = β_abs − α = c·q, the angle between the links;
- ``forward_floats``, ``jacobian_floats`` (by rows), ``inverse_floats``,
  ``project_reach_floats`` and ``rates_floats``: the same maps on plain floats (tuples
  in, tuples out), for the controller's tick, where a tiny numpy array costs more than
  the arithmetic; ``rates_banded(q, v)``: the flag ``rates_floats`` gives, where a
  model can say it without the rates; ``branch`` and ``singularity`` take either;
- ``tip_axes``: the indices of the tool point's Cartesian coordinates in ``p`` (x, y
  for the planar arm, x, y, z for a spatial one), and ``up_axis``: the index of the
  vertical one (the floor's coordinate).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

#: |sin(β_abs − α)| below which a pose's elbow branch is taken from the preference.
BRANCH_EPS = 1e-6

Vector = NDArray[np.float64]

#: A pose or task point as plain floats, or as an array.
Floats = Sequence[float] | Vector


class ArmModel(Protocol):
    """What the controller, the limits and the planner need of an arm (see the module)."""

    joint_names: tuple[str, ...]
    task_names: tuple[str, ...]
    tip_axes: tuple[int, ...]
    up_axis: int
    reach: float
    inner_reach: float
    l1: float
    l2: float
    pair_angle: Vector

    def forward(self, q: Vector) -> Vector: ...

    def jacobian(self, q: Vector) -> NDArray[np.float64]: ...

    def inverse(self, p: Vector, branch: float, near: Vector) -> Vector: ...

    def branch(self, q: Floats) -> float: ...

    def preferred_branch(self, p: Floats, preference: str) -> float: ...

    def singularity(self, q: Floats) -> float: ...

    def rates(self, q: Vector, v: Vector) -> tuple[Vector, bool]: ...

    def project_reach(self, p: Vector) -> Vector: ...

    def forward_floats(self, q: Sequence[float]) -> tuple[float, ...]: ...

    def jacobian_floats(self, q: Sequence[float]) -> tuple[tuple[float, ...], ...]: ...

    def inverse_floats(
        self, p: Sequence[float], branch: float, near: Sequence[float]
    ) -> tuple[float, ...]: ...

    def project_reach_floats(self, p: Sequence[float]) -> tuple[float, ...]: ...

    def rates_floats(
        self, q: Sequence[float], v: Sequence[float]
    ) -> tuple[tuple[float, ...], bool]: ...

    def rates_banded(self, q: Sequence[float], v: Sequence[float]) -> bool: ...
