"""The measurement definitions of the command-following tests, as pure geometry.

One implementation serves the simulation (:mod:`sawbench.sim.procedures`) and the pose
logs of real runs (:mod:`sawbench.logs.pose`), so a distance, a rotation or a drift
means the same thing whichever produced it:

- **distance and lateral offset** (velocity test): the displacement of the base on the
  ground plane from its position at the walk command to its position at the end,
  projected on the commanded direction in the heading frame at the start (signed), and
  its perpendicular part, positive to the left (:func:`walk_displacement`);
- **actual rotation** (rotation test): the change of the unwrapped base yaw, counter-
  clockwise positive (:func:`unwrapped_rotation_deg`);
- **drift** (rotation test): how far the furthest foot point lies outside the circle
  centred on the base's start position on the ground (the paper's 2 ft circle), 0 when
  every point is inside (:func:`drift_outside_circle`).

Nothing here imports the record layer or MuJoCo.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import ValidationError


def yaw_from_quaternion(qx, qy, qz, qw) -> np.ndarray:
    """Heading (rad, about +z, in (-π, π]) of orientations given as unit quaternions (x, y, z, w).

    The yaw of the ZYX (yaw-pitch-roll) decomposition, i.e. the direction the body's +x
    axis points on the ground plane. Accepts scalars or arrays; quaternions need not be
    normalised.
    """
    qx, qy, qz, qw = (np.asarray(v, dtype=float) for v in (qx, qy, qz, qw))
    return np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def walk_displacement(start_xy: np.ndarray, end_xy: np.ndarray, start_yaw_rad: float,
                      vx_m_s: float, vy_m_s: float) -> tuple[float, float]:
    """(distance along the commanded direction, lateral offset to its left), in metres.

    The commanded direction is (vx, vy) in the heading frame at the start; both results
    are signed (walking backwards against a forward command gives a negative distance).
    """
    speed = math.hypot(vx_m_s, vy_m_s)
    if speed == 0:
        raise ValidationError("a walk needs a non-zero commanded velocity")
    c, s = math.cos(start_yaw_rad), math.sin(start_yaw_rad)
    ux, uy = vx_m_s / speed, vy_m_s / speed
    along = np.array([c * ux - s * uy, s * ux + c * uy])   # commanded direction, world frame
    left = np.array([-along[1], along[0]])
    d = np.asarray(end_xy, dtype=float)[:2] - np.asarray(start_xy, dtype=float)[:2]
    return float(d @ along), float(d @ left)


def unwrapped_rotation_deg(yaw_samples_rad: np.ndarray) -> float:
    """Total rotation (deg, CCW positive) of a sampled, wrapped yaw signal.

    Samples must be dense enough that the true change between two is below 180°.
    """
    yaw = np.unwrap(np.asarray(yaw_samples_rad, dtype=float))
    return float(np.degrees(yaw[-1] - yaw[0]))


def drift_outside_circle(points_xy: np.ndarray, centre_xy: np.ndarray, radius_m: float) -> float:
    """Distance of the furthest point outside the circle (0 when all are inside), metres."""
    p = np.asarray(points_xy, dtype=float).reshape(-1, np.shape(points_xy)[-1])[:, :2]
    dist = np.hypot(p[:, 0] - centre_xy[0], p[:, 1] - centre_xy[1])
    return float(max(0.0, dist.max() - radius_m))
