"""The PD drive law of a batch of robots, computed for all of them at every physics step.

Every robot of the batch keeps its own :class:`~sawbench.sim.drives.PDDrive` (gains, torque
limits, delay) and its own MuJoCo data; :class:`BatchPD` steps them together: at each
physics step it reads every robot's joint angles and velocities, works out the commands
of all robots with one set of array operations, the same operations in the same order as
``PDDrive`` (so the commands are equal to the bit), puts each command on that robot's
delay line and steps each robot's MuJoCo data once. The Python work per physics step is
then shared by the batch instead of paid by each robot.

The delay line is the drive's: the command worked out at a physics step from the state
then is applied ``delay`` physics steps later (0: at once); a robot's pending commands
carry over to its next control step. A simulation that blows up raises the error
``SimRobot.step`` raises, for that robot only. Drives this does not cover (the
speed-torque limit of Digit's motors) keep stepping through ``SimRobot.step``
(:func:`batchable`).
"""
from __future__ import annotations

from typing import Optional

import mujoco
import numpy as np

from ..sim.drives import PDDrive

_BLOWUP = np.array([int(w) for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADCTRL,
                                     mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL)])


def batchable(robots: list) -> bool:
    """True when every robot runs a plain PD drive (no motor speed-torque limit)."""
    return all(type(r.drive) is PDDrive and r.drive.max_motor_speed is None for r in robots)


class BatchPD:
    """The PD law of ``robots`` (:class:`~sawbench.sim.robot.SimRobot`, one profile) stepped together."""

    def __init__(self, robots: list):
        self.robots = robots
        self.n = len(robots)
        first = robots[0]
        self.na = first.n_actuators
        self.qpos_idx, self.qvel_idx = first.qpos_idx, first.qvel_idx
        m = first.model
        self.all_actuators = len(first.actuator_ids) == m.nu and bool(np.all(first.actuator_ids == np.arange(m.nu)))
        self.ids = first.actuator_ids
        self.kp, self.kd = np.zeros((self.n, self.na)), np.zeros((self.n, self.na))
        self.gear, self.damping = np.zeros((self.n, self.na)), np.zeros((self.n, self.na))
        self.low, self.high = np.zeros((self.n, self.na)), np.zeros((self.n, self.na))
        self.delay = np.zeros(self.n, dtype=int)
        self.explicit_kd = not first.drive.kd_as_joint_damping
        self.tape = np.zeros((self.n, 64, self.na))
        self._bind()
        for i in range(self.n):
            self.sync(i)

    def _bind(self) -> None:
        """Views into each robot's MuJoCo arrays and rows of the delay lines, made once (reading
        through a view made in advance is cheaper than indexing at every physics step)."""
        def view(array, idx):
            if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
                return array[int(idx[0]):int(idx[0]) + len(idx)]
            return None
        self._q = [view(r.data.qpos, self.qpos_idx) for r in self.robots]
        self._qd = [view(r.data.qvel, self.qvel_idx) for r in self.robots]
        self._ctrl = [r.data.ctrl if self.all_actuators else None for r in self.robots]
        self._rows = [list(self.tape[i]) for i in range(self.n)]

    def sync(self, i: int) -> None:
        """Take robot ``i``'s drive as it is now (gains, limits, delay) and clear its delay line
        (at the start of an episode, after the randomization)."""
        d = self.robots[i].drive
        self.kp[i], self.kd[i], self.gear[i], self.damping[i] = d.kp, d.kd, d.gear, d.damping
        self.low[i], self.high[i] = d.ctrl_low, d.ctrl_high
        self.delay[i] = d.delay_steps
        self.tape[i] = 0.0

    def _command(self, targets, q, qd, sel) -> np.ndarray:
        # PDDrive._command_plain, for the rows ``sel``: the same operations in the same order
        out = np.subtract(targets, q)
        np.multiply(self.kp[sel], out, out=out)
        if self.explicit_kd:
            out -= self.kd[sel] * qd
        np.divide(out, self.gear[sel], out=out)
        np.maximum(out, self.low[sel], out=out)
        np.minimum(out, self.high[sel], out=out)
        return out

    def step(self, rows: np.ndarray, targets: np.ndarray, substeps: np.ndarray,
             forces: Optional[list] = None) -> list:
        """Hold ``targets`` (robot actuator order, one row per robot of ``rows``) for ``substeps``
        physics steps each; ``forces[j]`` (or None) pulls robot ``rows[j]`` at its rope point at
        every physics step. Returns, per row, None or the message of a simulation failure."""
        rows, substeps = np.asarray(rows, dtype=int), np.asarray(substeps, dtype=int)
        k = len(rows)
        failure: list = [None] * k
        bad = ~np.isfinite(targets).all(axis=1)
        for j in np.flatnonzero(bad):
            failure[j] = f"controller returned non-finite targets at t={self.robots[rows[j]].data.time:.3f} s"
        need = int(substeps.max()) + int(self.delay[rows].max()) + 1
        if need > self.tape.shape[1]:
            grown = np.zeros((self.n, 2 * need, self.na))
            grown[:, :self.tape.shape[1]] = self.tape
            self.tape = grown
            self._bind()
        datas = [self.robots[r].data for r in rows]
        models = [self.robots[r].model for r in rows]
        before = [d.warning.number[_BLOWUP].copy() for d in datas]
        start = [d.time for d in datas]
        q, qd = np.zeros((k, self.na)), np.zeros((k, self.na))
        qsel, vsel = self.qpos_idx, self.qvel_idx
        delay = self.delay[rows]
        live = ~bad
        step, ids = mujoco.mj_step, self.ids
        for i in range(int(substeps.max())):
            act = np.flatnonzero(live & (substeps > i))
            if act.size == 0:
                break
            full = act.size == k
            for j in act:
                r, d = rows[j], datas[j]
                qv, qdv = self._q[r], self._qd[r]
                q[j] = d.qpos[qsel] if qv is None else qv
                qd[j] = d.qvel[vsel] if qdv is None else qdv
            sel = rows if full else rows[act]
            u = (self._command(targets, q, qd, sel) if full else
                 self._command(targets[act], q[act], qd[act], sel))
            self.tape[sel, i + (delay if full else delay[act])] = u
            for j in act:
                r, d = rows[j], datas[j]
                ctrl = self._ctrl[r]
                if ctrl is not None:
                    ctrl[:] = self._rows[r][i]
                else:
                    d.ctrl[ids] = self._rows[r][i]
                if forces is not None and forces[j] is not None:
                    self.robots[r].set_external_force(forces[j])   # re-aimed at the rope point
                step(models[j], d)
            for j in act[substeps[act] == i + 1]:     # their last physics step of this control step
                self._finish(rows[j], i + 1, datas[j], qd[j])
        for j in np.flatnonzero(live):
            d, dt = datas[j], self.robots[rows[j]].physics_dt_s
            problems = [w for w, c in zip(("BADQACC", "BADCTRL", "BADQPOS", "BADQVEL"),
                                          d.warning.number[_BLOWUP] != before[j]) if c]
            if not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
                problems.append("non-finite state")
            if abs(d.time - (start[j] + substeps[j] * dt)) > 0.5 * dt:
                problems.append("MuJoCo reset the state")
            if problems:
                name = self.robots[rows[j]].profile.name
                failure[j] = (f"robot {name!r}: simulation became unstable near t={start[j] + substeps[j] * dt:.3f} s "
                              f"({', '.join(problems)})")
        return failure

    def _finish(self, r: int, n: int, data, qd_last: np.ndarray) -> None:
        """After robot ``r``'s last physics step of the control step: its torque, and the
        commands still pending carried to the front of its delay line."""
        drive = self.robots[r].drive
        # the joint-side torque of the last step: its command times the gear, minus the damper
        drive.torque_nm = self.tape[r, n - 1] * self.gear[r] - self.damping[r] * qd_last
        dl = self.delay[r]
        if dl:
            self.tape[r, :dl] = self.tape[r, n:n + dl]
