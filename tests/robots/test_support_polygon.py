"""The default controller's support polygon against scipy's hull and a NumPy margin."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from sawbench.robots.default_biped.controller.support import convex_hull, inside_margin, surely_inside


def _numpy_margin(point, hull):
    a = np.asarray(hull)
    e = np.roll(a, -1, axis=0) - a
    n = np.stack([-e[:, 1], e[:, 0]], axis=1) / np.linalg.norm(e, axis=1, keepdims=True)
    return float(np.min(np.sum((point - a) * n, axis=1)))


@pytest.mark.parametrize("seed", range(20))
def test_the_hull_of_two_soles_is_scipys_and_its_margin_is_the_numpy_one(seed):
    rng = np.random.default_rng(seed)
    pts = []
    for c in rng.normal(size=(2, 2)) * 0.15:  # two feet: four corners each, a random yaw
        yaw = rng.uniform(-np.pi, np.pi)
        r = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
        pts += [c + r @ np.array([sx, sy]) for sx in (0.045, -0.045) for sy in (0.025, -0.025)]
    hull = convex_hull(pts)
    ref = ConvexHull(np.array(pts))
    assert sorted(hull) == sorted(map(tuple, np.array(pts)[ref.vertices].tolist()))
    area = 0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(hull, hull[1:] + hull[:1]))
    assert area == pytest.approx(ref.volume, rel=1e-12)  # counter-clockwise: a positive area
    for point in rng.normal(size=(10, 2)) * 0.2:
        assert inside_margin(point, hull) == pytest.approx(_numpy_margin(point, hull), abs=1e-15)
    centroid = np.mean(np.array(hull), axis=0)
    assert inside_margin(centroid, hull) > 0 > inside_margin(centroid + 10.0, hull)


def _soles(rng, spread_yaw: float):
    """Two soles roughly side by side (left at +y), each yawed a little: their 8 corners and
    the 4 outer ones in the controller's order (right back, right front, left front, left back)."""
    hx, hy = 0.105, 0.045
    pts, outer = [], []
    for side, y in (("right", -0.1), ("left", 0.1)):
        c = np.array([rng.normal(0, 0.05), y + rng.normal(0, 0.03)])
        yaw = rng.normal(0, spread_yaw)
        r = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
        pts += [c + r @ np.array([sx, sy]) for sx in (hx, -hx) for sy in (hy, -hy)]
        corners = ((-hx, -hy), (hx, -hy)) if side == "right" else ((hx, hy), (-hx, hy))
        outer += [tuple((c + r @ np.array(k)).tolist()) for k in corners]
    return pts, outer


@pytest.mark.parametrize("spread_yaw", [0.1, 0.6, 3.0])
def test_surely_inside_never_answers_for_a_point_the_hull_does_not_hold_that_deep(spread_yaw):
    """The controller's shortcut: a True answer must mean ``inside_margin(hull) >= margin``, for
    any feet (crossed, turned round: the quadrilateral is then not convex and it says False)."""
    rng = np.random.default_rng(7)
    decided = asked = 0
    for _ in range(400):
        pts, outer = _soles(rng, spread_yaw)
        hull = convex_hull(pts)
        for point in rng.normal(size=(10, 2)) * 0.08:
            margin = inside_margin(point, hull)
            if surely_inside(tuple(point.tolist()), outer, 0.03):
                decided += 1
                assert margin >= 0.03
                assert _numpy_margin(point, outer) >= 0.03  # and the quadrilateral's own margin
            else:
                asked += 1
    assert decided > 100 and asked > 100  # both answers occur: the test can fail


def test_surely_inside_says_false_for_a_clockwise_or_a_folded_polygon():
    square = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
    assert surely_inside((0.0, 0.0), square, 0.5)
    assert not surely_inside((0.0, 0.0), square, 1.0)  # 1 m inside, not 1 m plus the slack
    assert not surely_inside((0.0, 0.0), square[::-1], 0.5)  # clockwise
    assert not surely_inside((0.0, 0.0), [square[0], square[2], square[1], square[3]], 0.1)  # a bow tie
