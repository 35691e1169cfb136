r"""The reachable workspace under every limit, coloured by manipulability.

A point (x, y) is reachable on elbow branch σ if the inverse kinematics on that branch
(the model's closed form, ``PlanarModel.inverse_many``), shifted by any whole turns of α
and β, is within every limit the controller enforces (each limit's ``excess_many``).
Manipulability depends only on the distance r from the base:

    |sin(β − α)| = √(1 − c²),   c = (r² − ℓ1² − ℓ2²) / (2 ℓ1 ℓ2),

1 where the links are perpendicular, 0 at full stretch and fully folded.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from armjog.config import ArmConfig
from armjog.control.settings import jog_settings
from armjog.moves.reach import pose_limits
from armjog.plot._mpl import branch_edges, check_output, finish_map, pyplot, save

TAU = 2.0 * math.pi


@dataclass(frozen=True)
class ReachGrid:
    """Reachability on a grid of tip positions.

    Attributes:
        x, y: Grid coordinates (1-d), m.
        branch_pos, branch_neg: Reachable on the branch sin(β − α) > 0 / < 0, shape
            (len(y), len(x)).
        manipulability: |sin(β − α)| at each point (NaN outside the annulus).
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    branch_pos: NDArray[np.bool_]
    branch_neg: NDArray[np.bool_]
    manipulability: NDArray[np.float64]

    @property
    def reachable(self) -> NDArray[np.bool_]:
        return self.branch_pos | self.branch_neg

    @property
    def extent(self) -> tuple[float, float, float, float]:
        return (float(self.x[0]), float(self.x[-1]), float(self.y[0]), float(self.y[-1]))


def view_limits(config: ArmConfig) -> tuple[float, float, float, float]:
    """x_min, x_max, y_min, y_max of a view that shows the whole reach (and the floor)."""
    r = config.arm.reach * 1.08
    y0 = -r
    if config.floor is not None:
        y0 = max(-r, config.floor - 0.15 * config.arm.reach)
    return -r, r, y0, r


def reachable_grid(
    config: ArmConfig,
    resolution: int = 400,
    view: tuple[float, float, float, float] | None = None,
) -> ReachGrid:
    """Which tip positions each elbow branch reaches, on a grid ``resolution`` points
    wide over ``view`` = (x_min, x_max, y_min, y_max) in m (default: the whole reach)."""
    x0, x1, y0, y1 = view if view is not None else view_limits(config)
    nx = int(resolution)
    ny = max(2, round(nx * (y1 - y0) / (x1 - x0)))
    xs = np.linspace(x0, x1, nx)
    ys = np.linspace(y0, y1, ny)
    gx, gy = np.meshgrid(xs, ys)
    xy = np.stack([gx.ravel(), gy.ravel()], axis=-1)
    settings = jog_settings(config)
    model = settings.model
    limits = pose_limits(settings)
    l1, l2 = config.l1, config.l2
    c = (np.sum(xy * xy, axis=1) - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    inside = np.abs(c) <= 1.0
    manip = np.where(inside, np.sqrt(np.clip(1.0 - c * c, 0.0, 1.0)), np.nan)
    masks = []
    for sign in (1.0, -1.0):
        q = model.inverse_many(xy, sign)  # type: ignore[attr-defined]
        reached = np.isfinite(q).all(axis=1)
        q = np.where(reached[:, None], q, 0.0)
        ok = np.zeros(len(xy), dtype=bool)
        for turns in itertools.product((-1, 0, 1), repeat=q.shape[1]):
            shifted = q + TAU * np.asarray(turns, dtype=float)
            good = reached.copy()
            for lim in limits:
                good &= lim.excess_many(model, shifted, xy) <= 1e-9
            ok |= good
        masks.append((ok & inside).reshape(gx.shape))
    return ReachGrid(xs, ys, masks[0], masks[1], manip.reshape(gx.shape))


def draw_workspace(
    ax: Any,
    config: ArmConfig,
    grid: ReachGrid | None = None,
    *,
    alpha: float = 1.0,
    colorbar: bool = True,
    pose: tuple[float, float] | None = None,
    legend: bool = True,
) -> Any:
    """Draw the reachable region, the limits and (optionally) the arm at ``pose``."""
    plt = pyplot()
    grid = grid or reachable_grid(config)
    shown = np.where(grid.reachable, grid.manipulability, np.nan)
    image = ax.imshow(
        shown,
        origin="lower",
        extent=grid.extent,
        cmap="viridis",
        vmin=0.0,
        vmax=1.0,
        alpha=alpha,
        interpolation="bilinear",
    )
    if colorbar:
        from mpl_toolkits.axes_grid1 import make_axes_locatable

        cax = make_axes_locatable(ax).append_axes("right", size="4%", pad=0.08)
        cb = plt.colorbar(image, cax=cax)
        cb.set_label("manipulability |sin(β − α)|")
    gx, gy = np.meshgrid(grid.x, grid.y)
    handles = branch_edges(ax, grid.x, grid.y, (grid.branch_pos, grid.branch_neg), "β − α", 1.3)
    # Edges of the damping band near the singular circles.
    band = config.singular_band
    manip = np.where(np.isnan(grid.manipulability), 0.0, grid.manipulability)
    ax.contour(
        gx,
        gy,
        np.where(grid.reachable, manip, np.nan),
        levels=[band],
        colors="#ff7f0e",
        linewidths=1.4,
        linestyles=":",
    )
    handles.append(
        plt.Line2D([], [], color="#ff7f0e", linestyle=":", label=f"damping band |sin| = {band:g}")
    )
    th = np.linspace(0.0, TAU, 361)
    for r in (config.arm.reach, config.arm.inner_reach):
        if r > 0:
            ax.plot(r * np.cos(th), r * np.sin(th), color="0.6", lw=0.7, ls="--", zorder=1)
    x0, x1, y0, y1 = grid.extent
    if config.floor is not None:
        ax.axhspan(y0, config.floor, color="#8c6d31", alpha=0.25, lw=0)
        ax.axhline(config.floor, color="#8c6d31", lw=1.2)
        handles.append(plt.Line2D([], [], color="#8c6d31", label="floor"))
    if config.box is not None:
        b = config.box
        ax.add_patch(
            plt.Rectangle(
                (b.x_min, b.y_min),
                b.x_max - b.x_min,
                b.y_max - b.y_min,
                fill=False,
                ec="#d62728",
                lw=1.2,
                ls="-.",
            )
        )
        handles.append(plt.Line2D([], [], color="#d62728", ls="-.", label="box"))
    if pose is not None:
        draw_arm(ax, config, pose)
        handles.append(plt.Line2D([], [], color="black", lw=3, label="arm at the start pose"))
    ax.plot([0], [0], "ko", ms=6, zorder=5)
    finish_map(ax, (x0, x1, y0, y1), ("x (m)", "y (m)"), handles, legend, below=-0.13)
    return image


def draw_arm(ax: Any, config: ArmConfig, pose: tuple[float, float], **style: Any) -> list[Any]:
    """The two links at ``pose`` (rad), as a thick polyline base–elbow–tip."""
    arm = config.arm
    ex, ey = arm.elbow_point(pose[0])
    tx, ty = arm.tip(pose[0], pose[1])
    kw = {"color": "black", "lw": 3.0, "solid_capstyle": "round", "zorder": 6}
    kw.update(style)
    lines = ax.plot([0.0, ex, tx], [0.0, ey, ty], **kw)
    lines += ax.plot([ex], [ey], "o", color="white", mec="black", ms=5, zorder=7)
    return list(lines)


def plot_workspace(config: ArmConfig, output: str | Path, *, resolution: int = 400) -> Path:
    """Draw the workspace of ``config`` to ``output`` (.png or .svg); a cylindrical
    arm's as :func:`armjog.plot.spatial.plot_spatial_workspace` draws it."""
    path = check_output(output)
    if config.spatial is not None:
        from armjog.plot.spatial import plot_spatial_workspace

        return plot_spatial_workspace(config, path, resolution=resolution)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 6.0))
    draw_workspace(
        ax,
        config,
        reachable_grid(config, resolution),
        pose=(config.start["alpha"], config.start["beta"]),
    )
    ax.set_title(
        f"Reachable workspace — l1 = {config.l1:g} m, l2 = {config.l2:g} m, "
        f"{config.elbow} elbow\n{Path(config.source).name}",
        fontsize=10,
    )
    return save(fig, path)


def zoom_view(
    config: ArmConfig, xy: NDArray[np.float64], margin: float = 0.62
) -> tuple[float, float, float, float]:
    """A square view around the points ``xy`` (m), at least 30% of the reach across."""
    span = max(float(np.ptp(xy[:, 0])), float(np.ptp(xy[:, 1])), 0.3 * config.arm.reach)
    cx, cy = (xy.max(axis=0) + xy.min(axis=0)) / 2
    half = margin * span
    return cx - half, cx + half, cy - half, cy + half
