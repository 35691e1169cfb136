"""Planned moves on top of the jog loop: lines, arcs and waypoints with speed profiles,
checked against every limit before they start; programs of such moves; teach and replay.

Numpy only. The layers: :mod:`~armjog.moves.paths` (geometry, in the plane or in space),
:mod:`~armjog.moves.profile` (speed profiles), :mod:`~armjog.moves.planner` (check a path
on the arm's model against the controller's own limits, and time it),
:mod:`~armjog.moves.trajectory` (what :meth:`armjog.control.loop.JogLoop.follow` runs),
:mod:`~armjog.moves.reach` (where the arm may be, for drawing the region).
"""

from armjog.moves.paths import Arc, Line, Segment, distance_to_path_m, waypoint_path
from armjog.moves.planner import Plan, Planner
from armjog.moves.trajectory import MoveTrajectory, Timeline

__all__ = [
    "Arc",
    "Line",
    "MoveTrajectory",
    "Plan",
    "Planner",
    "Segment",
    "Timeline",
    "distance_to_path_m",
    "waypoint_path",
]
