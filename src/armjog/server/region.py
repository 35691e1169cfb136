r"""The picture of the workspace the page draws: where the tip may go, and where it is
near a singularity.

The reachable region is sampled on a grid over the bounding box of the annulus, the
floor and the box: a cell is allowed when its centre passes the Cartesian limits and
one of the two elbow branches puts it there within the joint and link-angle limits
(checked by :class:`~armjog.control.workspace.Workspace`, the pose checks of the
limits the controller uses in :mod:`armjog.control.limits`).
The grid goes to the client as a bitmask (row-major from the bottom row, bit 7 of each
byte first), base64-encoded.

Near-singular poses are where the manipulability |sin(β_abs − α)| is below the
singular band b. With d = β_abs − α, r² = ℓ1² + ℓ2² + 2ℓ1ℓ2 cos d, so |sin d| < b is
two rings about the base: r² > ℓ1² + ℓ2² + 2ℓ1ℓ2·√(1 − b²) (stretched out) and
r² < ℓ1² + ℓ2² − 2ℓ1ℓ2·√(1 − b²) (folded back).
"""

from __future__ import annotations

import base64
import math
from typing import Any

from armjog.config import ArmConfig
from armjog.control.workspace import Workspace

#: Cells along the longer side of the grid.
GRID_CELLS = 256


def singular_rings(config: ArmConfig) -> list[tuple[float, float]]:
    """The (inner, outer) radii, m, of the two rings where |sin(β_abs − α)| < band."""
    l1, l2, band = config.l1, config.l2, config.singular_band
    c = math.sqrt(1.0 - band * band)
    r_outer_band = math.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * c)
    r_inner_band = math.sqrt(max(0.0, l1 * l1 + l2 * l2 - 2.0 * l1 * l2 * c))
    return [(abs(l1 - l2), r_inner_band), (r_outer_band, l1 + l2)]


def region_bounds(config: ArmConfig) -> tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max), m: the reach square cut by the floor and the box."""
    reach = config.l1 + config.l2
    x0, x1, y0, y1 = -reach, reach, -reach, reach
    if config.floor is not None:
        y0 = max(y0, config.floor)
    if config.box is not None:
        x0, x1 = max(x0, config.box.x_min), min(x1, config.box.x_max)
        y0, y1 = max(y0, config.box.y_min), min(y1, config.box.y_max)
    if x1 <= x0 or y1 <= y0:  # nothing allowed: keep a sliver so the grid is valid
        x1, y1 = max(x1, x0 + 1e-3), max(y1, y0 + 1e-3)
    return x0, x1, y0, y1


def allowed(ws: Workspace, x: float, y: float) -> bool:
    """Whether the tip may be at (x, y) on some elbow branch."""
    r = math.hypot(x, y)
    if r > ws.r_max or r < ws.r_min or ws.tip_violation(x, y) is not None:
        return False
    near = (0.5 * (ws.a_lo + ws.a_hi), 0.5 * (ws.b_lo + ws.b_hi))
    for sign in (1.0, -1.0):
        a, b = ws.solve(x, y, sign, near)
        if ws.joint_violation(a, b) is None:
            return True
    return False


def reachable_grid(config: ArmConfig, cells: int = GRID_CELLS) -> dict[str, Any]:
    """The reachable region as a bitmask grid, for JSON.

    Returns:
        ``{"x_min", "y_min", "cell" (m), "cols", "rows", "bits" (base64)}``.
    """
    ws = Workspace(config)
    x0, x1, y0, y1 = region_bounds(config)
    cell = max(x1 - x0, y1 - y0) / cells
    cols = max(1, math.ceil((x1 - x0) / cell - 1e-9))
    rows = max(1, math.ceil((y1 - y0) / cell - 1e-9))
    bits = bytearray((cols * rows + 7) // 8)
    for j in range(rows):
        y = y0 + (j + 0.5) * cell
        for i in range(cols):
            if allowed(ws, x0 + (i + 0.5) * cell, y):
                k = j * cols + i
                bits[k >> 3] |= 0x80 >> (k & 7)
    return {
        "x_min": x0,
        "y_min": y0,
        "cell": cell,
        "cols": cols,
        "rows": rows,
        "bits": base64.b64encode(bytes(bits)).decode("ascii"),
    }


def workspace_picture(config: ArmConfig) -> dict[str, Any]:
    """Everything the page needs to draw the workspace, beyond ``config.to_dict()``."""
    return {
        "bounds": dict(
            zip(("x_min", "x_max", "y_min", "y_max"), region_bounds(config), strict=True)
        ),
        "reach": config.l1 + config.l2,
        "inner_reach": abs(config.l1 - config.l2),
        "singular_rings": [list(ring) for ring in singular_rings(config)],
        "grid": reachable_grid(config),
    }
