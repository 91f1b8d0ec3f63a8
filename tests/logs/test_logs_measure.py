"""The shared measurement definitions (sawbench.logs.measure) against second methods."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sawbench.logs import measure
from sawbench.sim import procedures


def test_yaw_from_quaternion_is_the_heading_of_the_zyx_decomposition():
    rng = np.random.default_rng(4)
    angles = np.column_stack([rng.uniform(-math.pi, math.pi, 200), rng.uniform(-1.2, 1.2, 200),
                              rng.uniform(-1.0, 1.0, 200)])  # yaw, pitch, roll
    q = Rotation.from_euler("ZYX", angles).as_quat()  # x, y, z, w
    yaw = measure.yaw_from_quaternion(q[:, 0], q[:, 1], q[:, 2], q[:, 3])
    assert np.allclose(yaw, angles[:, 0], atol=1e-9)
    # the direction the body's +x axis points on the ground plane, a second definition
    x_axis = Rotation.from_quat(q).apply([1.0, 0.0, 0.0])
    assert np.allclose(np.cos(yaw), x_axis[:, 0] / np.hypot(x_axis[:, 0], x_axis[:, 1]), atol=1e-9)
    assert measure.yaw_from_quaternion(0, 0, 0, 2.0) == pytest.approx(0.0)  # not normalised


def test_the_simulation_uses_the_same_definitions():
    assert procedures.walk_displacement is measure.walk_displacement
    assert procedures.unwrapped_rotation_deg is measure.unwrapped_rotation_deg
    assert procedures.drift_outside_circle is measure.drift_outside_circle
