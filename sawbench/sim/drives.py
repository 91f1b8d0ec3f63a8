"""Drive laws: how a controller's targets become actuator commands at every physics step.

Two laws, chosen by the robot profile's ``actuation.mode``:

- :class:`TorqueDrive`: targets are joint-side torques (N·m), limited and delayed.
- :class:`PDDrive`: targets are joint position setpoints (rad);
  τ = kp·(setpoint − q) − kd·q̇, limited and delayed. With ``kd_as_joint_damping`` the
  kd term is left to MuJoCo's implicit joint damping (roadrunner's scheme, which is
  numerically more stable at large kd); ``speed_torque_limit`` adds roadrunner's
  positive-side motor speed-torque curve.

Both report the full joint-side torque the drive applied in the last physics step
(:attr:`Drive.torque_nm`), including the damper when it is implemented as joint
damping, because that is what a real drive applies and what the energy metric needs.
"""
from __future__ import annotations

import math

import numpy as np


class Drive:
    """Common part: actuator indexing, gear, limits and the delay ring buffer.

    ``qpos_idx``/``qvel_idx`` address each actuator's joint; ``gear`` converts joint-side
    torque to the actuator's ctrl (ctrl = τ / gear); ``ctrl_low``/``ctrl_high`` are the
    actuator-side command limits.
    """

    def __init__(self, qpos_idx, qvel_idx, gear, ctrl_low, ctrl_high, delay_steps: int = 0):
        self.qpos_idx = np.asarray(qpos_idx, dtype=int)
        self.qvel_idx = np.asarray(qvel_idx, dtype=int)
        self.gear = np.asarray(gear, dtype=float)
        self.ctrl_low = np.asarray(ctrl_low, dtype=float)
        self.ctrl_high = np.asarray(ctrl_high, dtype=float)
        self.n = len(self.gear)
        self.set_delay(delay_steps)
        self.damping = np.zeros(self.n)  # joint damping the drive owns (kd_as_joint_damping)
        self.torque_nm = np.zeros(self.n)

    def set_delay(self, delay_steps: int) -> None:
        """Number of physics steps between computing a command and applying it."""
        self.delay_steps = int(delay_steps)
        self.reset()

    def reset(self) -> None:
        """Zero the delay buffer and the torque record (at episode start)."""
        self._buffer = np.zeros((max(self.delay_steps, 1), self.n))
        self._head = 0
        self.torque_nm = np.zeros(self.n)

    def _delay(self, u: np.ndarray) -> np.ndarray:
        # Ring buffer: the command applied at step k is the one computed at step k - delay.
        if self.delay_steps == 0:
            return u
        out = self._buffer[self._head].copy()
        self._buffer[self._head] = u
        self._head = (self._head + 1) % self.delay_steps
        return out

    def ctrl(self, targets: np.ndarray, qpos: np.ndarray, qvel: np.ndarray,
             actuator_velocity: np.ndarray) -> np.ndarray:
        """Actuator commands for this physics step; also sets :attr:`torque_nm`."""
        raise NotImplementedError

    def _finish(self, u: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        applied = self._delay(np.minimum(np.maximum(u, self.ctrl_low), self.ctrl_high))
        # The damper acts on the velocity at the start of the step (MuJoCo integrates it
        # implicitly, so this is the explicit estimate of the same torque).
        self.torque_nm = applied * self.gear - self.damping * qvel[self.qvel_idx]
        return applied


class TorqueDrive(Drive):
    """Targets are joint-side torques in N·m."""

    def ctrl(self, targets, qpos, qvel, actuator_velocity):
        return self._finish(np.asarray(targets, dtype=float) / self.gear, qvel)


class PDDrive(Drive):
    """Targets are joint position setpoints in rad; see the module docstring."""

    def __init__(self, qpos_idx, qvel_idx, gear, ctrl_low, ctrl_high, kp, kd, delay_steps: int = 0,
                 kd_as_joint_damping: bool = False, max_motor_speed_rad_s=None):
        super().__init__(qpos_idx, qvel_idx, gear, ctrl_low, ctrl_high, delay_steps)
        self.kd_as_joint_damping = kd_as_joint_damping
        self.set_gains(kp, kd)
        self.max_motor_speed = None if max_motor_speed_rad_s is None else np.asarray(max_motor_speed_rad_s, float)

    def set_gains(self, kp, kd) -> None:
        """Replace the gains (one per actuator, or one for all)."""
        self.kp = np.broadcast_to(np.asarray(kp, dtype=float), (self.n,)).copy()
        self.kd = np.broadcast_to(np.asarray(kd, dtype=float), (self.n,)).copy()
        self.damping = self.kd.copy() if self.kd_as_joint_damping else np.zeros(self.n)

    def ctrl(self, targets, qpos, qvel, actuator_velocity):
        tau = self.kp * (targets - qpos[self.qpos_idx])
        if not self.kd_as_joint_damping:
            tau -= self.kd * qvel[self.qvel_idx]
        u = tau / self.gear
        if self.max_motor_speed is not None:
            # Roadrunner's speed-torque curve: full torque up to half the no-load speed,
            # falling linearly to zero at it; only the positive side is limited.
            c = self.ctrl_high
            upper = np.clip(2 * c - (2 * c / self.max_motor_speed) * np.abs(actuator_velocity), 0.0, c)
            u = np.minimum(u, upper)
        return self._finish(u, qvel)


def rpm_to_rad_s(rpm) -> np.ndarray:
    """Motor speed in rad/s from revolutions per minute."""
    return np.asarray(rpm, dtype=float) * 2 * math.pi / 60
