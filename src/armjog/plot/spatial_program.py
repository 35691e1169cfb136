"""A cylindrical arm's program: the planned tool path in 3D, from above and in the arm's
plane, coloured by the planned tip speed, on the workspace."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from armjog.config import ArmConfig
from armjog.moves.program import ProgramPlan
from armjog.plot._mpl import check_output, pyplot, save
from armjog.plot.spatial import (
    arm_points,
    draw_arm_plane,
    draw_arm_top,
    draw_side,
    draw_top,
    plane_region,
    spatial_of,
    start_q,
    top_region,
)
from armjog.plot.spatial_log import _equal_3d, draw_ground

#: Line segments drawn per rest-to-rest run.
MAX_SEGMENTS = 150


def program_figure(plan: ProgramPlan, config: ArmConfig, *, resolution: int = 220) -> Any:
    """The figure of :func:`plot_spatial_program`, not saved."""
    plt = pyplot()
    from matplotlib.collections import LineCollection
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    model, lim = spatial_of(config)
    q0 = start_q(config, model)
    fig = plt.figure(figsize=(16.0, 6.4))
    gs = fig.add_gridspec(1, 3, width_ratios=(1.25, 1.0, 1.0), wspace=0.22, left=0.03, right=0.97)
    ax_3 = fig.add_subplot(gs[0], projection="3d", label="3d")
    ax_t = fig.add_subplot(gs[1], label="top")
    ax_p = fig.add_subplot(gs[2], label="side")
    pitch = float(model.forward(q0)[3]) if model.has_wrist else 0.0
    plane = plane_region(model, lim, pitch, resolution)
    draw_top(
        ax_t,
        model,
        lim,
        top_region(model, lim, plane, resolution),
        alpha=0.35,
        legend=False,
        colorbar=False,
    )
    draw_side(ax_p, model, lim, plane, alpha=0.35, legend=False, colorbar=False)
    plans = [p for p in plan.plans() if p.runs]
    v_max = max([float(np.max(p.speeds())) for p in plans] + [1e-9])
    norm = plt.Normalize(0.0, v_max)
    drawn: list[np.ndarray] = []
    k = 0
    for p in plans:
        for run in p.runs:
            if run.kind == "dwell":
                continue
            xyz = np.asarray(run.xy, dtype=float)
            u = np.asarray(model.radial(np.asarray(run.joints, dtype=float)))
            every = max(1, len(xyz) // MAX_SEGMENTS)
            keep = np.unique(np.r_[np.arange(0, len(xyz), every), len(xyz) - 1])
            speeds = run.profile.speeds_at_samples()[keep]
            colour = 0.5 * (speeds[:-1] + speeds[1:])
            pts = xyz[keep]
            lc3 = Line3DCollection(
                np.stack([pts[:-1], pts[1:]], axis=1), cmap="plasma", norm=norm, linewidths=2.5
            )
            lc3.set_array(colour)
            ax_3.add_collection3d(lc3)
            ax_3.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], lw=0.0, gid=f"run-{k}")
            for ax, (a, b) in ((ax_t, (pts[:, 0], pts[:, 1])), (ax_p, (u[keep], pts[:, 2]))):
                seg = np.stack([np.stack([a[:-1], b[:-1]], -1), np.stack([a[1:], b[1:]], -1)], 1)
                lc = LineCollection(
                    list(seg), cmap="plasma", norm=norm, linewidths=3.0, capstyle="round", zorder=8
                )
                lc.set_array(colour)
                ax.add_collection(lc)
            ax_t.plot(xyz[:, 0], xyz[:, 1], lw=0.0, gid=f"run-top-{k}")
            ax_p.plot(u, xyz[:, 2], lw=0.0, gid=f"run-side-{k}")
            if run.kind == "joint":  # marked by white dashes along it
                dash = {"color": "white", "lw": 1.1, "ls": (0, (3, 3)), "zorder": 9}
                ax_t.plot(xyz[:, 0], xyz[:, 1], **dash)
                ax_p.plot(u, xyz[:, 2], **dash)
                ax_3.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], color="0.3", lw=0.8, ls=":")
            drawn.append(xyz)
            k += 1
    # Step numbers where each step ends; steps ending within 2% of the reach share one.
    labels: list[tuple[np.ndarray, list[str]]] = []
    for ps in plan.steps:
        if ps.plan is None:
            continue
        end = np.asarray(ps.plan.end_point[:3], dtype=float)
        for at, numbers in labels:
            if np.linalg.norm(at - end) < 0.02 * model.reach:
                numbers.append(str(ps.step.index))
                break
        else:
            labels.append((end, [str(ps.step.index)]))
    box = {"boxstyle": "round,pad=0.2", "fc": "white", "alpha": 0.8, "lw": 0.5}
    for at, numbers in labels:
        text = ", ".join(numbers)
        ax_3.text(*at, text, fontsize=8, zorder=10, bbox=box)
        ax_t.annotate(
            text,
            (at[0], at[1]),
            xytext=(6, 6),
            textcoords="offset points",
            fontsize=8,
            zorder=10,
            bbox=box,
        )
        ax_t.plot(at[0], at[1], "o", color="white", mec="black", ms=4, zorder=9)
    for ps in plan.steps:  # where the program waits or works the gripper
        if ps.step.kind in ("wait_s", "gripper") and ps.item.duration_s > 0:
            at = np.asarray(ps.item.point_at(0.0)[:3], dtype=float)
            marker = "D" if ps.step.kind == "gripper" else "s"
            ax_t.plot(at[0], at[1], marker, color="#17becf", mec="black", ms=7, zorder=11)
            ax_3.scatter(
                *at, marker=marker, color="#17becf", edgecolors="black", s=40, depthshade=False
            )
    arm = arm_points(model, q0)
    ax_3.plot(arm[:, 0], arm[:, 1], arm[:, 2], color="black", lw=3.0, solid_capstyle="round")
    draw_arm_top(ax_t, model, q0, alpha=0.8)
    draw_arm_plane(ax_p, model, q0, alpha=0.8)
    ground = lim.floor if lim.floor is not None else 0.0
    draw_ground(ax_3, model, lim, ground)
    shown = np.concatenate([*drawn, arm]) if drawn else arm
    _equal_3d(ax_3, shown, ground)
    ax_3.view_init(elev=26, azim=-60)
    sm = plt.cm.ScalarMappable(norm=norm, cmap="plasma")
    cb = plt.colorbar(sm, ax=ax_p, fraction=0.046, pad=0.04)
    cb.set_label("planned tip speed (m/s)")
    handles = [
        plt.Line2D([], [], color="0.2", lw=3),
        (
            plt.Line2D([], [], color="0.2", lw=3),
            plt.Line2D([], [], color="white", lw=1.1, ls=(0, (3, 3))),
        ),
        plt.Line2D([], [], marker="s", color="#17becf", mec="black", ls=""),
        plt.Line2D([], [], marker="D", color="#17becf", mec="black", ls=""),
        plt.Line2D([], [], color="black", lw=3),
    ]
    names = ["Cartesian path", "through joint space", "wait", "gripper", "arm at the start"]
    ax_t.legend(
        handles,
        names,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.1),
        ncol=3,
        fontsize=7.5,
        framealpha=0.85,
    )
    ax_3.set_title("in space", fontsize=9, loc="left")
    ax_t.set_title("from above, on the workspace", fontsize=9, loc="left")
    held = f" (region at the start pitch, {math.degrees(pitch):.0f}°)" if model.has_wrist else ""
    ax_p.set_title(f"in the arm's plane{held}", fontsize=9, loc="left")
    prog = plan.program
    fig.suptitle(
        f"{prog.name or prog.source}: {len(plan.steps)} steps, {plan.duration_s:.1f} s planned "
        f"({Path(config.source).name})",
        fontsize=11,
    )
    return fig


def plot_spatial_program(plan: ProgramPlan, config: ArmConfig, output: str | Path) -> Path:
    """Draw a cylindrical arm's planned program to ``output`` (.png or .svg)."""
    path = check_output(output)
    return save(program_figure(plan, config), path)
