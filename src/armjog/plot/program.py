"""A program's planned path on the workspace, coloured by the planned tip speed."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from armjog.config import ArmConfig
from armjog.moves.program import ProgramPlan
from armjog.plot._mpl import check_output, pyplot, save
from armjog.plot.workspace import draw_arm, draw_workspace, reachable_grid, zoom_view

#: Line segments drawn per rest-to-rest run.
MAX_SEGMENTS = 150


def plot_program(plan: ProgramPlan, config: ArmConfig, output: str | Path) -> Path:
    """Draw the planned path of ``plan`` to ``output`` (.png or .svg); a cylindrical
    arm's in 3D, from above and in its plane
    (:func:`armjog.plot.spatial_program.plot_spatial_program`)."""
    path = check_output(output)
    if config.spatial is not None:
        from armjog.plot.spatial_program import plot_spatial_program

        return plot_spatial_program(plan, config, path)
    plt = pyplot()
    from matplotlib.collections import LineCollection

    fig, ax = plt.subplots(figsize=(8.0, 6.5))
    plans = plan.plans()
    pose = (config.start["alpha"], config.start["beta"])
    shown = [p.polyline() for p in plans] + [
        np.asarray([config.arm.tip(*pose), config.arm.elbow_point(pose[0]), (0.0, 0.0)])
    ]
    view = zoom_view(config, np.concatenate(shown))
    draw_workspace(
        ax, config, reachable_grid(config, 300, view), alpha=0.35, colorbar=False, legend=False
    )
    v_max = max([float(np.max(p.speeds())) for p in plans if p.runs] + [1e-9])
    norm = plt.Normalize(0.0, v_max)
    lines = None
    labels: dict[tuple[float, float], list[str]] = {}
    for ps in plan.steps:
        p = ps.plan
        if p is None:
            continue
        for run in p.runs:
            if run.kind == "dwell":
                continue
            # At most MAX_SEGMENTS per run: a segment per sample draws seams.
            every = max(1, len(run.xy) // MAX_SEGMENTS)
            keep = np.unique(np.r_[np.arange(0, len(run.xy), every), len(run.xy) - 1])
            xy = run.xy[keep]
            speeds = run.profile.speeds_at_samples()[keep]
            seg = list(np.stack([xy[:-1], xy[1:]], axis=1))
            lc = LineCollection(
                seg,
                cmap="plasma",
                norm=norm,
                linewidths=3.0,
                capstyle="round",
                zorder=8,
            )
            lc.set_array(0.5 * (speeds[:-1] + speeds[1:]))
            ax.add_collection(lc)
            lines = lc
            if run.kind == "joint":  # marked by white dashes along it
                ax.plot(xy[:, 0], xy[:, 1], color="white", lw=1.2, ls=(0, (3, 3)), zorder=9)
        # Steps ending within 2% of the reach of each other share one label.
        near = 0.02 * config.arm.reach
        key = next(
            (k for k in labels if math.hypot(k[0] - p.end_point[0], k[1] - p.end_point[1]) < near),
            (p.end_point[0], p.end_point[1]),
        )
        labels.setdefault(key, []).append(str(ps.step.index))
    for (x, y), numbers in labels.items():
        ax.annotate(
            ", ".join(numbers),
            (x, y),
            xytext=(6, 6),
            textcoords="offset points",
            fontsize=8,
            zorder=10,
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "alpha": 0.8, "lw": 0.5},
        )
        ax.plot(x, y, "o", color="white", mec="black", ms=4, zorder=9)
    for ps in plan.steps:  # where the program waits or works the gripper
        if ps.step.kind in ("wait_s", "gripper") and ps.item.duration_s > 0:
            x, y = ps.item.point_at(0.0)
            marker = "D" if ps.step.kind == "gripper" else "s"
            ax.plot(x, y, marker, color="#17becf", mec="black", ms=7, zorder=11)
    draw_arm(ax, config, pose, alpha=0.8)
    if lines is not None:
        cb = plt.colorbar(lines, ax=ax, fraction=0.046, pad=0.04)
        cb.set_label("planned tip speed (m/s)")
    handles = [
        plt.Line2D([], [], color="0.2", lw=3),
        (
            plt.Line2D([], [], color="0.2", lw=3),
            plt.Line2D([], [], color="white", lw=1.2, ls=(0, (3, 3))),
        ),
        plt.Line2D([], [], marker="s", color="#17becf", mec="black", ls=""),
        plt.Line2D([], [], marker="D", color="#17becf", mec="black", ls=""),
        plt.Line2D([], [], color="black", lw=3),
    ]
    labels_ = ["Cartesian path", "through joint space", "wait", "gripper", "arm at the start pose"]
    ax.legend(handles, labels_, loc="lower left", fontsize=7, framealpha=0.85)
    prog = plan.program
    ax.set_title(
        f"{prog.name or prog.source}: {len(plan.steps)} steps, {plan.duration_s:.1f} s planned",
        fontsize=10,
    )
    return save(fig, path)
