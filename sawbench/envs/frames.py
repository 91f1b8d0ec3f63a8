"""The heading frame of the reward: the world turned by the base's yaw (x forward, z up).

Small helpers on MuJoCo arrays, for one robot at one step; the yaw is the z-y-x Euler
yaw of the base quaternion (:func:`sawbench.sim.readout.quat_yaw`, the same angle as
:func:`sawbench.reward.quaternions.yaw_of`). They run every control step, so the
quaternion algebra is written out for the two feet (:func:`feet_rpy`) rather than going
through scipy's general rotations as :func:`sawbench.reward.history.rpy_in_heading_frame`
does; the tests check that both give the same angles.
"""
from __future__ import annotations

import math

import numpy as np

from ..sim.readout import quat_yaw


def to_heading(vec_world: np.ndarray, yaw: float) -> np.ndarray:
    """World vectors ``(..., 3)`` in the heading frame of ``yaw`` (rad)."""
    v = np.asarray(vec_world, dtype=float)
    c, s = math.cos(yaw), math.sin(yaw)
    out = v.copy()
    out[..., 0] = c * v[..., 0] + s * v[..., 1]
    out[..., 1] = -s * v[..., 0] + c * v[..., 1]
    return out


def feet_offsets(feet_xpos: np.ndarray, base_xpos: np.ndarray, base_quat: np.ndarray) -> np.ndarray:
    """``(2, 3)`` feet positions relative to the base, in the base's heading frame (m)."""
    return to_heading(np.asarray(feet_xpos) - np.asarray(base_xpos), quat_yaw(base_quat))


def feet_rpy(feet_quat: np.ndarray, base_quat: np.ndarray) -> np.ndarray:
    """``(K, 3)`` roll, pitch, yaw (z-y-x Euler, rad) of bodies ``(K, 4)`` (the feet) in the
    heading frame of ``base_quat``: ``q_heading⁻¹ ⊗ q_foot`` decomposed."""
    half = 0.5 * quat_yaw(base_quat)
    ch, sh = math.cos(half), math.sin(half)
    q = np.asarray(feet_quat, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w0, x0, y0, z0 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    # (ch, 0, 0, -sh) ⊗ (w0, x0, y0, z0)
    w = ch * w0 + sh * z0
    x = ch * x0 + sh * y0
    y = ch * y0 - sh * x0
    z = ch * z0 - sh * w0
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)
