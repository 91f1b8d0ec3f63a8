"""The reward's robot targets for a simulated robot: the profile's ``reward_targets``, the
rest derived from its standing pose and drive limits.

Table I compares the base height, the feet placement and orientation and the arm joints
with targets it does not give; they belong to the robot. A profile may state any of them
(``reward_targets`` in the profile YAML, :class:`sawbench.sim.profile.RewardTargetsSpec`);
what it leaves out is read off the standing pose, before any settling: the base height
above the ground, each foot's origin relative to the base and its roll, pitch and yaw in
the base's heading frame, the arm joints' angles. The torque limit ``t_max`` defaults to
the larger magnitude of each drive's joint-side limits (:mod:`sawbench.sim.limits`). The
clock baseline's reward also reads the setpoints of a zero action (the standing pose) and
which joints are the hips' roll and yaw (by name, :func:`hip_roll_yaw_index`).
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import ValidationError
from ..reward import RewardTargets
from ..sim.robot import SimRobot
from .frames import feet_offsets, feet_rpy


@dataclass(frozen=True)
class RobotTargets:
    """The targets and where the reward reads the robot: foot bodies and arm joint addresses."""

    targets: RewardTargets
    #: MuJoCo body id of each foot (left, right): its first body in the profile.
    foot_bodies: np.ndarray
    #: qpos address of each arm joint (empty without arm joints).
    arm_qpos_idx: np.ndarray


def robot_targets(robot: SimRobot) -> RobotTargets:
    """The reward targets of ``robot`` (resets it to its standing pose, without noise)."""
    p = robot.profile
    spec = p.reward_targets
    if len(p.feet) != 2:
        raise ValidationError(f"robot {p.name!r}: the training reward needs exactly two feet (left, right), "
                              f"the profile has {len(p.feet)}")
    m = robot.model
    arm_idx = []
    for name in spec.arm_joints:
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise ValidationError(f"robot {p.name!r}: reward_targets.arm_joints: joint {name!r} is not in the model")
        arm_idx.append(int(m.jnt_qposadr[jid]))
    arm_idx = np.array(arm_idx, dtype=int)
    foot_bodies = np.array([robot.foot_body_ids[f.name][0] for f in p.feet], dtype=int)
    robot.reset(0, noise=False)
    d = robot.data
    base_quat = d.xquat[robot.base_id].copy()
    torque = spec.torque_max_nm
    if torque is None:
        lim = robot.torque_limits
        torque = np.maximum(np.abs(lim.low_nm), np.abs(lim.high_nm))
        if not np.all(np.isfinite(torque)):
            raise ValidationError(f"robot {p.name!r}: a drive has no torque limit; give reward_targets.torque_max_nm")
    targets = RewardTargets(
        base_height_m=spec.base_height_m if spec.base_height_m is not None else float(d.xpos[robot.base_id, 2]),
        torque_max_nm=torque,
        feet_pos_m=spec.feet_pos_m if spec.feet_pos_m is not None else
        feet_offsets(d.xpos[foot_bodies], d.xpos[robot.base_id], base_quat),
        feet_rpy_rad=spec.feet_rpy_rad if spec.feet_rpy_rad is not None else feet_rpy(d.xquat[foot_bodies], base_quat),
        arm_qpos_rad=spec.arm_qpos_rad if spec.arm_qpos_rad is not None else d.qpos[arm_idx].copy(),
        base_roll_pitch_rad=spec.base_roll_pitch_rad,
        default_action_rad=d.qpos[robot.qpos_idx].copy(),
        hip_index=hip_roll_yaw_index(robot.joint_names()),
    )
    return RobotTargets(targets, foot_bodies, arm_idx)


def hip_roll_yaw_index(joint_names: list[str]) -> tuple[int, ...]:
    """Indices of the hip roll and hip yaw joints, by name (``left_hip_roll``, ``Left_Hip_Yaw``,
    ``left-leg/hip-roll``: the name holds ``hip`` and ``roll`` or ``yaw``)."""
    out = []
    for i, name in enumerate(joint_names):
        words = name.lower().replace("-", "_").replace("/", "_").split("_")
        if "hip" in words and ("roll" in words or "yaw" in words):
            out.append(i)
    return tuple(out)
