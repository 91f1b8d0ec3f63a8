"""The heading-frame helpers against the reward package's scipy-based definitions."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sawbench.envs.frames import feet_offsets, feet_rpy, to_heading
from sawbench.reward.history import rpy_in_heading_frame, to_heading_frame


def _wxyz(rot: Rotation) -> np.ndarray:
    return np.roll(rot.as_quat(), 1, axis=-1)


def test_feet_rpy_equals_the_reward_definition():
    for i in range(100):
        feet = _wxyz(Rotation.random(2, random_state=i))
        base = _wxyz(Rotation.random(random_state=500 + i))
        diff = feet_rpy(feet, base) - rpy_in_heading_frame(feet, base)
        np.testing.assert_allclose((diff + np.pi) % (2 * np.pi) - np.pi, 0.0, atol=1e-9)


def test_feet_rpy_by_hand():
    # base turned 90° left; a foot turned 100° left and pitched 0.2 rad: yaw 10°, pitch 0.2 in the heading frame
    base = _wxyz(Rotation.from_euler("Z", 90, degrees=True))
    foot = _wxyz(Rotation.from_euler("ZYX", [100, math.degrees(0.2), 0], degrees=True))
    np.testing.assert_allclose(feet_rpy(np.stack([foot, foot]), base)[0], [0.0, 0.2, math.radians(10)], atol=1e-12)


def test_offsets_in_the_heading_frame():
    base = _wxyz(Rotation.from_euler("ZYX", [90, 10, 5], degrees=True))   # roll and pitch do not count
    feet = np.array([[1.0, 2.0, 0.0], [1.0, 0.0, 0.0]])
    out = feet_offsets(feet, np.array([1.0, 1.0, 1.0]), base)
    # world +y is the heading frame's +x, world +x its −y
    np.testing.assert_allclose(out, [[1.0, 0.0, -1.0], [-1.0, 0.0, -1.0]], atol=1e-12)
    np.testing.assert_allclose(out, to_heading_frame(feet - 1.0, np.stack([base, base])), atol=1e-12)
    np.testing.assert_allclose(to_heading(np.array([1.0, 0.0, 3.0]), math.pi / 2), [0.0, -1.0, 3.0], atol=1e-12)
    assert to_heading(np.zeros(3), 0.3).shape == (3,)
    with pytest.raises(IndexError):
        to_heading(np.zeros(1), 0.0)
