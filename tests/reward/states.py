"""A neutral reward state (every dense term at 1) and targets, to perturb one field at a time."""
from __future__ import annotations

import numpy as np

from sawbench.reward import RewardState, RewardTargets

TARGETS = RewardTargets(
    base_height_m=0.9,
    torque_max_nm=[100.0, 50.0],
    feet_pos_m=[[0.0, 0.1, -0.9], [0.0, -0.1, -0.9]],
    feet_rpy_rad=[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
    arm_qpos_rad=[0.1, -0.2],
)


def neutral(**overrides) -> RewardState:
    """Walking forward at 1 m/s exactly as commanded, upright, on target, no touchdown."""
    fields = dict(
        command=[1.0, 0.0, 0.0], base_vel_xy=[1.0, 0.0], base_quat=[1.0, 0.0, 0.0, 0.0],
        heading_target=0.0, base_height=0.9, base_acc=[0.0, 0.0, 0.0], time_since_single_contact=0.0,
        feet_touchdown=[False, False], feet_air_time=[0.0, 0.0], feet_rpy=np.zeros((2, 3)),
        feet_pos=TARGETS.feet_pos_m, arm_qpos=TARGETS.arm_qpos_rad, action=[0.1, 0.2, -0.3],
        prev_action=[0.1, 0.2, -0.3], motor_torque=[0.0, 0.0],
    )
    fields.update(overrides)
    return RewardState(**fields)


def quat_zyx(yaw: float = 0.0, pitch: float = 0.0, roll: float = 0.0) -> np.ndarray:
    """q_z(yaw) ⊗ q_y(pitch) ⊗ q_x(roll), multiplied out by hand for the tests."""
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    return np.array([cy * cp * cr + sy * sp * sr,
                     cy * cp * sr - sy * sp * cr,
                     cy * sp * cr + sy * cp * sr,
                     sy * cp * cr - cy * sp * sr])
