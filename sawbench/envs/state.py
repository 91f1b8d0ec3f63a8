"""MuJoCo data -> :class:`~sawbench.reward.RewardState`, one control step at a time.

:class:`StepStateBuilder` reads one robot after each control step and carries what the
reward's history-dependent fields need: the contact history (:class:`~sawbench.reward.ContactTracker`),
the previous base velocity (for the acceleration), the previous action and the commanded
heading. The state after control step ``k`` pairs the robot's state at time ``(k+1)·dt``
with the command it was given during the step, and the commanded heading integrates the
yaw commands of steps ``0..k``: the heading the robot would have reached had it turned
exactly as commanded (:func:`sawbench.reward.history.heading_target`, one step later).
"""
from __future__ import annotations

import math

import numpy as np

from ..reward import ContactTracker, RewardState
from ..sim.readout import quat_yaw
from ..sim.robot import SimRobot
from .frames import feet_offsets, feet_rpy
from .targets import RobotTargets


class StepStateBuilder:
    """Builds the reward state of ``robot`` after each control step of ``dt`` seconds."""

    def __init__(self, robot: SimRobot, targets: RobotTargets, dt: float):
        self.robot, self.dt = robot, float(dt)
        self.foot_bodies = targets.foot_bodies
        self.arm_idx = targets.arm_qpos_idx
        self.tracker = ContactTracker(self.dt)
        self.reset()

    def reset(self) -> None:
        """Start an episode from the robot's current (standing) state."""
        self.tracker.reset()
        self._prev_vel = self.robot.base_velocity()[:3]
        self._heading = quat_yaw(self.robot.data.xquat[self.robot.base_id])
        self._prev_action = None

    def build(self, command: np.ndarray, action: np.ndarray) -> RewardState:
        """The state after a control step under ``command`` ``[c_x, c_y, c_yaw]`` with ``action``
        (the step's PD setpoints, policy order)."""
        robot, d = self.robot, self.robot.data
        base = robot.base_id
        quat = d.xquat[base].copy()
        yaw = quat_yaw(quat)
        vel = robot.base_velocity()[:3]
        c, s = math.cos(yaw), math.sin(yaw)
        vel_xy = np.array([c * vel[0] + s * vel[1], -s * vel[0] + c * vel[1]])
        acc = (vel - self._prev_vel) / self.dt
        self._prev_vel = vel
        self._heading += self.dt * float(command[2])
        since, touchdown, air = self.tracker.update(robot.foot_contacts())
        action = np.asarray(action, dtype=float)
        prev = action if self._prev_action is None else self._prev_action
        self._prev_action = action.copy()
        return RewardState(
            command=np.asarray(command, dtype=float), base_vel_xy=vel_xy, base_quat=quat,
            heading_target=self._heading, base_height=float(d.xpos[base, 2]), base_acc=acc,
            time_since_single_contact=since, feet_touchdown=touchdown, feet_air_time=air,
            feet_rpy=feet_rpy(d.xquat[self.foot_bodies], quat),
            feet_pos=feet_offsets(d.xpos[self.foot_bodies], d.xpos[base], quat),
            arm_qpos=d.qpos[self.arm_idx], action=action, prev_action=prev,
            motor_torque=robot.drive.torque_nm.copy(),
        )
