"""The heading frame of the reward: the world turned by the base's yaw (x forward, z up).

Small helpers on MuJoCo arrays, for one robot or a batch (leading axes ``...``): the yaw is
the z-y-x Euler yaw of the base quaternion (the angle of :func:`sawbench.sim.readout.quat_yaw`
and :func:`sawbench.reward.quaternions.yaw_of`). The quaternion algebra for the feet is
written out (:func:`feet_rpy`); the tests check it against
:func:`sawbench.reward.history.rpy_in_heading_frame`.
"""
from __future__ import annotations

import numpy as np


def base_yaw(base_quat: np.ndarray) -> np.ndarray:
    """Heading (rad) of base quaternions ``(..., 4)``: ``atan2(2(wz + xy), 1 − 2(y² + z²))``."""
    q = np.asarray(base_quat, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def to_heading(vec_world: np.ndarray, yaw) -> np.ndarray:
    """World vectors ``(..., K, 3)`` (or ``(..., 3)`` with a scalar yaw) in the heading frame of
    ``yaw`` (rad, shape ``(...)``)."""
    v = np.asarray(vec_world, dtype=float)
    yaw = np.asarray(yaw, dtype=float)
    while yaw.ndim < v.ndim - 1:
        yaw = yaw[..., None]
    c, s = np.cos(yaw), np.sin(yaw)
    out = v.copy()
    out[..., 0] = c * v[..., 0] + s * v[..., 1]
    out[..., 1] = -s * v[..., 0] + c * v[..., 1]
    return out


def feet_offsets(feet_xpos: np.ndarray, base_xpos: np.ndarray, base_quat: np.ndarray) -> np.ndarray:
    """``(..., 2, 3)`` feet positions relative to the base, in the base's heading frame (m)."""
    rel = np.asarray(feet_xpos) - np.asarray(base_xpos)[..., None, :]
    return to_heading(rel, base_yaw(base_quat))


def feet_rpy(feet_quat: np.ndarray, base_quat: np.ndarray) -> np.ndarray:
    """``(..., K, 3)`` roll, pitch, yaw (z-y-x Euler, rad) of bodies ``(..., K, 4)`` (the feet) in
    the heading frame of ``base_quat`` ``(..., 4)``: ``q_heading⁻¹ ⊗ q_foot`` decomposed."""
    half = 0.5 * base_yaw(base_quat)[..., None]
    ch, sh = np.cos(half), np.sin(half)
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
