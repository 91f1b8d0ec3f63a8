"""The reward's NumPy quaternion algebra against scipy's Rotation on random orientations."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from sawbench.reward import quaternions as quat


def _wxyz(rot: Rotation) -> np.ndarray:
    return np.roll(rot.as_quat(), 1, axis=-1)


def _same(a: np.ndarray, b: np.ndarray) -> None:
    """Equal orientations (q and −q are the same one)."""
    sign = np.sign(np.sum(a * b, axis=-1, keepdims=True))
    np.testing.assert_allclose(a, sign * b, atol=1e-12)


ROTS = Rotation.random(500, random_state=3)
Q = _wxyz(ROTS)


def test_product_conjugate_and_rotation():
    other = Rotation.random(500, random_state=4)
    _same(quat.multiply(Q, _wxyz(other)), _wxyz(ROTS * other))
    _same(quat.conjugate(Q), _wxyz(ROTS.inv()))
    v = np.random.default_rng(0).normal(size=(500, 3))
    np.testing.assert_allclose(quat.rotate(Q, v), ROTS.apply(v), atol=1e-12)


def test_euler_angles_yaw_and_the_split():
    ypr = ROTS.as_euler("ZYX")
    np.testing.assert_allclose(quat.euler_zyx(Q), ypr[:, ::-1], atol=1e-9)
    np.testing.assert_allclose(quat.yaw_of(Q), ypr[:, 0], atol=1e-12)
    q_yaw, q_rp = quat.split_yaw(Q)
    _same(q_yaw, _wxyz(Rotation.from_euler("Z", ypr[:, :1])))
    _same(quat.multiply(q_yaw, q_rp), Q)
    assert np.abs(quat.yaw_of(q_rp)).max() < 1e-12                   # no heading left


def test_constructors():
    a = np.random.default_rng(1).uniform(-1, 1, (50, 3))
    _same(quat.from_yaw(a[:, 2]), _wxyz(Rotation.from_euler("Z", a[:, 2:])))
    _same(quat.from_roll_pitch(a[:, 0], a[:, 1]), _wxyz(Rotation.from_euler("YX", a[:, [1, 0]])))
    _same(quat.from_euler_xyz(a), _wxyz(Rotation.from_euler("xyz", a)))


def test_relative_to_heading_and_distances():
    feet = Rotation.random(1000, random_state=5)
    body = _wxyz(feet).reshape(500, 2, 4)
    heading = Rotation.from_euler("Z", ROTS.as_euler("ZYX")[:, :1])
    expected = _wxyz(Rotation.concatenate([heading, heading]).inv() * Rotation.concatenate(
        [feet[0::2], feet[1::2]]))
    got = quat.relative_to_heading(body, Q)
    _same(np.concatenate([got[:, 0], got[:, 1]]), expected)
    angle = (ROTS.inv() * feet[:500]).magnitude()
    np.testing.assert_allclose(quat.distance(Q, _wxyz(feet[:500]), "angle"), angle, atol=1e-6)
    np.testing.assert_allclose(quat.distance(Q, _wxyz(feet[:500])), np.sin(angle / 2) ** 2, atol=1e-12)
