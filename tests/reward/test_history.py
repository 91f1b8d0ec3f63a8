"""The history-dependent fields: hand-counted examples, and traces against step-by-step tracking."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sawbench.reward import ContactTracker
from sawbench.reward import history as H

from .states import quat_zyx

DT = 0.02
# left, right contact over 8 samples: both, left, both, both, none, none, right, both
CONTACT = np.array([[1, 1], [1, 0], [1, 1], [1, 1], [0, 0], [0, 0], [0, 1], [1, 1]], dtype=bool)


def test_time_since_single_contact_by_hand():
    since = H.time_since_single_contact_series(CONTACT, DT)
    # single contact at samples 1 and 6; none before sample 1
    want = [math.inf, 0, 1 * DT, 2 * DT, 3 * DT, 4 * DT, 0, 1 * DT]
    assert since == pytest.approx(want)


def test_touchdowns_and_air_time_by_hand():
    touchdown, air = H.touchdown_series(CONTACT, DT)
    # right lifts at 1, lands at 2 (one sample in the air): 0.02 s
    # left lifts at 4, lands at 7 (samples 4, 5, 6): 0.06 s; right lifts at 4, lands at 6: 0.04 s
    assert touchdown.tolist() == [[0, 0], [0, 0], [0, 1], [0, 0], [0, 0], [0, 0], [0, 1], [1, 0]]
    assert air[2, 1] == pytest.approx(DT) and air[6, 1] == pytest.approx(2 * DT) and air[7, 0] == pytest.approx(3 * DT)
    assert air.sum() == pytest.approx(6 * DT)          # nothing anywhere else


def test_a_foot_in_the_air_from_the_start_counts_from_sample_zero():
    contact = np.array([[0, 1], [0, 1], [1, 1]], dtype=bool)
    touchdown, air = H.touchdown_series(contact, DT)
    assert touchdown[2, 0] and air[2, 0] == pytest.approx(2 * DT)
    assert not touchdown[0].any()


def test_the_tracker_equals_the_trace_functions():
    rng = np.random.default_rng(3)
    contact = rng.random((300, 4, 2)) < 0.6                    # 300 steps, 4 robots
    since = H.time_since_single_contact_series(contact, DT)
    touchdown, air = H.touchdown_series(contact, DT)
    tracker = ContactTracker(DT, shape=(4,))
    for t in range(300):
        s, td, a = tracker.update(contact[t])
        np.testing.assert_allclose(s, since[t], atol=1e-9)
        assert (td == touchdown[t]).all()
        np.testing.assert_allclose(a, air[t], atol=1e-9)


def test_the_tracker_resets_some_robots():
    tracker = ContactTracker(DT, shape=(2,))
    tracker.update(np.array([[1, 0], [1, 0]], dtype=bool))
    tracker.update(np.array([[0, 0], [0, 0]], dtype=bool))
    tracker.reset(np.array([True, False]))
    since, _, _ = tracker.update(np.array([[1, 1], [1, 1]], dtype=bool))
    assert since[0] == math.inf and since[1] == pytest.approx(2 * DT)
    with pytest.raises(ValueError, match="expected shape"):
        tracker.update(np.ones((3, 2), dtype=bool))


def test_heading_target_integrates_the_yaw_command():
    c = np.array([0.5, 0.5, -0.25, 0.0])
    # heading at sample t = 0.3 + dt·Σ_{k<t} c[k]: 0.3, 0.3 + 0.01, 0.3 + 0.02, 0.3 + 0.015
    assert H.heading_target(c, DT, 0.3) == pytest.approx([0.3, 0.31, 0.32, 0.315])


def test_previous_and_acceleration():
    v = np.array([[0.0, 1.0], [0.1, 1.0], [0.3, 0.9]])
    assert H.previous_series(v).tolist() == [[0.0, 1.0], [0.0, 1.0], [0.1, 1.0]]
    # (0.1 − 0)/0.02 = 5, (0.3 − 0.1)/0.02 = 10, (0.9 − 1.0)/0.02 = −5
    assert H.acceleration_series(v, DT) == pytest.approx(np.array([[0, 0], [5, 0], [10, -5]]))


def test_heading_frame_conversions():
    q = quat_zyx(yaw=math.pi / 2)
    # facing world +y: a world +x velocity is to the robot's right (−y in its heading frame)
    assert H.to_heading_frame(np.array([1.0, 0.0, 0.2]), q) == pytest.approx([0.0, -1.0, 0.2], abs=1e-12)
    # a base pitched by 0.3 does not change the heading frame
    assert H.to_heading_frame(np.array([1.0, 0.0]), quat_zyx(yaw=math.pi / 2, pitch=0.3)) == pytest.approx([0, -1], abs=1e-12)
    # a foot yawed 0.7 in the world, roll 0.1, on a base yawed 0.5: 0.2 relative yaw
    feet = np.stack([quat_zyx(yaw=0.7, roll=0.1), quat_zyx(yaw=0.5)])
    rpy = H.rpy_in_heading_frame(feet, quat_zyx(yaw=0.5, pitch=0.4))
    np.testing.assert_allclose(rpy, [[0.1, 0.0, 0.2], [0.0, 0.0, 0.0]], atol=1e-12)


def test_contact_of_the_wrong_shape_is_refused():
    with pytest.raises(ValueError, match=r"\(\.\.\., 2\)"):
        H.touchdown_series(np.ones((5, 3), dtype=bool), DT)
