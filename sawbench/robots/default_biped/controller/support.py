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


#: How much deeper than asked :func:`surely_inside` wants a point: far more than the rounding
#: of these few operations on coordinates of a metre or so (about 1e-16 m).
SLACK_M = 1e-9


def surely_inside(point: tuple[float, float], polygon: list[tuple[float, float]], margin: float) -> bool:
    """Whether ``point`` lies at least ``margin`` (plus :data:`SLACK_M`) inside ``polygon``.

    ``polygon`` is a few of the support points, in counter-clockwise order; when it is not
    strictly convex and counter-clockwise the answer is False (nothing is known). A point
    that deep inside a polygon of support points is at least ``margin`` inside their
    convex hull too (the hull contains the polygon), so a True answer decides
    ``inside_margin(point, convex_hull(points)) >= margin`` without the hull; False says
    only that the hull has to be asked.
    """
    n = len(polygon)
    for i in range(n):
        (ax, ay), (bx, by), (cx, cy) = polygon[i], polygon[(i + 1) % n], polygon[(i + 2) % n]
        if (bx - ax) * (cy - by) - (by - ay) * (cx - bx) <= 0.0:  # a right or no turn: not strictly convex CCW
            return False
    return inside_margin(point, polygon) >= margin + SLACK_M
