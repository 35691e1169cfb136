"""Pictures: the workspace, a telemetry log, a program's planned path, an animation.

Needs the ``plot`` extra (matplotlib, pillow); matplotlib is imported only when a
picture is drawn, with the Agg backend, so no display is needed. Every function takes
an output path ending in ``.png`` or ``.svg`` (``.gif`` for :func:`animate_log`).
"""

from armjog.plot.animate import animate_log
from armjog.plot.log import plot_log
from armjog.plot.program import plot_program
from armjog.plot.workspace import plot_workspace, reachable_grid

__all__ = ["animate_log", "plot_log", "plot_program", "plot_workspace", "reachable_grid"]
