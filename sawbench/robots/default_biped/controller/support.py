"""The support polygon of the feet: its convex hull and how far a point lies inside it.

In Python floats: the controller asks at every tick while standing, and for eight points
NumPy's cost per call is most of the time (the arithmetic is the same IEEE doubles, so the
results are the same to the bit)."""
from __future__ import annotations

import math

import numpy as np


def convex_hull(points) -> list[tuple[float, float]]:
    """Counter-clockwise convex hull of 2-D points (monotone chain), as (x, y) tuples."""
    pts = sorted(map(tuple, np.asarray(points, dtype=float).tolist()))
    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def inside_margin(point, hull) -> float:
    """Smallest signed distance from ``point`` to the edges of a CCW hull (positive inside)."""
    px, py = (float(v) for v in point)
    hull = [(float(x), float(y)) for x, y in hull]
    best = math.inf
    for (ax, ay), (bx, by) in zip(hull, hull[1:] + hull[:1]):
        ex, ey = bx - ax, by - ay
        norm = math.sqrt(ex * ex + ey * ey)
        best = min(best, (px - ax) * (-ey / norm) + (py - ay) * (ex / norm))
    return best
