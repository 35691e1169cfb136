"""Comparing a replayed tip path with the recorded one (the teach tests)."""

from __future__ import annotations

import itertools

import numpy as np

from armjog.moves import Line, distance_to_path_m


def polyline_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Each point's distance from the polyline (2D or 3D points), m."""
    segs = [Line(tuple(a), tuple(b)) for a, b in itertools.pairwise(polyline) if np.any(a != b)]
    return distance_to_path_m(segs, points)


def moving(p: np.ndarray) -> np.ndarray:
    """The points where the tip moved since the last tick (the rests dropped)."""
    step = np.linalg.norm(np.diff(p, axis=0), axis=1)
    return p[1:][step > 1e-7]
