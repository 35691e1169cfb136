"""A telemetry log as pictures: joint angles, joint rates, the status over time, and the
tip's path on the workspace."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from armjog.config import ArmConfig
from armjog.moves.telemetry import Telemetry
from armjog.plot._mpl import STATUS_COLOURS, check_output, pyplot, save
from armjog.plot.workspace import draw_workspace, reachable_grid, zoom_view


def draw_status(ax: Any, t: np.ndarray, status: list[str]) -> None:
    """A strip of coloured spans, one colour per status (legend at its right)."""
    plt = pyplot()
    if len(t) == 0:
        return
    start = 0
    seen: dict[str, Any] = {}
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    for k in range(1, len(t) + 1):
        if k == len(t) or status[k] != status[start]:
            s = status[start] or "?"
            colour = STATUS_COLOURS.get(s, "#7f7f7f")
            t1 = t[k] if k < len(t) else t[-1] + dt
            ax.axvspan(t[start], t1, color=colour, lw=0)
            seen.setdefault(s, colour)
            start = k
    ax.set_yticks([])
    ax.set_ylabel("status")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c, label=s) for s, c in seen.items()]
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -2.0),
        ncol=8,
        fontsize=7,
        frameon=False,
    )


def plot_log(log: Telemetry, config: ArmConfig, output: str | Path) -> Path:
    """Draw ``log`` to ``output`` (.png or .svg); a cylindrical arm's log as
    :func:`armjog.plot.spatial_log.plot_spatial_log` draws it."""
    from armjog.plot.spatial_log import check_kind, plot_spatial_log

    path = check_output(output)
    check_kind(log, config)
    if config.spatial is not None:
        return plot_spatial_log(log, config, path)
    plt = pyplot()
    t = log["t"]
    fig = plt.figure(figsize=(12.0, 6.5))
    gs = fig.add_gridspec(
        3, 2, width_ratios=(1.35, 1.0), height_ratios=(1.0, 1.0, 0.18), hspace=0.35, wspace=0.18
    )
    ax_q = fig.add_subplot(gs[0, 0])
    ax_r = fig.add_subplot(gs[1, 0], sharex=ax_q)
    ax_s = fig.add_subplot(gs[2, 0], sharex=ax_q)
    ax_p = fig.add_subplot(gs[:, 1])

    names = (("alpha", "α", "#1f77b4"), ("beta", "β", "#d62728"))
    for key, label, colour in names:
        ax_q.plot(t, np.degrees(log[key]), color=colour, lw=1.4, label=label)
        j = config.joints.get(key)
        if j is not None:
            for limit in (j.min_rad, j.max_rad):
                ax_q.axhline(math.degrees(limit), color=colour, lw=0.7, ls=":")
    ax_q.set_ylabel("joint angle (deg)")
    ax_q.legend(loc="upper right", fontsize=8)
    ax_q.grid(alpha=0.3)
    ax_q.set_title("joint angles (dotted: limits)", fontsize=9, loc="left")

    for key, label, colour in names:
        rate = log[f"{key}_rate"]
        if np.isfinite(rate).any():
            ax_r.plot(t, np.degrees(rate), color=colour, lw=1.2, label=f"d{label}/dt")
        j = config.joints.get(key)
        if j is not None:
            for sgn in (1, -1):
                ax_r.axhline(sgn * math.degrees(j.max_rate), color=colour, lw=0.7, ls=":")
    ax_r.set_ylabel("joint rate (deg/s)")
    ax_r.legend(loc="upper right", fontsize=8)
    ax_r.grid(alpha=0.3)
    ax_r.set_title("joint rates (dotted: rate limits)", fontsize=9, loc="left")

    draw_status(ax_s, t, log.status)
    ax_s.set_xlabel("t (s)")
    plt.setp(ax_q.get_xticklabels(), visible=False)
    plt.setp(ax_r.get_xticklabels(), visible=False)

    xy = log.xy
    view = zoom_view(config, np.concatenate([xy, [[0.0, 0.0]]]), 0.6)
    grid = reachable_grid(config, 300, view)
    draw_workspace(ax_p, config, grid, alpha=0.45, colorbar=False, legend=False)
    points = ax_p.scatter(xy[:, 0], xy[:, 1], c=t, cmap="plasma", s=2, zorder=8)
    ax_p.plot(xy[:, 0], xy[:, 1], color="black", lw=0.5, alpha=0.5, zorder=7)
    ax_p.plot(*xy[0], "o", color="white", mec="black", ms=7, zorder=9, label="start")
    ax_p.plot(*xy[-1], "s", color="black", ms=6, zorder=9, label="end")
    cb = plt.colorbar(points, ax=ax_p, fraction=0.046, pad=0.04)
    cb.set_label("t (s)")
    ax_p.legend(loc="lower left", fontsize=8)
    ax_p.set_title("tip path on the workspace", fontsize=9, loc="left")
    fig.suptitle(
        f"{Path(log.source).name}: {len(log)} ticks over {float(t[-1] - t[0]):.2f} s", fontsize=11
    )
    return save(fig, path)
