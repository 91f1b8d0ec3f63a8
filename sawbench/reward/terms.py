"""The terms of Table I of van Marum et al., as pure vectorized functions.

Each term takes a :class:`~sawbench.reward.state.RewardState` (any leading axes), the
robot's :class:`~sawbench.reward.state.RewardTargets` where it needs them, and its own
parameters (the numbers of Table I are the defaults), and returns an array of the state's
leading shape: the term's value before weighting. Symbols follow the table: ``c_s`` is the
standing command, ``qd`` the quaternion distance.

Two sentences of the paper need a reading; both are parameters so a variant can choose:

- the standing branch of the x, y velocity term is printed ``e^{-5·(v_xy − c_xy)}``, with no
  square and no absolute value; read literally it exceeds 1 for any backward drift and
  grows without bound, which no other term of the table does. We read it as
  ``e^{-5·|v_xy − c_xy|}`` (``standing_form="abs"``: a sharper, linear penalty on drift while
  standing); ``"literal"`` computes the printed formula.
- ``qd(·)`` is only named "quaternion distance function". We read it as ``1 − ⟨q1, q2⟩²``
  (``sin²`` of half the angle between them), whose scale fits the weights 300 and 30: a
  0.1 rad heading error gives ``e^{-300·0.0025} = 0.47``; with the angle itself it would be
  ``e^{-30} ≈ 0``. ``distance="angle"`` takes the angle instead.
"""
from __future__ import annotations

import numpy as np

from . import quaternions as quat
from .clock_terms import CLOCK_READS, CLOCK_TERMS
from .state import RewardState, RewardTargets

#: Slack on time comparisons, so 0.2 s computed as 10 × 0.02 s still counts as 0.2 s.
TIME_TOLERANCE_S = 1e-9


def is_standing(command: np.ndarray) -> np.ndarray:
    """``c_s``: the command is ``[0, 0, 0]`` ("standing corresponds to c_u = [0, 0, 0]")."""
    return np.all(np.asarray(command, dtype=float) == 0.0, axis=-1)


def is_turning(command: np.ndarray) -> np.ndarray:
    """``|c_yaw| > 0``: the feet-orientation term leaves the feet's yaw free."""
    return np.abs(np.asarray(command, dtype=float)[..., 2]) > 0.0


def _velocity(state: RewardState, axis: int, scale: float, standing_form: str) -> np.ndarray:
    err = state.base_vel_xy[..., axis] - state.command[..., axis]
    if standing_form == "abs":
        standing = np.exp(-scale * np.abs(err))
    elif standing_form == "literal":
        standing = np.exp(-scale * err)
    elif standing_form == "square":
        standing = np.exp(-scale * err ** 2)
    else:
        raise ValueError(f"velocity: unknown standing_form {standing_form!r} (abs, literal, square)")
    return np.where(is_standing(state.command), standing, np.exp(-scale * err ** 2))


def x_velocity(state: RewardState, scale: float = 5.0, standing_form: str = "abs") -> np.ndarray:
    """``e^{-5·|v_x − c_x|}`` if ``c_s`` (see the module docstring), else ``e^{-5·(v_x − c_x)²}``."""
    return _velocity(state, 0, scale, standing_form)


def y_velocity(state: RewardState, scale: float = 5.0, standing_form: str = "abs") -> np.ndarray:
    """The x velocity term on the lateral axis: ``v_y`` against ``c_y``."""
    return _velocity(state, 1, scale, standing_form)


def yaw_orientation(state: RewardState, scale: float = 300.0, distance: str = "one_minus_dot_squared") -> np.ndarray:
    """``e^{-300·qd(q_yaw, c_yaw)}``: the base's heading alone against the commanded heading."""
    q_yaw, _ = quat.split_yaw(state.base_quat)
    return np.exp(-scale * quat.distance(q_yaw, quat.from_yaw(state.heading_target), distance))


def roll_pitch_orientation(state: RewardState, targets: RewardTargets, scale: float = 30.0,
                           distance: str = "one_minus_dot_squared") -> np.ndarray:
    """``e^{-30·qd(q_rp, c_rp)}``: the base's orientation with its heading taken out, against
    the target roll and pitch (upright unless the targets say otherwise)."""
    _, q_rp = quat.split_yaw(state.base_quat)
    roll, pitch = targets.base_roll_pitch_rad
    return np.exp(-scale * quat.distance(q_rp, quat.from_roll_pitch(roll, pitch), distance))


def feet_contact(state: RewardState, grace_s: float = 0.2) -> np.ndarray:
    """1 if ``c_s``; 1 if exactly one foot was in contact at some ``t* ∈ [t − 0.2, t]``; else 0."""
    recent = state.time_since_single_contact <= grace_s + TIME_TOLERANCE_S
    return np.where(is_standing(state.command) | recent, 1.0, 0.0)


def base_height(state: RewardState, targets: RewardTargets, scale: float = 20.0) -> np.ndarray:
    """``e^{-20·|p_z − c_h|}``."""
    return np.exp(-scale * np.abs(state.base_height - targets.base_height_m))


def feet_airtime(state: RewardState, offset_s: float = 0.4) -> np.ndarray:
    """1 if ``c_s``, else ``Σ_{f ∈ (l, r)} (t_air,f − 0.4)·1_td,f``: at each touchdown, the
    flight's air time minus 0.4 s (negative for short steps), 0 between touchdowns."""
    swing = np.sum((state.feet_air_time - offset_s) * state.feet_touchdown, axis=-1)
    return np.where(is_standing(state.command), 1.0, swing)


def feet_orientation(state: RewardState, targets: RewardTargets, scale: float = 1.0) -> np.ndarray:
    """``e^{-Σ|r_feet,rp − c_feet,rp|}`` if ``|c_yaw| > 0``, else ``e^{-Σ|r_feet,rpy − c_feet,rpy|}``;
    the sums run over both feet and the angles (rad), ``r`` in the heading frame."""
    err = np.abs(_wrap(state.feet_rpy - targets.feet_rpy_rad))
    rp = err[..., :2].sum(axis=(-2, -1))
    rpy = err.sum(axis=(-2, -1))
    return np.exp(-scale * np.where(is_turning(state.command), rp, rpy))


def feet_position(state: RewardState, targets: RewardTargets, scale: float = 3.0, axes: str = "xy") -> np.ndarray:
    """``e^{-3·|p_feet − c_feet|}`` if ``c_s``, else 1. ``|·|`` is read as the Euclidean norm
    of both feet's offsets together, over ``axes`` of the heading frame (horizontal placement
    by default: "loosely define the foot position during stance")."""
    cols = ["xyz".index(a) for a in axes]
    err = (state.feet_pos - targets.feet_pos_m)[..., cols]
    dist = np.sqrt(np.sum(err ** 2, axis=(-2, -1)))
    return np.where(is_standing(state.command), np.exp(-scale * dist), 1.0)


def arm(state: RewardState, targets: RewardTargets, scale: float = 3.0) -> np.ndarray:
    """``e^{-3·‖θ_arm − c_arm‖}`` (Euclidean norm over the arm joints; 1 for a robot without arms)."""
    if state.arm_qpos.shape[-1] != targets.arm_qpos_rad.shape[-1]:
        raise ValueError(f"arm: state has {state.arm_qpos.shape[-1]} arm joints, targets {targets.arm_qpos_rad.shape[-1]}")
    return np.exp(-scale * np.linalg.norm(state.arm_qpos - targets.arm_qpos_rad, axis=-1))


def base_acceleration(state: RewardState, scale: float = 0.01) -> np.ndarray:
    """``e^{-0.01·Σ|b_xyz|}`` (m/s², gravity not included)."""
    return np.exp(-scale * np.abs(state.base_acc).sum(axis=-1))


def action_difference(state: RewardState, scale: float = 0.02) -> np.ndarray:
    """``e^{-0.02·Σ|a_t − a_{t−1}|}`` over the action's components (rad)."""
    return np.exp(-scale * np.abs(state.action - state.prev_action).sum(axis=-1))


def torque(state: RewardState, targets: RewardTargets, scale: float = 0.02) -> np.ndarray:
    """``e^{-0.02·(1/N)·Σ|t_motor|/t_max}``: the mean torque as a fraction of each motor's limit."""
    limit = np.broadcast_to(targets.torque_max_nm, state.motor_torque.shape[-1:])
    return np.exp(-scale * np.mean(np.abs(state.motor_torque) / limit, axis=-1))


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles into ``[-π, π)``, so a yaw error of 2π − ε counts as ε."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


#: Every term by its name in a RewardSpec, with whether it reads the targets.
TERMS = {
    "x_velocity": (x_velocity, False), "y_velocity": (y_velocity, False),
    "yaw_orientation": (yaw_orientation, False), "roll_pitch_orientation": (roll_pitch_orientation, True),
    "feet_contact": (feet_contact, False), "base_height": (base_height, True),
    "feet_airtime": (feet_airtime, False), "feet_orientation": (feet_orientation, True),
    "feet_position": (feet_position, True), "arm": (arm, True),
    "base_acceleration": (base_acceleration, False), "action_difference": (action_difference, False),
    "torque": (torque, True), **CLOCK_TERMS,
}
#: The optional fields of :class:`~sawbench.reward.state.RewardState` a term reads (Table I's read none).
TERM_READS = dict(CLOCK_READS)
