"""The torque drive law: targets are joint-side torques (N·m), limited and delayed (:mod:`sawbench.sim.drives`)."""
from __future__ import annotations

import mujoco
import numpy as np

from .base import Drive, _divide, _maximum, _minimum


class TorqueDrive(Drive):
    """Targets are joint-side torques in N·m."""

    state_dependent = False

    def clone(self) -> "TorqueDrive":
        return TorqueDrive(self.qpos_idx, self.qvel_idx, self.gear, self.ctrl_low, self.ctrl_high, self.delay_steps)

    def _command(self, out, targets, qpos, qvel, actuator_velocity):
        if self._unit_gear:
            out[...] = targets
        else:
            _divide(targets, self.gear, out=out)
        _maximum(out, self.ctrl_low, out=out)
        _minimum(out, self.ctrl_high, out=out)

    def hold(self, data: mujoco.MjData, targets: np.ndarray) -> None:
        """Write the command for ``targets`` into ``data.ctrl`` (undelayed drives only).

        The command of an undelayed torque drive does not depend on the state, so it can
        be held over several physics steps stepped by MuJoCo alone.
        """
        if self.delay_steps:
            raise RuntimeError("TorqueDrive.hold needs a drive without delay")
        row = self._rows[0]
        self._command(row, targets, None, None, None)
        ids = self._bound[1] if self._bound is not None else None
        if ids is None:
            data.ctrl[:] = row
        else:
            data.ctrl[ids] = row
        # No damper on a torque drive: the torque is the command times the gear.
        self.torque_nm = row * self.gear
