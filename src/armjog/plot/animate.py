"""A telemetry log as an animated GIF: the arm moving, the tip's trail, time and status."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from armjog.config import ArmConfig
from armjog.errors import InputError, MissingExtraError
from armjog.moves.telemetry import Telemetry
from armjog.plot._mpl import STATUS_COLOURS, check_output, pyplot
from armjog.plot.workspace import draw_workspace, reachable_grid

#: Most frames in one GIF (longer logs are sampled more sparsely in time).
MAX_FRAMES = 300


def frame_indices(t: np.ndarray, fps: float, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """Indices into ``t`` (s) of one record per frame at ``fps`` in real time, or
    evenly fewer if that would exceed ``max_frames``."""
    if len(t) == 0:
        return np.zeros(0, dtype=int)
    duration = float(t[-1] - t[0])
    n = int(min(max_frames, max(2, round(duration * fps) + 1)))
    times = np.linspace(t[0], t[-1], n)
    return np.unique(np.clip(np.searchsorted(t, times), 0, len(t) - 1))


def animate_log(
    log: Telemetry, config: ArmConfig, output: str | Path, *, fps: float = 20.0
) -> Path:
    """Write an animated GIF of ``log`` to ``output`` (.gif); a cylindrical arm's in 3D
    (:func:`armjog.plot.spatial_log.animate_spatial_log`)."""
    from armjog.plot.spatial_log import animate_spatial_log, check_kind

    path = check_output(output, (".gif",))
    if not (np.isfinite(fps) and 1.0 <= fps <= 50.0):
        raise InputError(f"fps must be within 1..50 frames per second, got {fps!r}", "fps")
    check_kind(log, config)
    if config.spatial is not None:
        return animate_spatial_log(log, config, path, fps=fps)
    plt = pyplot()
    try:
        from PIL import Image
    except ImportError as exc:
        raise MissingExtraError("writing GIFs", "plot", exc) from None

    t = log["t"]
    idx = frame_indices(t, fps)
    arm = config.arm
    alpha, beta = log["alpha"], log["beta"]
    ex, ey = arm.elbow_point(alpha)
    tx, ty = log["x"], log["y"]

    grid = reachable_grid(config, 200)
    x0, x1, y0, y1 = grid.extent
    fig, ax = plt.subplots(figsize=(5.6, 5.6 * (y1 - y0) / (x1 - x0) + 0.7), dpi=90)
    draw_workspace(ax, config, grid, alpha=0.4, colorbar=False, legend=False)
    (trail,) = ax.plot([], [], color="#d62728", lw=1.2, zorder=8)
    (links,) = ax.plot([], [], color="black", lw=3.5, solid_capstyle="round", zorder=9)
    (joints,) = ax.plot([], [], "o", color="white", mec="black", ms=5, zorder=10)
    text = ax.text(
        0.02,
        0.97,
        "",
        transform=ax.transAxes,
        va="top",
        fontsize=8,
        family="monospace",
        bbox={"boxstyle": "round", "fc": "white", "alpha": 0.85, "lw": 0.5},
    )
    ax.set_title(Path(log.source).name, fontsize=9)
    fig.subplots_adjust(left=0.14, right=0.98, bottom=0.13, top=0.92)

    def draw(frame: int) -> None:
        k = int(idx[frame])
        links.set_data([0.0, ex[k], tx[k]], [0.0, ey[k], ty[k]])
        joints.set_data([0.0, ex[k]], [0.0, ey[k]])
        trail.set_data(tx[: k + 1], ty[: k + 1])
        status = log.status[k] if log.status else ""
        text.set_text(
            f"t = {t[k]:6.2f} s\nα = {np.degrees(alpha[k]):7.2f}°\nβ = {np.degrees(beta[k]):7.2f}°"
            f"\n{status}"
        )
        text.get_bbox_patch().set_edgecolor(STATUS_COLOURS.get(status, "0.5"))

    # Blit: render the static workspace once, then only the moving artists per frame.
    for artist in (trail, links, joints, text):
        artist.set_animated(True)
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)

    def render(frame: int) -> Image.Image:
        draw(frame)
        canvas.restore_region(background)
        for artist in (trail, links, joints, text):
            ax.draw_artist(artist)
        canvas.blit(fig.bbox)
        return Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy())

    # One palette for all frames (from the last, which shows the whole trail), no
    # dithering: unchanged pixels stay identical, so the GIF stores little more than
    # what moved.
    palette = render(len(idx) - 1).quantize(colors=128, method=2) if len(idx) else None
    frames: list[Image.Image] = []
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
