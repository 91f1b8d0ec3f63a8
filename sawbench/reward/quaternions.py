"""Orientation helpers of the reward, vectorized over any leading axes.

Quaternions are ``(w, x, y, z)``, scalar first (MuJoCo's order), and rotate body
coordinates into world coordinates; every function takes arrays of shape ``(..., 4)``.

The reward evaluates these for every robot at every control step, so they are written as
a handful of NumPy array expressions (the Hamilton product, the conjugate and the z-y-x
Euler angles of unit quaternions) instead of going through a general rotation class:
for one robot, the per-call overhead of scipy's ``Rotation`` was most of the cost of a
training step. ``tests/reward/test_quaternions.py`` checks every function against
scipy's :class:`~scipy.spatial.transform.Rotation` on random orientations.
"""
from __future__ import annotations

import numpy as np

#: Names of the quaternion distances a :class:`~sawbench.reward.spec.RewardSpec` may choose.
DISTANCES = ("one_minus_dot_squared", "angle")


def _check(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.ndim < 1 or q.shape[-1] != 4:
        raise ValueError(f"quaternion: expected shape (..., 4) as (w, x, y, z), got {q.shape}")
    return q


def normalize(q: np.ndarray) -> np.ndarray:
    """``q`` scaled to unit length."""
    q = _check(q)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The Hamilton product ``a ⊗ b`` (rotate by ``b``, then by ``a``), broadcast over leading axes."""
    a, b = _check(a), _check(b)
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def conjugate(q: np.ndarray) -> np.ndarray:
    """The inverse rotation of a unit quaternion."""
    q = _check(q)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vectors ``v`` ``(..., 3)`` rotated by unit quaternions ``q`` (body to world)."""
    q, v = normalize(q), np.asarray(v, dtype=float)
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def euler_zyx(q: np.ndarray) -> np.ndarray:
    """``(..., 3)`` roll, pitch, yaw (rad) with ``q = q_z(yaw) ⊗ q_y(pitch) ⊗ q_x(roll)``.

    Yaw is the heading of the body's x axis, ``atan2(2(wz + xy), 1 − 2(y² + z²))``; at a pitch
    of exactly ±90° (where the decomposition is not unique) the roll takes what is left.
    """
    q = normalize(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def from_yaw(yaw: np.ndarray) -> np.ndarray:
    """Rotation by ``yaw`` (rad) about the world z axis."""
    half = 0.5 * np.asarray(yaw, dtype=float)
    zero = np.zeros_like(half)
    return np.stack([np.cos(half), zero, zero, np.sin(half)], axis=-1)


def from_roll_pitch(roll: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """Rotation by ``pitch`` about y after ``roll`` about x (``q_y(pitch) ⊗ q_x(roll)``)."""
    roll, pitch = np.broadcast_arrays(np.asarray(roll, dtype=float), np.asarray(pitch, dtype=float))
    cr, sr = np.cos(0.5 * roll), np.sin(0.5 * roll)
    cp, sp = np.cos(0.5 * pitch), np.sin(0.5 * pitch)
    return np.stack([cp * cr, cp * sr, sp * cr, -sp * sr], axis=-1)


def from_euler_xyz(angles: np.ndarray) -> np.ndarray:
    """Rotations by ``angles`` ``(..., 3)`` about the fixed x, then y, then z axes
    (``q_z ⊗ q_y ⊗ q_x``, scipy's ``from_euler("xyz", ...)``)."""
    a = np.asarray(angles, dtype=float)
    half = 0.5 * a
    one = np.zeros(a.shape[:-1] + (4,))
    qx, qy, qz = one.copy(), one.copy(), one.copy()
    qx[..., 0], qx[..., 1] = np.cos(half[..., 0]), np.sin(half[..., 0])
    qy[..., 0], qy[..., 2] = np.cos(half[..., 1]), np.sin(half[..., 1])
    qz[..., 0], qz[..., 3] = np.cos(half[..., 2]), np.sin(half[..., 2])
    return multiply(qz, multiply(qy, qx))


def yaw_of(q: np.ndarray) -> np.ndarray:
    """Heading (rad) of ``q``: the yaw of its z-y-x Euler decomposition."""
    q = _check(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.arctan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


def split_yaw(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(q_yaw, q_rp)`` with ``q = q_yaw ⊗ q_rp``: the heading alone, and the roll and
    pitch that remain once the heading is taken out."""
    q = normalize(q)
    heading = from_yaw(yaw_of(q))
    return heading, multiply(conjugate(heading), q)


def relative_to_heading(body_quat: np.ndarray, base_quat: np.ndarray) -> np.ndarray:
    """Orientation of bodies ``(..., K, 4)`` in the heading frame of ``base_quat`` ``(..., 4)``."""
    body, base = normalize(body_quat), normalize(base_quat)
    heading = from_yaw(yaw_of(base))[..., None, :]
    return multiply(conjugate(heading), body)


def distance(a: np.ndarray, b: np.ndarray, kind: str = "one_minus_dot_squared") -> np.ndarray:
    """Distance between orientations ``a`` and ``b`` (``q`` and ``-q`` are the same one).

    ``one_minus_dot_squared``: ``1 − ⟨a, b⟩²``, 0 for the same orientation and 1 for two
    half a turn apart; equal to ``sin²(θ/2)`` for a rotation angle ``θ`` between them.
    ``angle``: the rotation angle ``θ = 2·acos|⟨a, b⟩|`` itself, in rad.
    """
    a, b = normalize(a), normalize(b)
    dot = np.clip(np.abs(np.sum(a * b, axis=-1)), 0.0, 1.0)
    if kind == "one_minus_dot_squared":
        return 1.0 - dot * dot
    if kind == "angle":
        return 2.0 * np.arccos(dot)
    raise ValueError(f"unknown quaternion distance {kind!r}; choose one of {', '.join(DISTANCES)}")
