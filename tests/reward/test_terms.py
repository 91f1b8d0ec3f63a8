"""Each Table I term against values computed by hand from the paper's formulas."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sawbench.reward import terms as T

from .states import TARGETS, neutral, quat_zyx


def test_the_neutral_state_earns_one_on_every_dense_term():
    s = neutral()
    for name in ("x_velocity", "y_velocity", "yaw_orientation", "feet_contact", "base_acceleration",
                 "action_difference"):
        assert getattr(T, name)(s) == pytest.approx(1.0), name
    for name in ("roll_pitch_orientation", "base_height", "feet_orientation", "arm", "torque"):
        assert getattr(T, name)(s, TARGETS) == pytest.approx(1.0), name
    assert T.feet_position(s, TARGETS) == 1.0      # not standing: constant 1
    assert T.feet_airtime(s) == 0.0                # walking, no touchdown this step


def test_velocity_while_walking_is_a_squared_error():
    s = neutral(command=[1.0, 0.0, 0.0], base_vel_xy=[0.8, 0.1])
    # x: v − c = 0.8 − 1.0 = −0.2; (−0.2)² = 0.04; e^(−5·0.04) = e^(−0.2)
    assert T.x_velocity(s) == pytest.approx(math.exp(-0.2))
    # y: v − c = 0.1 − 0 = 0.1; 0.1² = 0.01; e^(−5·0.01) = e^(−0.05)
    assert T.y_velocity(s) == pytest.approx(math.exp(-0.05))


def test_velocity_while_standing_follows_the_chosen_reading():
    s = neutral(command=[0.0, 0.0, 0.0], base_vel_xy=[-0.1, 0.2])
    # abs (our reading): x e^(−5·|−0.1|) = e^(−0.5); y e^(−5·0.2) = e^(−1)
    assert T.x_velocity(s) == pytest.approx(math.exp(-0.5))
    assert T.y_velocity(s) == pytest.approx(math.exp(-1.0))
    # literal (as printed): x e^(−5·(−0.1)) = e^(0.5) > 1, the reason we do not take it
    assert T.x_velocity(s, standing_form="literal") == pytest.approx(math.exp(0.5))
    assert T.y_velocity(s, standing_form="literal") == pytest.approx(math.exp(-1.0))
    # square: e^(−5·0.01) = e^(−0.05)
    assert T.x_velocity(s, standing_form="square") == pytest.approx(math.exp(-0.05))
    with pytest.raises(ValueError, match="standing_form"):
        T.x_velocity(s, standing_form="cube")


def test_yaw_orientation_uses_one_minus_dot_squared():
    # base yawed 0.1 rad and pitched 0.2 rad; commanded heading 0
    s = neutral(base_quat=quat_zyx(yaw=0.1, pitch=0.2), heading_target=0.0)
    # q_yaw = (cos 0.05, 0, 0, sin 0.05), c_yaw = (1, 0, 0, 0): <q, c> = cos 0.05
    qd = 1 - math.cos(0.05) ** 2                                  # = sin²(0.05) = 0.0024979
    assert qd == pytest.approx(0.0024979, abs=1e-7)
    assert T.yaw_orientation(s) == pytest.approx(math.exp(-300 * qd))   # = 0.4727
    assert T.yaw_orientation(s) == pytest.approx(0.47266, abs=1e-5)
    # the angle reading: e^(−300·0.1) = e^(−30)
    assert T.yaw_orientation(s, distance="angle") == pytest.approx(math.exp(-30.0))


def test_yaw_orientation_across_the_wrap_and_a_turning_target():
    # yaw 3.1 and target −3.1 are 2π − 6.2 = 0.0832 rad apart, not 6.2
    s = neutral(base_quat=quat_zyx(yaw=3.1), heading_target=-3.1)
    gap = 2 * math.pi - 6.2
    assert T.yaw_orientation(s) == pytest.approx(math.exp(-300 * math.sin(gap / 2) ** 2))


def test_roll_pitch_orientation_ignores_the_heading():
    s = neutral(base_quat=quat_zyx(yaw=1.0, pitch=0.2))
    # q_rp = q_y(0.2) = (cos 0.1, 0, sin 0.1, 0); against upright: 1 − cos² 0.1 = sin² 0.1
    assert T.roll_pitch_orientation(s, TARGETS) == pytest.approx(math.exp(-30 * math.sin(0.1) ** 2))
    # roll and pitch together: q_y(0.2) ⊗ q_x(0.1) = (cos .1 cos .05, cos .1 sin .05, sin .1 cos .05, −sin .1 sin .05)
    s = neutral(base_quat=quat_zyx(yaw=-0.5, pitch=0.2, roll=0.1))
    w = math.cos(0.1) * math.cos(0.05)
    assert T.roll_pitch_orientation(s, TARGETS) == pytest.approx(math.exp(-30 * (1 - w * w)))


def test_feet_contact_grace_period():
    walking = dict(command=[0.5, 0.0, 0.0])
    assert T.feet_contact(neutral(time_since_single_contact=0.0, **walking)) == 1.0
    assert T.feet_contact(neutral(time_since_single_contact=10 * 0.02, **walking)) == 1.0   # t* = t − 0.2: inside
    assert T.feet_contact(neutral(time_since_single_contact=11 * 0.02, **walking)) == 0.0   # 0.22 s: outside
    assert T.feet_contact(neutral(time_since_single_contact=np.inf, **walking)) == 0.0
    # standing: 1 whatever the feet do
    assert T.feet_contact(neutral(time_since_single_contact=np.inf, command=[0.0, 0.0, 0.0])) == 1.0


def test_base_height():
    # |0.85 − 0.9| = 0.05; e^(−20·0.05) = e^(−1)
    assert T.base_height(neutral(base_height=0.85), TARGETS) == pytest.approx(math.exp(-1.0))


def test_feet_airtime_is_sparse():
    # left foot touches down after 0.5 s in the air: 0.5 − 0.4 = 0.1
    s = neutral(feet_touchdown=[True, False], feet_air_time=[0.5, 0.7])  # right's 0.7 is not read
    assert T.feet_airtime(s) == pytest.approx(0.1)
    # both touch down after short flights: (0.3 − 0.4) + (0.35 − 0.4) = −0.15
    s = neutral(feet_touchdown=[True, True], feet_air_time=[0.3, 0.35])
    assert T.feet_airtime(s) == pytest.approx(-0.15)
    # standing: constant 1
    s = neutral(command=[0.0, 0.0, 0.0], feet_touchdown=[True, True], feet_air_time=[0.3, 0.35])
    assert T.feet_airtime(s) == 1.0


def test_feet_orientation_frees_the_yaw_only_when_turning():
    rpy = [[0.1, -0.05, 0.2], [0.0, 0.0, -0.1]]
    # not turning: |0.1| + |−0.05| + |0.2| + 0 + 0 + |−0.1| = 0.45
    assert T.feet_orientation(neutral(feet_rpy=rpy, command=[1.0, 0.0, 0.0]), TARGETS) == pytest.approx(math.exp(-0.45))
    # turning (|c_yaw| = 0.3 > 0): roll and pitch only, 0.1 + 0.05 = 0.15
    assert T.feet_orientation(neutral(feet_rpy=rpy, command=[0.0, 0.0, 0.3]), TARGETS) == pytest.approx(math.exp(-0.15))
    # a yaw of 2π − 0.1 is 0.1 away from 0
    assert T.feet_orientation(neutral(feet_rpy=[[0, 0, 2 * math.pi - 0.1], [0, 0, 0]]), TARGETS) == pytest.approx(math.exp(-0.1))


def test_feet_position_only_while_standing():
    pos = np.array(TARGETS.feet_pos_m) + [[0.03, 0.04, 0.5], [0.0, 0.0, 0.0]]
    # standing, xy: sqrt(0.03² + 0.04²) = 0.05; e^(−3·0.05) = e^(−0.15)
    s = neutral(command=[0.0, 0.0, 0.0], feet_pos=pos)
    assert T.feet_position(s, TARGETS) == pytest.approx(math.exp(-0.15))
    # xyz: sqrt(0.0025 + 0.25) = 0.50249
    assert T.feet_position(s, TARGETS, axes="xyz") == pytest.approx(math.exp(-3 * math.sqrt(0.2525)))
    # walking: 1
    assert T.feet_position(neutral(feet_pos=pos), TARGETS) == 1.0


def test_arm():
    # ‖(0.3, 0.4)‖ = 0.5; e^(−3·0.5) = e^(−1.5)
    arm = np.array(TARGETS.arm_qpos_rad) + [0.3, 0.4]
    assert T.arm(neutral(arm_qpos=arm), TARGETS) == pytest.approx(math.exp(-1.5))
    with pytest.raises(ValueError, match="arm joints"):
        T.arm(neutral(arm_qpos=[0.0]), TARGETS)


def test_base_acceleration_action_difference_and_torque():
    # |1| + |−2| + |3| = 6; e^(−0.01·6)
    assert T.base_acceleration(neutral(base_acc=[1.0, -2.0, 3.0])) == pytest.approx(math.exp(-0.06))
    # |0.1 − 0| + |0.2 − 0.5| + |−0.3 + 0.3| = 0.4; e^(−0.02·0.4)
    s = neutral(action=[0.1, 0.2, -0.3], prev_action=[0.0, 0.5, -0.3])
    assert T.action_difference(s) == pytest.approx(math.exp(-0.008))
    # (|50|/100 + |−25|/50) / 2 = 0.5; e^(−0.02·0.5)
    assert T.torque(neutral(motor_torque=[50.0, -25.0]), TARGETS) == pytest.approx(math.exp(-0.01))


def test_standing_is_the_zero_command_only():
    assert list(T.is_standing(np.array([[0, 0, 0], [0, 0, 0.1], [1e-12, 0, 0]]))) == [True, False, False]


def test_roll_pitch_against_a_leaning_target():
    from sawbench.reward import RewardTargets
    leaning = RewardTargets(base_height_m=0.9, torque_max_nm=[1.0], feet_pos_m=TARGETS.feet_pos_m,
                            base_roll_pitch_rad=[0.0, 0.2])
    # a base pitched exactly as the target: distance 0
    assert T.roll_pitch_orientation(neutral(base_quat=quat_zyx(yaw=0.7, pitch=0.2)), leaning) == pytest.approx(1.0)
    # pitched 0.2 against a 0.2 target, rolled 0.1 more: the rotation between them is the 0.1 roll,
    # <q_y(.2)q_x(.1), q_y(.2)> = cos 0.05, qd = sin² 0.05
    s = neutral(base_quat=quat_zyx(pitch=0.2, roll=0.1))
    assert T.roll_pitch_orientation(s, leaning) == pytest.approx(math.exp(-30 * math.sin(0.05) ** 2))
