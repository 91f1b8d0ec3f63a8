"""The default controller's support polygon against scipy's hull and a NumPy margin."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from sawbench.robots.default_biped.controller.support import convex_hull, inside_margin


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
