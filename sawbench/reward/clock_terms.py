"""The terms of the periodic clock reward, the paper's baseline, as pure vectorized functions.

The paper compares its Single Contact controller with a "Clock Based RL" controller
"trained using a state-of-the-art clock-based [Siekmann et al., "Sim-to-real learning of
all common bipedal gaits via periodic reward composition"] reward function", whose
framework "incentivizes low foot velocities in standing mode". It gives no formula; the
published clock policy was trained by the authors' own code (osudrl/roadrunner,
``env/rewards/locomotion_linear_clock_reward/``, ``reward_name:
locomotion_linear_clock_reward`` in the policy's ``experiment.info``), and these terms
follow it (docs/reward.md, "The periodic clock baseline"). Each returns the value before
weighting, ``e^{-scale·cost}``, of the state's leading shape:

- velocity: ``|v − c|`` in the world frame per axis, with the command turned by the
  commanded heading, 0 within a dead zone of 0.05 m/s;
- orientation: ``qd(q_base, q_target)`` against upright at the commanded heading, 0 below 0.005;
- per foot: the clock's swing value ``s`` (0 in stance, 1 in swing, a piecewise linear
  clock) weighs the ground reaction force (``s·F/75``) against the foot's speed
  (``(1 − s)·|(v, ω)|``), and the swing clock with a slower transition weighs the squared
  error of the foot's height against a clearance that grows with ``c_x``;
- each foot's orientation against flat at the commanded heading;
- the hip roll and yaw actions, the mean action change, the hip roll and yaw torques and
  the base's horizontal acceleration.
"""
from __future__ import annotations

import numpy as np

from . import quaternions as quat
from .state import RewardState, RewardTargets

LEFT, RIGHT = 0, 1


def linear_clock(phase: np.ndarray, swing_ratio: float, shift: float, transition: float) -> np.ndarray:
    """The swing value of one foot at ``phase`` (cycles): 0 in stance, rising linearly to 1 over
    half of ``transition`` × the swing time, 1 in swing, back to 0 by the end of the cycle."""
    p = np.mod(np.asarray(phase, dtype=float) + shift, 1.0)
    trans = swing_ratio * transition
    x = [0.0, 1.0 - swing_ratio, 1.0 - swing_ratio + trans / 2, 1.0 - trans / 2, 1.0]
    return np.interp(p, x, [0.0, 0.0, 1.0, 1.0, 0.0])


def _dead(x: np.ndarray, zone: float) -> np.ndarray:
    return np.where(x < zone, 0.0, x)


def _planar(state: RewardState) -> tuple[np.ndarray, np.ndarray]:
    """World-frame base velocity and commanded velocity (turned by the commanded heading), ``(..., 2)``."""
    yaw = quat.yaw_of(state.base_quat)
    c, s = np.cos(yaw), np.sin(yaw)
    vx, vy = state.base_vel_xy[..., 0], state.base_vel_xy[..., 1]
    v = np.stack([c * vx - s * vy, s * vx + c * vy], axis=-1)
    ch, sh = np.cos(state.heading_target), np.sin(state.heading_target)
    cx, cy = state.command[..., 0], state.command[..., 1]
    return v, np.stack([ch * cx - sh * cy, sh * cx + ch * cy], axis=-1)


def _velocity(state: RewardState, axis: int, scale: float, deadzone_mps: float) -> np.ndarray:
    v, c = _planar(state)
    return np.exp(-scale * _dead(np.abs(v[..., axis] - c[..., axis]), deadzone_mps))


def clock_x_velocity(state: RewardState, scale: float = 2.0, deadzone_mps: float = 0.05) -> np.ndarray:
    """``e^{-2·|v_x − c_x|}`` (world frame, 0 within the dead zone)."""
    return _velocity(state, 0, scale, deadzone_mps)


def clock_y_velocity(state: RewardState, scale: float = 2.0, deadzone_mps: float = 0.05) -> np.ndarray:
    """``e^{-2·|v_y − c_y|}`` (world frame, 0 within the dead zone)."""
    return _velocity(state, 1, scale, deadzone_mps)


def clock_orientation(state: RewardState, scale: float = 30.0, deadzone: float = 0.005) -> np.ndarray:
    """``e^{-30·qd(q_base, q_target)}``: the base against upright at the commanded heading."""
    err = quat.distance(state.base_quat, quat.from_yaw(state.heading_target))
    return np.exp(-scale * _dead(err, deadzone))


def _foot_force_velocity(state, foot, scale, force_scale_n, transition, swing_ratio, period_shifts):
    swing = linear_clock(state.clock_phase, swing_ratio, period_shifts[foot], transition)
    speed = np.sqrt(np.sum(state.feet_lin_vel[..., foot, :] ** 2 + state.feet_ang_vel[..., foot, :] ** 2, axis=-1))
    return np.exp(-scale * (swing * state.feet_force[..., foot] / force_scale_n + (1.0 - swing) * speed))


def clock_left_foot_force_velocity(state: RewardState, scale: float = 1.0, force_scale_n: float = 75.0,
                                   transition: float = 0.2, swing_ratio: float = 0.5,
                                   period_shifts: tuple = (0.0, 0.5)) -> np.ndarray:
    """``e^{-(s·F/75 + (1 − s)·|(v, ω)|)}`` of the left foot: no force in swing, no motion in stance."""
    return _foot_force_velocity(state, LEFT, scale, force_scale_n, transition, swing_ratio, period_shifts)


def clock_right_foot_force_velocity(state: RewardState, scale: float = 1.0, force_scale_n: float = 75.0,
                                    transition: float = 0.2, swing_ratio: float = 0.5,
                                    period_shifts: tuple = (0.0, 0.5)) -> np.ndarray:
    """The left foot's term for the right foot."""
    return _foot_force_velocity(state, RIGHT, scale, force_scale_n, transition, swing_ratio, period_shifts)


def swing_height(command: np.ndarray, height_m: float = 0.1, max_height_m: float = 0.3) -> np.ndarray:
    """The swing foot's clearance target: ``height_m`` up to 1 m/s forward, then rising by
    0.1 m per m/s to ``max_height_m`` at 3 m/s."""
    cx = np.asarray(command, dtype=float)[..., 0]
    ramp = height_m + (max_height_m - height_m) * (cx - 1.0) / 2.0
    return np.where(cx <= 1.0, height_m, np.where(cx <= 3.0, ramp, max_height_m))


def _foot_height(state, targets, foot, scale, transition, height_m, max_height_m, swing_ratio, period_shifts):
    swing = linear_clock(state.clock_phase, swing_ratio, period_shifts[foot], transition)
    clearance = (state.base_height + state.feet_pos[..., foot, 2]) - (targets.base_height_m + targets.feet_pos_m[foot, 2])
    err = (swing_height(state.command, height_m, max_height_m) - clearance) ** 2
    return np.exp(-scale * swing * err)


def clock_left_foot_height(state: RewardState, targets: RewardTargets, scale: float = 40.0, transition: float = 0.7,
                           height_m: float = 0.1, max_height_m: float = 0.3, swing_ratio: float = 0.5,
                           period_shifts: tuple = (0.0, 0.5)) -> np.ndarray:
    """``e^{-40·s·(h_target − h)²}`` of the left foot, ``h`` its height above its standing height."""
    return _foot_height(state, targets, LEFT, scale, transition, height_m, max_height_m, swing_ratio, period_shifts)


def clock_right_foot_height(state: RewardState, targets: RewardTargets, scale: float = 40.0, transition: float = 0.7,
                            height_m: float = 0.1, max_height_m: float = 0.3, swing_ratio: float = 0.5,
                            period_shifts: tuple = (0.0, 0.5)) -> np.ndarray:
    """The left foot's term for the right foot."""
    return _foot_height(state, targets, RIGHT, scale, transition, height_m, max_height_m, swing_ratio, period_shifts)


def _foot_orientation(state, targets, foot, scale):
    yaw = quat.yaw_of(state.base_quat)
    rpy = state.feet_rpy[..., foot, :]
    foot_q = quat.multiply(quat.from_yaw(yaw), quat.from_euler_xyz(rpy))
    flat = quat.multiply(quat.from_yaw(state.heading_target), quat.from_euler_xyz(targets.feet_rpy_rad[foot]))
    return np.exp(-scale * quat.distance(foot_q, flat))


def clock_left_foot_orientation(state: RewardState, targets: RewardTargets, scale: float = 20.0) -> np.ndarray:
    """``e^{-20·qd(q_foot, q_target)}``: the left foot flat (its standing orientation) at the commanded heading."""
    return _foot_orientation(state, targets, LEFT, scale)


def clock_right_foot_orientation(state: RewardState, targets: RewardTargets, scale: float = 20.0) -> np.ndarray:
    """The left foot's term for the right foot."""
    return _foot_orientation(state, targets, RIGHT, scale)


def _hips(targets: RewardTargets, what: str) -> list[int]:
    if not targets.hip_index:
        raise ValueError(f"{what}: the robot's targets name no hip roll and yaw joints (RewardTargets.hip_index)")
    return list(targets.hip_index)


def clock_hip_action(state: RewardState, targets: RewardTargets, scale: float = 1.0) -> np.ndarray:
    """``e^{-Σ|a − a_0|}`` over the hip roll and yaw joints (``a_0``: the setpoints of a zero action)."""
    hips = _hips(targets, "clock_hip_action")
    zero = targets.default_action_rad if targets.default_action_rad.size else np.zeros(state.action.shape[-1])
    return np.exp(-scale * np.abs(state.action[..., hips] - zero[hips]).sum(axis=-1))


def clock_action_difference(state: RewardState, scale: float = 8.0) -> np.ndarray:
    """``e^{-8·mean|a_t − a_{t−1}|}``."""
    return np.exp(-scale * np.abs(state.action - state.prev_action).mean(axis=-1))


def clock_hip_torque(state: RewardState, targets: RewardTargets, scale: float = 0.075) -> np.ndarray:
    """``e^{-0.075·mean|τ|}`` over the hip roll and yaw motors (N·m)."""
    hips = _hips(targets, "clock_hip_torque")
    return np.exp(-scale * np.abs(state.motor_torque[..., hips]).mean(axis=-1))


def clock_base_acceleration(state: RewardState, scale: float = 1.0) -> np.ndarray:
    """``e^{-‖b_xy‖}``: the base's horizontal acceleration (m/s²)."""
    return np.exp(-scale * np.linalg.norm(state.base_acc[..., :2], axis=-1))


def clock_base_rotation(state: RewardState, scale: float = 2.0, as_published: bool = True) -> np.ndarray:
    """``e^{-2·‖ω‖}`` of the base's angular velocity; ``as_published``: 1, as the authors' code
    computes it (the norm of an empty slice of the 3-element linear velocity)."""
    if as_published:
        return np.ones(state.lead_shape)
    return np.exp(-scale * np.linalg.norm(state.base_ang_vel, axis=-1))


#: The clock terms by name, with whether they read the targets.
CLOCK_TERMS = {
    "clock_x_velocity": (clock_x_velocity, False), "clock_y_velocity": (clock_y_velocity, False),
    "clock_orientation": (clock_orientation, False),
    "clock_left_foot_force_velocity": (clock_left_foot_force_velocity, False),
    "clock_right_foot_force_velocity": (clock_right_foot_force_velocity, False),
    "clock_left_foot_height": (clock_left_foot_height, True), "clock_right_foot_height": (clock_right_foot_height, True),
    "clock_left_foot_orientation": (clock_left_foot_orientation, True),
    "clock_right_foot_orientation": (clock_right_foot_orientation, True),
    "clock_hip_action": (clock_hip_action, True), "clock_action_difference": (clock_action_difference, False),
    "clock_hip_torque": (clock_hip_torque, True), "clock_base_acceleration": (clock_base_acceleration, False),
    "clock_base_rotation": (clock_base_rotation, False),
}
_FOOT = ("feet_force", "feet_lin_vel", "feet_ang_vel", "clock_phase")
#: The optional state fields each clock term reads.
CLOCK_READS = {"clock_left_foot_force_velocity": _FOOT, "clock_right_foot_force_velocity": _FOOT,
               "clock_left_foot_height": ("clock_phase",), "clock_right_foot_height": ("clock_phase",),
               "clock_base_rotation": ("base_ang_vel",)}
