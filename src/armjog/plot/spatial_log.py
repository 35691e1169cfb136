"""A cylindrical arm's telemetry log as pictures: every joint over time, and the tool
point's path in 3D, from above and in the arm's plane; and as an animated GIF in 3D."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from armjog.config import ArmConfig
from armjog.core.spatial import CylindricalArm
from armjog.errors import InputError, MissingExtraError
from armjog.moves.telemetry import Telemetry
from armjog.plot._mpl import STATUS_COLOURS, check_output, pyplot, save
from armjog.plot.spatial import (
    BOX,
    FLOOR,
    KEEP_OUT,
    YAW,
    SpatialLimits,
    arm_points,
    draw_side,
    draw_top,
    plane_region,
    spatial_of,
    top_region,
)

#: Most frames in one GIF of a cylindrical arm (each 3D frame is drawn whole).
MAX_FRAMES_3D = 200


def _column(log: Telemetry, key: str) -> NDArray[np.float64] | None:
    """A column of the log if every record has it, else None."""
    col = log.columns.get(key)
    if col is None or not np.isfinite(col).all():
        return None
    return col


def check_kind(log: Telemetry, config: ArmConfig) -> None:
    """Refuse a log of one kind of arm drawn on the other (the z key tells them apart)."""
    z = log.columns.get("z")
    has_z = z is not None and bool(np.isfinite(z).any())
    if config.spatial is not None and not has_z:
        raise InputError(
            f"{log.source}: its records have no z, so a planar arm wrote it, but "
            f"{config.source} is a cylindrical arm: give the arm file that wrote the log "
            "(--config)",
            "config",
        )
    if config.spatial is None and has_z:
        raise InputError(
            f"{log.source}: its records have z, so a cylindrical arm wrote it, but "
            f"{config.source} is a planar arm: give the arm file that wrote the log "
            "(--config FILE)",
            "config",
        )


def log_q(log: Telemetry, model: CylindricalArm, config: ArmConfig) -> NDArray[np.float64]:
    """The model's joints per record, shape (n, len(joint_names)), rad: from ``joints``,
    else from ``yaw``, ``alpha``, ``beta`` and ``pitch``."""
    names = model.joint_names
    if all(n in log.joints and np.isfinite(log.joints[n]).all() for n in names):
        return np.stack([log.joints[n] for n in names], axis=-1)
    yaw = _column(log, "yaw")
    pitch = _column(log, "pitch")
    if yaw is None or (model.has_wrist and pitch is None):
        need = "yaw and pitch" if model.has_wrist else "yaw"
        raise InputError(
            f"{log.source}: every record needs the joints {{{', '.join(names)}}} or the keys "
            f"{need} to draw {config.source}'s arm (a log of `armjog drive --log` has them)",
            "log",
        )
    cols = [yaw, log["alpha"], log["beta"]]
    if model.has_wrist:
        assert pitch is not None
        cols.append(np.asarray(model.wrist_from_pitch(log["alpha"], log["beta"], pitch)))
    return np.stack(cols, axis=-1)


def log_points(log: Telemetry) -> NDArray[np.float64]:
    """The tool point per record, (n, 3), m: the log's x, y, z."""
    z = _column(log, "z")
    if z is None:
        raise InputError(f"{log.source}: every record needs z (m) for a cylindrical arm", "log")
    return np.stack([log["x"], log["y"], z], axis=-1)


def radial(points: NDArray[np.float64], yaw: NDArray[np.float64]) -> NDArray[np.float64]:
    """The tool point's signed distance u out from the yaw axis in the arm's plane:
    (x, y) = R(ψ)·(u, d), so u = x cos ψ + y sin ψ."""
    return points[:, 0] * np.cos(yaw) + points[:, 1] * np.sin(yaw)


def _joint_series(
    log: Telemetry, model: CylindricalArm, config: ArmConfig, q: NDArray[np.float64]
) -> list[tuple[str, NDArray[np.float64], NDArray[np.float64] | None]]:
    """(name, angle, logged rate or None) of every joint the log has, the model's first."""
    rates = {model.joint_names[1]: "alpha_rate", model.joint_names[2]: "beta_rate"}
    out = []
    for i, name in enumerate(model.joint_names):
        key = rates.get(name)
        rate = _column(log, key) if key else None
        out.append((name, q[:, i], rate))
    for name, values in log.joints.items():
        if name not in model.joint_names and name in config.joints and np.isfinite(values).any():
            out.append((name, values, None))
    return out


def _equal_3d(ax: Any, pts: NDArray[np.float64], floor: float) -> None:
    lo = np.minimum(pts.min(axis=0), [0.0, 0.0, floor])
    hi = np.maximum(pts.max(axis=0), [0.0, 0.0, floor])
    half = 0.55 * float(np.max(hi - lo))
    mid = (hi + lo) / 2
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(max(floor, mid[2] - half), mid[2] + half)
    ax.set_box_aspect((1.0, 1.0, (mid[2] + half - max(floor, mid[2] - half)) / (2 * half)))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")


def draw_ground(ax: Any, model: CylindricalArm, lim: SpatialLimits, ground: float) -> None:
    """On the ground plane: the keep-out circle, the yaw range's outer arc and its two
    rays, and the yaw axis."""
    th = np.linspace(0.0, 2 * math.pi, 121)
    if lim.keep_out is not None:
        k = lim.keep_out
        ax.plot(k * np.cos(th), k * np.sin(th), ground, color=KEEP_OUT, lw=1.0, gid="keep-out")
    lo, hi = lim.joints[lim.yaw]
    reach = model.reach + abs(model.shoulder_radial) + model.tool_length + abs(model.tool_radial)
    arc = np.linspace(lo, hi, 91) if hi - lo < 2 * math.pi else th
    ax.plot(reach * np.cos(arc), reach * np.sin(arc), ground, color=YAW, lw=0.8, ls=":")
    for a in (lo, hi):
        ax.plot(
            [0.0, reach * math.cos(a)],
            [0.0, reach * math.sin(a)],
            [ground, ground],
            color=YAW,
            lw=0.8,
            ls=":",
        )
    ax.plot(
        [0.0, 0.0], [0.0, 0.0], [ground, ground + 0.6 * model.reach], color="0.4", lw=0.8, ls="-."
    )


def log_figure(log: Telemetry, config: ArmConfig, *, resolution: int = 200) -> Any:
    """The figure of :func:`plot_spatial_log`, not saved."""
    check_kind(log, config)
    plt = pyplot()
    model, lim = spatial_of(config)
    q = log_q(log, model, config)
    pts = log_points(log)
    t = log["t"]
    fig = plt.figure(figsize=(15.0, 9.0))
    gs = fig.add_gridspec(
        2, 3, width_ratios=(1.3, 1.0, 1.0), hspace=0.25, wspace=0.25, left=0.05, right=0.97
    )
    left = gs[:, 0].subgridspec(3, 1, height_ratios=(1.0, 1.0, 0.14), hspace=0.35)
    ax_q = fig.add_subplot(left[0], label="angles")
    ax_r = fig.add_subplot(left[1], sharex=ax_q, label="rates")
    ax_s = fig.add_subplot(left[2], sharex=ax_q, label="status")
    ax_3 = fig.add_subplot(gs[0, 1], projection="3d", label="3d")
    ax_t = fig.add_subplot(gs[0, 2], label="top")
    ax_p = fig.add_subplot(gs[1, 1], label="side")
    ax_k = fig.add_subplot(gs[1, 2], label="key")

    colours = plt.get_cmap("tab10").colors
    for i, (name, angle, rate) in enumerate(_joint_series(log, model, config, q)):
        c = colours[i % len(colours)]
        ax_q.plot(t, np.degrees(angle), color=c, lw=1.3, label=name)
        j = config.joints[name]
        for limit in (j.min_rad, j.max_rad):
            ax_q.axhline(math.degrees(limit), color=c, lw=0.6, ls=":")
        if rate is None and len(t) > 1:
            rate, label = np.gradient(angle, t), f"{name} (differenced)"
        else:
            label = name
        if rate is not None and i < len(model.joint_names):
            ax_r.plot(t, np.degrees(rate), color=c, lw=1.1, label=label)
            for sgn in (1, -1):
                ax_r.axhline(sgn * math.degrees(j.max_rate), color=c, lw=0.6, ls=":")
    ax_q.set_ylabel("joint angle (deg)")
    ax_q.legend(loc="upper right", fontsize=7, ncol=2)
    ax_q.grid(alpha=0.3)
    ax_q.set_title("joint angles (dotted: limits)", fontsize=9, loc="left")
    ax_r.set_ylabel("joint rate (deg/s)")
    ax_r.legend(loc="upper right", fontsize=7, ncol=2)
    ax_r.grid(alpha=0.3)
    ax_r.set_title("joint rates (dotted: rate limits)", fontsize=9, loc="left")
    from armjog.plot.log import draw_status

    draw_status(ax_s, t, log.status)
    ax_s.set_xlabel("t (s)")
    plt.setp(ax_q.get_xticklabels(), visible=False)
    plt.setp(ax_r.get_xticklabels(), visible=False)

    ground = lim.floor if lim.floor is not None else min(0.0, float(pts[:, 2].min()))
    draw_ground(ax_3, model, lim, ground)
    ax_3.plot(pts[:, 0], pts[:, 1], pts[:, 2], color="black", lw=1.0, gid="path")
    points = ax_3.scatter(
        pts[:, 0], pts[:, 1], pts[:, 2], c=t, cmap="plasma", s=3, depthshade=False
    )
    ax_3.plot(pts[:, 0], pts[:, 1], np.full(len(pts), ground), color="0.6", lw=0.8)
    a0 = arm_points(model, q[0])
    ax_3.plot(a0[:, 0], a0[:, 1], a0[:, 2], color="0.25", lw=2.5, alpha=0.7)
    ax_3.scatter(*pts[0], color="white", edgecolors="black", s=40, depthshade=False)
    ax_3.scatter(*pts[-1], color="black", marker="s", s=30, depthshade=False)
    _equal_3d(ax_3, np.concatenate([pts, a0]), ground)
    ax_3.view_init(elev=24, azim=-58)
    ax_3.set_title("tool path (grey: its shadow, the arm at the start)", fontsize=9, loc="left")
    ax_k.axis("off")
    cax = ax_k.inset_axes((0.1, 0.86, 0.8, 0.05))
    cb = plt.colorbar(points, cax=cax, orientation="horizontal")
    cb.set_label("t (s) along the tool path (3D view)")

    pitch = float(model.pitch(*q[0, 1:4])) if model.has_wrist else 0.0
    plane = plane_region(model, lim, pitch, resolution)
    top = top_region(model, lim, plane, resolution)
    draw_top(ax_t, model, lim, top, alpha=0.4, legend=False, colorbar=False)
    ax_t.plot(pts[:, 0], pts[:, 1], color="black", lw=1.2, gid="path-top", zorder=8)
    ax_t.plot(*pts[0, :2], "o", color="white", mec="black", ms=6, zorder=9)
    ax_t.plot(*pts[-1, :2], "s", color="black", ms=5, zorder=9)
    ax_t.set_title("from above, on the workspace", fontsize=9, loc="left")
    u = radial(pts, q[:, 0])
    draw_side(ax_p, model, lim, plane, alpha=0.4, legend=False, colorbar=False)
    ax_p.plot(u, pts[:, 2], color="black", lw=1.2, gid="path-side", zorder=8)
    ax_p.plot(u[0], pts[0, 2], "o", color="white", mec="black", ms=6, zorder=9)
    ax_p.plot(u[-1], pts[-1, 2], "s", color="black", ms=5, zorder=9)
    held = f" (region at the first pitch, {math.degrees(pitch):.0f}°)" if model.has_wrist else ""
    ax_p.set_title(f"in the arm's plane{held}", fontsize=9, loc="left")
    handles = [
        plt.Line2D([], [], color="black", lw=1.2, label="tool path (the log's x, y, z)"),
        plt.Line2D([], [], marker="o", color="white", mec="black", ls="", label="start"),
        plt.Line2D([], [], marker="s", color="black", ls="", label="end"),
        plt.Line2D([], [], color="0.25", lw=2.5, label="arm at the first record"),
        plt.Rectangle(
            (0, 0),
            1,
            1,
            color="#7fbf7f",
            label="reachable (shaded: manipulability in the plane, span of heights from above)",
        ),
        plt.Line2D([], [], color=YAW, ls=":", label="yaw range"),
    ]
    if lim.keep_out is not None:
        handles.append(
            plt.Rectangle((0, 0), 1, 1, color=KEEP_OUT, alpha=0.3, label="keep-out radius")
        )
    if lim.floor is not None:
        handles.append(plt.Line2D([], [], color=FLOOR, label="floor"))
    if lim.box_xy is not None or lim.z_range != (None, None):
        handles.append(plt.Line2D([], [], color=BOX, ls="-.", label="box"))
    ax_k.legend(
        handles=handles, loc="upper left", bbox_to_anchor=(0.05, 0.72), fontsize=8, frameon=False
    )
    fig.suptitle(
        f"{Path(log.source).name}: {len(log)} ticks over {float(t[-1] - t[0]):.2f} s "
        f"({Path(config.source).name})",
        fontsize=11,
    )
    return fig


def plot_spatial_log(log: Telemetry, config: ArmConfig, output: str | Path) -> Path:
    """Draw a cylindrical arm's log to ``output`` (.png or .svg)."""
    path = check_output(output)
    return save(log_figure(log, config), path)


def animate_spatial_log(
    log: Telemetry, config: ArmConfig, output: str | Path, *, fps: float = 20.0
) -> Path:
    """Write an animated GIF of a cylindrical arm's log to ``output`` (.gif): the arm in
    3D, the tool point's trail, time, pitch and status."""
    from armjog.plot.animate import frame_indices

    path = check_output(output, (".gif",))
    if not (np.isfinite(fps) and 1.0 <= fps <= 50.0):
        raise InputError(f"fps must be within 1..50 frames per second, got {fps!r}", "fps")
    check_kind(log, config)
    plt = pyplot()
    try:
        from PIL import Image
    except ImportError as exc:
        raise MissingExtraError("writing GIFs", "plot", exc) from None
    model, lim = spatial_of(config)
    q = log_q(log, model, config)
    pts = log_points(log)
    t = log["t"]
    idx = frame_indices(t, fps, MAX_FRAMES_3D)
    arms = np.stack([arm_points(model, qk) for qk in q[idx]])
    ground = lim.floor if lim.floor is not None else min(0.0, float(pts[:, 2].min()))

    fig = plt.figure(figsize=(6.0, 5.6), dpi=80)
    ax = fig.add_subplot(projection="3d")
    draw_ground(ax, model, lim, ground)
    _equal_3d(ax, np.concatenate([pts, arms.reshape(-1, 3)]), ground)
    ax.view_init(elev=24, azim=-58)
    ax.set_title(Path(log.source).name, fontsize=9)
    (trail,) = ax.plot([], [], [], color="#d62728", lw=1.2)
    (shadow,) = ax.plot([], [], [], color="0.6", lw=0.8)
    (links,) = ax.plot([], [], [], color="black", lw=3.5, solid_capstyle="round")
    (joints,) = ax.plot([], [], [], "o", color="white", mec="black", ms=5)
    text = fig.text(
        0.02,
        0.97,
        "",
        va="top",
        fontsize=8,
        family="monospace",
        bbox={"boxstyle": "round", "fc": "white", "alpha": 0.85, "lw": 0.5},
    )
    names = model.joint_names
    canvas = fig.canvas
    frames: list[Image.Image] = []

    def render(frame: int) -> Image.Image:
        k = int(idx[frame])
        arm = arms[frame]
        links.set_data_3d(arm[:, 0], arm[:, 1], arm[:, 2])
        joints.set_data_3d(arm[2:5, 0], arm[2:5, 1], arm[2:5, 2])
        trail.set_data_3d(pts[: k + 1, 0], pts[: k + 1, 1], pts[: k + 1, 2])
        shadow.set_data_3d(pts[: k + 1, 0], pts[: k + 1, 1], np.full(k + 1, ground))
        status = log.status[k] if log.status else ""
        lines = [f"t = {t[k]:6.2f} s"] + [
            f"{n[:11]:<11} {math.degrees(v):7.1f}°" for n, v in zip(names, q[k], strict=True)
        ]
        lines.append(f"z = {pts[k, 2] * 1000:6.1f} mm")
        if model.has_wrist:
            lines.append(f"pitch {math.degrees(float(model.pitch(*q[k, 1:4]))):6.1f}°")
        text.set_text("\n".join([*lines, status]))
        text.get_bbox_patch().set_edgecolor(STATUS_COLOURS.get(status, "0.5"))
        canvas.draw()
        return Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy())

    if len(idx):
        palette = render(len(idx) - 1).quantize(colors=128, method=2)
        for frame in range(len(idx)):
            frames.append(render(frame).quantize(palette=palette, dither=Image.Dither.NONE))
    plt.close(fig)
    if not frames:
        raise InputError(f"{log.source}: nothing to animate", "log")
    frames[0].save(
        path,
        save_all=True,
        append_images=frames[1:],
        duration=round(1000.0 / fps),
        loop=0,
        optimize=False,
    )
    return path
