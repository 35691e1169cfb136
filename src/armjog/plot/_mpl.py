"""Lazy matplotlib: imported on first use, with the Agg backend (no display needed)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from armjog.errors import InputError, MissingExtraError

#: Output formats the picture commands write.
FORMATS = (".png", ".svg")

#: Colours of the tick statuses in plots.
STATUS_COLOURS = {
    "ok": "#2ca02c",
    "scaled": "#bcbd22",
    "near_singular": "#ff7f0e",
    "at_limit": "#d62728",
    "stopped": "#c7c7c7",
    "timeout": "#9467bd",
    "rejected": "#000000",
    "fault": "#8c0000",
}


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend.

    Raises:
        MissingExtraError: matplotlib is not installed (install ``armjog[plot]``).
    """
    try:
        import matplotlib
    except ImportError as exc:
        raise MissingExtraError("drawing pictures", "plot", exc) from None
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def check_output(path: str | Path, formats: tuple[str, ...] = FORMATS) -> Path:
    """``path`` as a Path if its suffix is one of ``formats``, else :class:`InputError`."""
    p = Path(path)
    if p.suffix.lower() not in formats:
        raise InputError(
            f"output {str(p)!r} must end in {' or '.join(formats)} (the format is taken "
            "from the name)",
            "output",
        )
    return p


def save(fig: Any, path: Path, dpi: int = 120) -> Path:
    """Write ``fig`` to ``path`` (PNG or SVG by its suffix) and close it."""
    plt = pyplot()
    try:
        fig.savefig(path, dpi=dpi, bbox_inches="tight")
    finally:
        plt.close(fig)
    return path


def branch_edges(
    ax: Any, x: Any, y: Any, masks: tuple[Any, Any], angle: str, width: float
) -> list[Any]:
    """Outline each elbow branch's region (``masks``: where sin(``angle``) > 0, < 0 is
    reachable, on the grid ``x``, ``y``) where it has an edge; the legend handles."""
    plt = pyplot()
    gx, gy = np.meshgrid(x, y)
    handles = []
    for mask, style, colour, sign in zip(
        masks, ("-", "--"), ("white", "#222222"), (">", "<"), strict=True
    ):
        if mask.any() and not mask.all():
            ax.contour(
                gx, gy, mask.astype(float), levels=[0.5], colors=colour,
                linewidths=width, linestyles=style,
            )  # fmt: skip
            label = f"edge of the elbow branch sin({angle}) {sign} 0"
            handles.append(plt.Line2D([], [], color=colour, lw=width, ls=style, label=label))
    return handles


def finish_map(
    ax: Any,
    extent: tuple[float, float, float, float],
    labels: tuple[str, str],
    handles: list[Any],
    legend: bool,
    below: float = -0.12,
) -> None:
    """A workspace map's axes: ``extent`` (x0, x1, y0, y1), equal scales, the axis
    ``labels``, and (if ``legend``) the legend of ``handles`` in two columns under it,
    ``below`` (axes fraction) down, on grey so the light and dark lines both show."""
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    if legend:
        ax.legend(
            handles=handles,
            loc="upper center",
            bbox_to_anchor=(0.5, below),
            ncol=2,
            fontsize=7.5,
            facecolor="#b0b0b0",
            framealpha=1.0,
        )
