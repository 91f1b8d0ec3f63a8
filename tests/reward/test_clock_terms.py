"""The periodic clock reward: the shipped spec's numbers, the linear clock and each term by hand."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sawbench.reward import RewardState, RewardTargets, clock_reward_spec, compute_reward
from sawbench.reward.clock_terms import linear_clock, swing_height


def test_the_spec_carries_the_authors_weights_and_scales():
    # osudrl/roadrunner env/rewards/locomotion_linear_clock_reward/reward_weight.json
    expected = {"clock_x_velocity": (0.1, 2.0), "clock_y_velocity": (0.1, 2.0), "clock_orientation": (0.1, 30.0),
                "clock_left_foot_force_velocity": (0.1, 1.0), "clock_right_foot_force_velocity": (0.1, 1.0),
                "clock_left_foot_height": (0.1, 40.0), "clock_right_foot_height": (0.1, 40.0),
                "clock_left_foot_orientation": (0.025, 20.0), "clock_right_foot_orientation": (0.025, 20.0),
                "clock_hip_action": (0.1, 1.0), "clock_base_acceleration": (0.025, 1.0),
                "clock_base_rotation": (0.025, 2.0), "clock_action_difference": (0.05, 8.0),
                "clock_hip_torque": (0.05, 0.075)}
    terms = clock_reward_spec().used_terms()
    assert {k: (t.weight, t.scale) for k, t in terms.items()} == expected
    assert sum(t.weight for t in terms.values()) == pytest.approx(1.0)


def test_the_linear_clock_by_hand():
    # cycle 1, swing ratio 0.4, transition 0.2 (periodicclock.py's docstring example):
    # 0 until 0.6, rising to 1 at 0.64, 1 until 0.96, back to 0 at 1.0
    p = np.array([0.0, 0.3, 0.6, 0.62, 0.64, 0.8, 0.96, 0.98, 0.999])
    np.testing.assert_allclose(linear_clock(p, 0.4, 0.0, 0.2), [0, 0, 0, 0.5, 1, 1, 1, 0.5, 0.025], atol=1e-9)
    # the right foot, half a cycle later
    np.testing.assert_allclose(linear_clock(np.array([0.1, 0.3]), 0.4, 0.5, 0.2), [0, 1.0], atol=1e-9)
    np.testing.assert_allclose(swing_height(np.array([[0.5, 0, 0], [2.0, 0, 0], [4.0, 0, 0]])), [0.1, 0.2, 0.3])


def _state(**over):
    base = dict(command=[1.0, 0.0, 0.0], base_vel_xy=[0.9, 0.2], base_quat=[1, 0, 0, 0], heading_target=0.0,
                base_height=0.9, base_acc=[3.0, 4.0, 9.0], time_since_single_contact=0.0,
                feet_touchdown=[False, False], feet_air_time=[0.0, 0.0], feet_rpy=np.zeros((2, 3)),
                feet_pos=[[0.0, 0.1, -0.85], [0.0, -0.1, -0.9]], arm_qpos=np.zeros(0),
                action=[0.1, -0.2, 0.3, 0.0], prev_action=[0.0, 0.0, 0.3, 0.4], motor_torque=[10.0, -20.0, 5.0, 0.0],
                feet_force=[300.0, 0.0], feet_lin_vel=[[0.0, 0.0, 0.0], [0.6, 0.0, 0.8]],
                feet_ang_vel=np.zeros((2, 3)), clock_phase=0.25)
    base.update(over)
    return RewardState(**base)


TARGETS = RewardTargets(base_height_m=0.9, torque_max_nm=100.0, feet_pos_m=[[0, 0.1, -0.9], [0, -0.1, -0.9]],
                        default_action_rad=[0.0, 0.0, 0.3, 0.0], hip_index=(0, 1))


def test_every_term_by_hand():
    r = compute_reward(clock_reward_spec(), _state(), TARGETS).terms
    assert r["clock_x_velocity"] == pytest.approx(math.exp(-2 * 0.1))
    assert r["clock_y_velocity"] == pytest.approx(math.exp(-2 * 0.2))
    assert r["clock_orientation"] == pytest.approx(1.0)                      # upright, at the commanded heading
    # phase 0.25: the left foot (shift 0) stands, the right (shift 0.5, at 0.75) swings
    assert r["clock_left_foot_force_velocity"] == pytest.approx(1.0)         # standing still: no cost for force
    assert r["clock_right_foot_force_velocity"] == pytest.approx(1.0)        # swinging with no force: no cost
    left_height = 0.05                                                       # 5 cm above its standing height
    assert r["clock_left_foot_height"] == pytest.approx(1.0)                 # in stance the height is free
    assert r["clock_right_foot_height"] == pytest.approx(math.exp(-40 * 0.1 ** 2))   # swing foot on the floor
    assert left_height > 0
    assert r["clock_left_foot_orientation"] == pytest.approx(1.0)
    assert r["clock_hip_action"] == pytest.approx(math.exp(-(0.1 + 0.2)))
    assert r["clock_action_difference"] == pytest.approx(math.exp(-8 * (0.1 + 0.2 + 0.0 + 0.4) / 4))
    assert r["clock_hip_torque"] == pytest.approx(math.exp(-0.075 * 15.0))
    assert r["clock_base_acceleration"] == pytest.approx(math.exp(-5.0))
    assert r["clock_base_rotation"] == 1.0                                   # as the authors' code computes it
    # the swing clock weighs force, the stance clock foot speed: swap the feet's readings
    swapped = compute_reward(clock_reward_spec(), _state(feet_force=[0.0, 300.0],
                                                         feet_lin_vel=[[0.6, 0.0, 0.8], [0, 0, 0]]), TARGETS).terms
    assert swapped["clock_left_foot_force_velocity"] == pytest.approx(math.exp(-1.0))      # stance foot moving 1 m/s
    assert swapped["clock_right_foot_force_velocity"] == pytest.approx(math.exp(-4.0))     # swing foot loaded 300 N


def test_velocity_dead_zone_and_world_frame():
    # turned by 90 degrees, walking at the commanded heading: world frame command (0, 1)
    q = [math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)]
    r = compute_reward(clock_reward_spec(), _state(base_quat=q, heading_target=math.pi / 2,
                                                   base_vel_xy=[1.03, 0.0]), TARGETS).terms
    assert r["clock_x_velocity"] == 1.0 and r["clock_y_velocity"] == 1.0      # errors under 0.05: none
