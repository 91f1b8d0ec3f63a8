"""Foot placement from the divergent component of motion (DCM, the instantaneous capture point).

With the linear inverted pendulum of height ``z_c``, ``omega = sqrt(g / z_c)`` and the
DCM ``xi = c + c_dot / omega``. With the centre of pressure held at ``p`` the DCM runs
away from it exponentially: ``xi(t) = p + (xi(0) - p) exp(omega t)``. So the DCM at
the moment the swing foot lands is predictable, and the foot is placed relative to it.

In periodic walking with step period ``T`` and step vectors alternating ``d1, d2``,
the DCM at a touchdown sits at a fixed offset ``beta`` from the new foot:
``beta = (d2 exp(omega T) + d1) / (exp(2 omega T) - 1)``. Placing the foot at
``xi_T - beta`` therefore steers the gait towards that periodic walk, and any push
shows up in ``xi_T`` and is absorbed by the step (the capture step).
"""
from __future__ import annotations

import numpy as np

GRAVITY_M_S2 = 9.81


def natural_frequency(com_height_m: float) -> float:
    """omega = sqrt(g / z_c) in 1/s."""
    return float(np.sqrt(GRAVITY_M_S2 / com_height_m))


def dcm(com_xy: np.ndarray, com_vel_xy: np.ndarray, omega: float) -> np.ndarray:
    """xi = c + c_dot / omega (horizontal)."""
    return com_xy + com_vel_xy / omega


def predict_dcm(xi: np.ndarray, cop: np.ndarray, omega: float, time_left_s: float) -> np.ndarray:
    """DCM after ``time_left_s`` with the centre of pressure held at ``cop``."""
    return cop + (xi - cop) * np.exp(omega * max(time_left_s, 0.0))


def periodic_offset(d1: np.ndarray, d2: np.ndarray, omega: float, step_s: float) -> np.ndarray:
    """Offset of the DCM from the newly placed foot in periodic walking with steps d1, d2, d1, ..."""
    e = np.exp(omega * step_s)
    return (d2 * e + d1) / (e * e - 1.0)


def rot2(yaw: float) -> np.ndarray:
    """2-D rotation matrix."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


def step_vectors(swing_side: str, vel_xy: np.ndarray, step_s: float, width_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Heading-frame step vectors (this step, next step) for a velocity command.

    The foot on the side of a lateral command takes the sideways step; the other
    returns to the nominal width, so the feet never cross.
    """
    sign = 1.0 if swing_side == "left" else -1.0
    lx = vel_xy[0] * step_s
    lat = 2.0 * vel_xy[1] * step_s
    this_y = sign * width_m + (lat if lat * sign > 0 else 0.0)
    next_y = -sign * width_m + (lat if -lat * sign > 0 else 0.0)
    return np.array([lx, this_y]), np.array([lx, next_y])


def clamp(value: float, lo: float, hi: float) -> float:
    """``value`` limited to [lo, hi]: np.clip's value for a float, without its cost per call."""
    return min(max(value, lo), hi)


def clamp_step(step_heading: np.ndarray, swing_side: str, x_range_m: tuple[float, float],
               y_range_m: tuple[float, float]) -> np.ndarray:
    """Clamp a heading-frame step (swing target minus stance foot) to reachable limits.

    ``y_range_m`` is (min, max) of the lateral distance on the swing foot's own side.
    """
    sign = 1.0 if swing_side == "left" else -1.0
    hx, hy = step_heading.tolist()
    x = clamp(hx, *x_range_m)
    y = sign * clamp(sign * hy, *y_range_m)
    return np.array([x, y])
