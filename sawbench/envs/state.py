"""MuJoCo data -> :class:`~sawbench.reward.RewardState`, one control step at a time, for a batch.

:class:`StepStateBuilder` turns what the batch read from each robot after a control step
(:class:`Readings`) into one reward state of leading shape ``(rows,)``, and carries what
the history-dependent fields need: the contact history
(:class:`~sawbench.reward.ContactTracker`), the previous base velocity (for the
acceleration), the previous action and the commanded heading. The state after control
step ``k`` pairs the robot's state at time ``(k+1)·dt`` with the command it was given
during the step; the commanded heading integrates the yaw commands of steps ``0..k``: the
heading the robot would have reached had it turned exactly as commanded
(:func:`sawbench.reward.history.heading_target`, one step later).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..reward import ContactTracker, RewardState
from .frames import base_yaw, feet_offsets, feet_rpy


@dataclass
class Readings:
    """Per robot of the batch (first axis), what the reward reads after a step (world frame)."""

    n: int
    n_arm: int
    n_motor: int
    base_quat: np.ndarray = field(init=False)
    base_pos: np.ndarray = field(init=False)
    base_vel: np.ndarray = field(init=False)       # (n, 6): linear at the base's origin, angular
    feet_pos: np.ndarray = field(init=False)
    feet_quat: np.ndarray = field(init=False)
    contact: np.ndarray = field(init=False)
    arm_qpos: np.ndarray = field(init=False)
    torque: np.ndarray = field(init=False)
    feet_force: np.ndarray = field(init=False)
    feet_vel: np.ndarray = field(init=False)       # (n, 2, 6): linear, angular

    def __post_init__(self):
        n = self.n
        self.base_quat, self.base_pos, self.base_vel = np.zeros((n, 4)), np.zeros((n, 3)), np.zeros((n, 6))
        self.feet_pos, self.feet_quat = np.zeros((n, 2, 3)), np.zeros((n, 2, 4))
        self.contact = np.zeros((n, 2), dtype=bool)
        self.arm_qpos, self.torque = np.zeros((n, self.n_arm)), np.zeros((n, self.n_motor))
        self.feet_force, self.feet_vel = np.zeros((n, 2)), np.zeros((n, 2, 6))


class StepStateBuilder:
    """Builds the reward states of a batch of ``n`` robots after each control step of ``dt`` seconds."""

    def __init__(self, n: int, n_action: int, dt: float):
        self.n, self.dt = int(n), float(dt)
        self.tracker = ContactTracker(self.dt, shape=(self.n,))
        self._prev_vel = np.zeros((self.n, 3))
        self._heading = np.zeros(self.n)
        self._prev_action = np.zeros((self.n, n_action))
        self._fresh = np.ones(self.n, dtype=bool)

    def reset(self, rows: np.ndarray, readings: Readings) -> None:
        """Start episodes of robots ``rows`` from their current (first) state."""
        mask = np.zeros(self.n, dtype=bool)
        mask[rows] = True
        self.tracker.reset(mask)
        self._prev_vel[rows] = readings.base_vel[rows, :3]
        self._heading[rows] = base_yaw(readings.base_quat[rows])
        self._fresh[rows] = True

    def build(self, rows: np.ndarray, command: np.ndarray, action: np.ndarray, readings: Readings,
              clock_phase: np.ndarray | None = None) -> RewardState:
        """The state of robots ``rows`` after a control step under ``command`` ``(n, 3)`` with
        ``action`` ``(n, J)`` (the step's PD setpoints, policy order) and ``readings``."""
        r = readings
        quat = r.base_quat[rows]
        yaw = base_yaw(quat)
        vel = r.base_vel[rows, :3]
        c, s = np.cos(yaw), np.sin(yaw)
        vel_xy = np.stack([c * vel[:, 0] + s * vel[:, 1], -s * vel[:, 0] + c * vel[:, 1]], axis=-1)
        acc = (vel - self._prev_vel[rows]) / self.dt
        self._prev_vel[rows] = vel
        cmd = command[rows]
        self._heading[rows] += self.dt * cmd[:, 2]
        since, touchdown, air = self.tracker.update(r.contact[rows], rows)
        act = action[rows]
        prev = np.where(self._fresh[rows, None], act, self._prev_action[rows])
        self._prev_action[rows] = act
        self._fresh[rows] = False
        return RewardState(
            command=cmd, base_vel_xy=vel_xy, base_quat=quat, heading_target=self._heading[rows],
            base_height=r.base_pos[rows, 2], base_acc=acc, time_since_single_contact=since,
            feet_touchdown=touchdown, feet_air_time=air, feet_rpy=feet_rpy(r.feet_quat[rows], quat),
            feet_pos=feet_offsets(r.feet_pos[rows], r.base_pos[rows], quat), arm_qpos=r.arm_qpos[rows],
            action=act, prev_action=prev, motor_torque=r.torque[rows], base_ang_vel=r.base_vel[rows, 3:],
            feet_force=r.feet_force[rows], feet_lin_vel=r.feet_vel[rows, :, :3], feet_ang_vel=r.feet_vel[rows, :, 3:],
            clock_phase=None if clock_phase is None else clock_phase[rows])
