r"""The picture of the workspace the page draws: where the tip may go, and where it is
near a singularity.

Built on the arm's model and the very limit objects the controller enforces
(:func:`~armjog.control.settings.jog_settings`): a point is allowed when the model
reaches it and, on one of the two elbow branches, the pose the model's inverse
kinematics gives (each angle shifted by whole turns into its joint's range where that
fits) is within every limit (:meth:`~armjog.control.limits.Limit.excess` ≤ 0).

The reachable region is sampled on a grid — over the bounding box of the reach, the
floor and the box for a planar arm (x, y); in the arm's own vertical plane at the start
pose's yaw and pitch for a cylindrical one (u, the signed distance out from the yaw
axis, and z: the tool point at R(ψ)·(u, d) + z, d its lateral offset) — and goes to
the client as a bitmask (row-major from the bottom row, bit 7 of each byte first),
base64-encoded.

A cylindrical arm's plane region is where the tool point may be with the base's yaw
held (u ≥ 0 in front of the yaw axis, u < 0 reaching over it), within every limit but
the box: each of those is the same about the yaw axis, so the region is the same plane
region at any yaw the arm turns to (the page turns it with the arm). The box does not
turn with the arm: the page draws it on its own.

Near-singular poses are where the manipulability |sin d| (d the pair's link angle) is
below the singular band b. r² = ℓ1² + ℓ2² + 2ℓ1ℓ2 cos d for the pair's end at r from the
shoulder, so |sin d| < b is two rings about the shoulder: r² > ℓ1² + ℓ2² +
2ℓ1ℓ2·√(1 − b²) (stretched out) and r² < ℓ1² + ℓ2² − 2ℓ1ℓ2·√(1 − b²) (folded back).
"""

from __future__ import annotations

import base64
import math
from dataclasses import replace
from typing import Any

import numpy as np

from armjog.config import ArmConfig
from armjog.control.limits import Box
from armjog.control.settings import JogSettings, jog_settings
from armjog.moves.reach import allowed, allowed_many  # noqa: F401 (allowed: re-exported)

#: Cells along the longer side of the grid (a planar arm's; a spatial arm's plane has
#: :data:`PLANE_CELLS`).
GRID_CELLS = 256
PLANE_CELLS = 96


def singular_rings(config: ArmConfig) -> list[tuple[float, float]]:
    """The (inner, outer) radii, m, of the two rings where |sin d| < band: about the
    base for a planar arm; about the shoulder, for the pair's end, for a spatial one."""
    l1, l2, band = config.l1, config.l2, config.singular_band
    c = math.sqrt(1.0 - band * band)
    r_outer_band = math.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * c)
    r_inner_band = math.sqrt(max(0.0, l1 * l1 + l2 * l2 - 2.0 * l1 * l2 * c))
    return [(abs(l1 - l2), r_inner_band), (r_outer_band, l1 + l2)]


def _tool_extent(config: ArmConfig) -> float:
    g = config.spatial
    if g is None:
        return 0.0
    if g.tool == "wrist":
        return float(g.tool_length or 0.0) + abs(g.tool_lateral)
    return math.hypot(g.tool_radial, g.tool_height) + abs(g.tool_lateral)


def region_bounds(config: ArmConfig, with_box: bool = True) -> tuple[float, ...]:
    """The tip's bounding box, m: (x_min, x_max, y_min, y_max) for a planar arm — the
    reach square cut by the floor and the box — and (x_min, x_max, y_min, y_max, z_min,
    z_max) for a spatial one (the reach about the shoulder, swept round the yaw axis,
    with the tool's extent, cut by the floor and, ``with_box``, the box)."""
    reach = config.l1 + config.l2
    g = config.spatial
    box = config.box if with_box or g is None else None
    if g is None:
        x0, x1, y0, y1 = -reach, reach, -reach, reach
        if config.floor is not None:
            y0 = max(y0, config.floor)
        if box is not None:
            x0, x1 = max(x0, box.x_min), min(x1, box.x_max)
            y0, y1 = max(y0, box.y_min), min(y1, box.y_max)
        if x1 <= x0 or y1 <= y0:  # nothing allowed: keep a sliver so the grid is valid
            x1, y1 = max(x1, x0 + 1e-3), max(y1, y0 + 1e-3)
        return x0, x1, y0, y1
    extent = reach + _tool_extent(config)
    r = abs(g.shoulder_radial) + extent
    bounds = [[-r, r], [-r, r], [g.shoulder_height - extent, g.shoulder_height + extent]]
    if config.floor is not None:
        bounds[2][0] = max(bounds[2][0], config.floor)
    if box is not None:
        sides = [(box.x_min, box.x_max), (box.y_min, box.y_max), (box.z_min, box.z_max)]
        for b, (lo, hi) in zip(bounds, sides, strict=True):
            if lo is not None:
                b[0] = max(b[0], lo)
            if hi is not None:
                b[1] = min(b[1], hi)
    for b in bounds:
        b[1] = max(b[1], b[0] + 1e-3)
    return tuple(v for b in bounds for v in b)


def _bits(mask: list[bool]) -> str:
    bits = bytearray((len(mask) + 7) // 8)
    for k, on in enumerate(mask):
        if on:
            bits[k >> 3] |= 0x80 >> (k & 7)
    return base64.b64encode(bytes(bits)).decode("ascii")


def plane_settings(config: ArmConfig) -> JogSettings:
    """The limits a cylindrical arm's plane region is checked against: the arm's own,
    but the box (see the module)."""
    settings = jog_settings(config)
    return replace(settings, limits=tuple(x for x in settings.limits if not isinstance(x, Box)))


def reachable_grid(
    config: ArmConfig, cells: int | None = None, pitch: float | None = None
) -> dict[str, Any]:
    """The reachable region as a bitmask grid, for JSON; a wrist arm's plane at the
    tool's ``pitch`` (rad; None: the start pose's).

    Returns:
        ``{"x_min", "y_min", "cell" (m), "cols", "rows", "bits" (base64)}``; for a
        spatial arm the grid's axes are u (signed, out from the yaw axis in the arm's
        plane) and z, with ``"axes": ["u", "z"]``, ``"yaw"`` (rad: the start pose's yaw
        joint, the plane sampled), ``"lateral"`` (m: the tool point's offset d from the
        plane through the yaw axis) and ``"pitch"`` (rad, with a wrist: the pitch held).
    """
    model = jog_settings(config).model
    if config.spatial is None:
        settings = jog_settings(config)
        x0, x1, y0, y1 = region_bounds(config)
        n = cells or GRID_CELLS
    else:
        settings = plane_settings(config)
        b = region_bounds(config, with_box=False)
        r = max(abs(b[0]), abs(b[1]), abs(b[2]), abs(b[3]))
        x0, x1, y0, y1 = -r, r, b[4], b[5]
        n = cells or PLANE_CELLS
    cell = max(x1 - x0, y1 - y0) / n
    cols = max(1, math.ceil((x1 - x0) / cell - 1e-9))
    rows = max(1, math.ceil((y1 - y0) / cell - 1e-9))
    gu, gv = np.meshgrid(x0 + (np.arange(cols) + 0.5) * cell, y0 + (np.arange(rows) + 0.5) * cell)
    u, v = gu.ravel(), gv.ravel()
    extra: dict[str, Any] = {}
    if config.spatial is None:
        mask = allowed_many(settings, np.stack((u, v), axis=-1))
    else:
        points, side, extra = _plane_points(config, model, u, v, pitch)
        mask = allowed_many(settings, points, side)
    return {
        "x_min": x0,
        "y_min": y0,
        "cell": cell,
        "cols": cols,
        "rows": rows,
        "bits": _bits(mask.tolist()),
        **extra,
    }


def _plane_points(
    config: ArmConfig, model: Any, u: np.ndarray, z: np.ndarray, pitch: float | None
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """The task points of plane points (u, z) at the start pose's yaw and pitch (or
    ``pitch``), the side of the yaw axis each is reached from, and the grid's words on
    the plane."""
    q0 = np.array([config.start.get(name, 0.0) for name in model.joint_names])
    yaw = float(q0[0])
    d = model.tool_lateral
    c, s = math.cos(yaw), math.sin(yaw)
    cols = [u * c - d * s, u * s + d * c, z]
    extra: dict[str, Any] = {"axes": ["u", "z"], "yaw": yaw, "lateral": d}
    if model.has_wrist:
        pitch = float(model.forward(q0)[3]) if pitch is None else pitch
        cols.append(np.full(len(u), pitch))
        extra["pitch"] = pitch
    return np.stack(cols, axis=-1), np.where(u < 0.0, -1.0, 1.0), extra


def plane_point(grid: dict[str, Any], u: float, z: float, yaw: float | None = None) -> np.ndarray:
    """The task point of a spatial grid's plane point (u, z), at the grid's yaw (or
    ``yaw``) and pitch."""
    psi = grid["yaw"] if yaw is None else yaw
    c, s, d = math.cos(psi), math.sin(psi), grid["lateral"]
    p = (u * c - d * s, u * s + d * c, z)
    return np.array(p + ((grid["pitch"],) if "pitch" in grid else ()))


def workspace_picture(config: ArmConfig) -> dict[str, Any]:
    """Everything the page needs to draw the workspace, beyond ``config.to_dict()``."""
    names = ("x_min", "x_max", "y_min", "y_max", "z_min", "z_max")
    return {
        "bounds": dict(zip(names, region_bounds(config), strict=False)),
        "reach": config.l1 + config.l2,
        "inner_reach": abs(config.l1 - config.l2),
        "singular_rings": [list(ring) for ring in singular_rings(config)],
        "grid": reachable_grid(config),
    }
