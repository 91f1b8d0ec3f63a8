"""The PD drive law: targets are joint position setpoints (rad) (:mod:`sawbench.sim.drives`)."""
from __future__ import annotations

import numpy as np

from .base import Drive, _abs, _divide, _maximum, _minimum, _multiply, _subtract


class PDDrive(Drive):
    """Targets are joint position setpoints in rad; see the module docstring."""

    def __init__(self, qpos_idx, qvel_idx, gear, ctrl_low, ctrl_high, kp, kd, delay_steps: int = 0,
                 kd_as_joint_damping: bool = False, max_motor_speed_rad_s=None):
        self.kd_as_joint_damping = kd_as_joint_damping
        self.max_motor_speed = None if max_motor_speed_rad_s is None else np.asarray(max_motor_speed_rad_s, float)
        super().__init__(qpos_idx, qvel_idx, gear, ctrl_low, ctrl_high, delay_steps)
        self._work = np.zeros(self.n)
        self._limit = np.zeros(self.n)
        self._zero = np.zeros(self.n)
        # With the speed limit, the setpoint error and the speed limit are worked on as the
        # two rows of one array where their steps coincide (fewer, equally exact calls).
        self._pair = np.zeros((2, self.n))
        self._pair_rows = tuple(self._pair)
        if self.max_motor_speed is not None:
            # Roadrunner's speed-torque curve: full torque up to half the no-load speed,
            # falling linearly to zero at it: upper = clip(2c - (2c/ω_max)·|ω|, 0, c).
            self._two_c = 2 * self.ctrl_high
            self._slope = self._two_c / self.max_motor_speed
            self._pair_floor = np.stack([self.ctrl_low, np.zeros(self.n)])
        self.set_gains(kp, kd)

    def clone(self) -> "PDDrive":
        return PDDrive(self.qpos_idx, self.qvel_idx, self.gear, self.ctrl_low, self.ctrl_high, self.kp, self.kd,
                       self.delay_steps, kd_as_joint_damping=self.kd_as_joint_damping,
                       max_motor_speed_rad_s=self.max_motor_speed)

    @property
    def reads_velocity(self) -> bool:
        """The law reads q̇ unless the damper is MuJoCo's joint damping."""
        return not self.kd_as_joint_damping

    def _buffers(self, lead: tuple) -> tuple:
        """Work buffers for commands of shape ``lead + (n,)``: (work, limit, pair, u, e, gain, floor)."""
        bufs = self._blocks.get(lead)
        if bufs is None:
            pair = np.zeros((2,) + lead + (self.n,))
            shape = (2,) + (1,) * len(lead) + (self.n,)
            gain = getattr(self, "_pair_gain", np.zeros((2, self.n))).reshape(shape)
            floor = getattr(self, "_pair_floor", np.zeros((2, self.n))).reshape(shape)
            bufs = self._blocks[lead] = (np.zeros(lead + (self.n,)), np.zeros(lead + (self.n,)), pair,
                                         pair[0], pair[1], gain, floor)
        return bufs

    def set_gains(self, kp, kd) -> None:
        """Replace the gains (one per actuator, or one for all)."""
        self.kp = np.broadcast_to(np.asarray(kp, dtype=float), (self.n,)).copy()
        self.kd = np.broadcast_to(np.asarray(kd, dtype=float), (self.n,)).copy()
        self.damping = self.kd.copy() if self.kd_as_joint_damping else np.zeros(self.n)
        self._blocks = {}   # block buffers hold the gains
        self._command = self._command_plain
        if self.max_motor_speed is not None and np.all(self.ctrl_low <= 0):
            self._pair_gain = np.stack([self.kp, self._slope])
            self._command = self._command_paired

    def _command_plain(self, out, targets, qpos, qvel, actuator_velocity):
        # The same operations, in the same order, as the plain formula
        # u = min(max(min(kp·(s − q)/gear, upper), low), high); only the buffers differ.
        # ``out`` and the state may have leading dimensions (a block of steps, a batch).
        if out.ndim == 1:
            w, lim = self._work, self._limit
        else:
            w, lim = self._buffers(out.shape[:-1])[:2]
        _subtract(targets, qpos[..., self._qpos_sel], out=out)
        _multiply(self.kp, out, out=out)
        if not self.kd_as_joint_damping:
            _multiply(self.kd, qvel[..., self._qvel_sel], out=w)
            _subtract(out, w, out=out)
        if not self._unit_gear:
            _divide(out, self.gear, out=out)
        if self.max_motor_speed is not None:
            _abs(actuator_velocity, out=lim)
            _multiply(self._slope, lim, out=lim)
            _subtract(self._two_c, lim, out=lim)
            _maximum(lim, self._zero, out=lim)
            # The clip's upper bound c is ctrl_high, which the final limit applies anyway.
            _minimum(out, lim, out=out)
        _maximum(out, self.ctrl_low, out=out)
        _minimum(out, self.ctrl_high, out=out)

    def _command_paired(self, out, targets, qpos, qvel, actuator_velocity):
        # Row 0: u = kp·(s − q)[− kd·q̇]/gear; row 1: e = max(2c − slope·|ω|, 0). Then
        # min(max(u, low), e, high), which equals the plain order min(max(min(u, e, c),
        # low), high) exactly (min and max only select) because low <= 0 <= e.
        if out.ndim == 1:
            pair, (u, e), gain, floor, w = self._pair, self._pair_rows, self._pair_gain, self._pair_floor, self._work
        else:
            w, _, pair, u, e, gain, floor = self._buffers(out.shape[:-1])
        _subtract(targets, qpos[..., self._qpos_sel], out=u)
        _abs(actuator_velocity, out=e)
        _multiply(gain, pair, out=pair)
        if not self.kd_as_joint_damping:
            _multiply(self.kd, qvel[..., self._qvel_sel], out=w)
            _subtract(u, w, out=u)
        if not self._unit_gear:
            _divide(u, self.gear, out=u)
        _subtract(self._two_c, e, out=e)
        _maximum(pair, floor, out=pair)
        _minimum(u, e, out=out)
        _minimum(out, self.ctrl_high, out=out)
