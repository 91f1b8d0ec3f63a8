"""Orientation helpers of the reward, vectorized over any leading axes.

Quaternions are ``(w, x, y, z)``, scalar first (MuJoCo's order), and rotate body
coordinates into world coordinates; every function takes arrays of shape ``(..., 4)``.
The rotation algebra (products, inverses, Euler angles) is scipy's
:class:`scipy.spatial.transform.Rotation`, a maintained and tested implementation that
sawbench already depends on; only the two quaternion distances are written out here,
because the reward's reading of ``qd`` is exactly that formula.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

#: Names of the quaternion distances a :class:`~sawbench.reward.spec.RewardSpec` may choose.
DISTANCES = ("one_minus_dot_squared", "angle")


def to_rotation(q: np.ndarray) -> tuple[Rotation, tuple]:
    """``(Rotation of the flattened quaternions, leading shape)`` for ``q`` ``(..., 4)``."""
    q = np.asarray(q, dtype=float)
    if q.ndim < 1 or q.shape[-1] != 4:
        raise ValueError(f"quaternion: expected shape (..., 4) as (w, x, y, z), got {q.shape}")
    return Rotation.from_quat(np.roll(q.reshape(-1, 4), -1, axis=-1)), q.shape[:-1]


def from_rotation(rot: Rotation, lead: tuple) -> np.ndarray:
    """``(w, x, y, z)`` quaternions ``lead + (4,)`` of ``rot``."""
    return np.roll(rot.as_quat().reshape(-1, 4), 1, axis=-1).reshape(tuple(lead) + (4,))


def euler_zyx(q: np.ndarray) -> np.ndarray:
    """``(..., 3)`` roll, pitch, yaw (rad) with ``q = q_z(yaw) ⊗ q_y(pitch) ⊗ q_x(roll)``."""
    rot, lead = to_rotation(q)
    yaw_pitch_roll = rot.as_euler("ZYX").reshape(tuple(lead) + (3,))
    return yaw_pitch_roll[..., ::-1]


def from_yaw(yaw: np.ndarray) -> np.ndarray:
    """Rotation by ``yaw`` (rad) about the world z axis."""
    yaw = np.asarray(yaw, dtype=float)
    return from_rotation(Rotation.from_euler("Z", yaw.reshape(-1, 1)), yaw.shape)


def from_roll_pitch(roll: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """Rotation by ``pitch`` about y after ``roll`` about x (``q_y(pitch) ⊗ q_x(roll)``)."""
    roll, pitch = np.broadcast_arrays(np.asarray(roll, dtype=float), np.asarray(pitch, dtype=float))
    angles = np.stack([pitch.reshape(-1), roll.reshape(-1)], axis=-1)
    return from_rotation(Rotation.from_euler("YX", angles), roll.shape)


def yaw_of(q: np.ndarray) -> np.ndarray:
    """Heading (rad) of ``q``: the yaw of its z-y-x Euler decomposition."""
    return euler_zyx(q)[..., 2]


def split_yaw(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(q_yaw, q_rp)`` with ``q = q_yaw ⊗ q_rp``: the heading alone, and the roll and
    pitch that remain once the heading is taken out."""
    rot, lead = to_rotation(q)
    heading = Rotation.from_euler("Z", rot.as_euler("ZYX")[:, :1])
    return from_rotation(heading, lead), from_rotation(heading.inv() * rot, lead)


def relative_to_heading(body_quat: np.ndarray, base_quat: np.ndarray) -> np.ndarray:
    """Orientation of bodies ``(..., K, 4)`` in the heading frame of ``base_quat`` ``(..., 4)``."""
    body, lead = to_rotation(body_quat)
    k = lead[-1] if lead else 1
    base, _ = to_rotation(np.repeat(np.asarray(base_quat, dtype=float)[..., None, :], k, axis=-2))
    heading = Rotation.from_euler("Z", base.as_euler("ZYX")[:, :1])
    return from_rotation(heading.inv() * body, lead)


def distance(a: np.ndarray, b: np.ndarray, kind: str = "one_minus_dot_squared") -> np.ndarray:
    """Distance between orientations ``a`` and ``b`` (``q`` and ``-q`` are the same one).

    ``one_minus_dot_squared``: ``1 − ⟨a, b⟩²``, 0 for the same orientation and 1 for two
    half a turn apart; equal to ``sin²(θ/2)`` for a rotation angle ``θ`` between them.
    ``angle``: the rotation angle ``θ = 2·acos|⟨a, b⟩|`` itself, in rad.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    dot = np.clip(np.abs(np.sum(a * b, axis=-1)), 0.0, 1.0)
    if kind == "one_minus_dot_squared":
        return 1.0 - dot * dot
    if kind == "angle":
        return 2.0 * np.arccos(dot)
    raise ValueError(f"unknown quaternion distance {kind!r}; choose one of {', '.join(DISTANCES)}")
