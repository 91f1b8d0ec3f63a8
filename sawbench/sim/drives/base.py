"""The drive law's common part (:class:`Drive`): limits, the delay line, and the vectorised
advance over a controller period; the laws themselves are in :mod:`.pd` and :mod:`.torque`
(see :mod:`sawbench.sim.drives`)."""
from __future__ import annotations

import math
from typing import Callable, Optional

import mujoco
import numpy as np

# (Fancy indexing into a fresh array is several times faster than np.take(..., out=)
# on arrays this small, and ufuncs with an array operand faster than with a scalar.)
_subtract, _multiply, _divide = np.subtract, np.multiply, np.divide
_minimum, _maximum, _abs = np.minimum, np.maximum, np.abs


def _selector(idx: np.ndarray):
    """``idx`` as a slice when it is a contiguous run (reading through a slice is a view,
    cheaper than the copy fancy indexing makes; the values are the same), else ``idx``."""
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


class Drive:
    """Common part: actuator indexing, gear, limits and the delay line.

    ``qpos_idx``/``qvel_idx`` address each actuator's joint; ``gear`` converts joint-side
    torque to the actuator's ctrl (ctrl = τ / gear); ``ctrl_low``/``ctrl_high`` are the
    actuator-side command limits.

    The delay line is a tape of commands: row ``i + delay`` receives the command
    computed at step ``i`` of a stepping call and row ``i`` is the one applied, i.e. the
    command computed ``delay`` steps earlier. Within a call the rows are addressed by
    index (nothing moves); at its end the ``delay`` commands still pending are carried
    to the front, once per call rather than once per step.
    """

    #: True when the command depends on the state, so it must be recomputed every step.
    state_dependent = True
    #: True when the law reads the joint velocities (qvel) of the state.
    reads_velocity = False

    def __init__(self, qpos_idx, qvel_idx, gear, ctrl_low, ctrl_high, delay_steps: int = 0):
        self.qpos_idx = np.asarray(qpos_idx, dtype=np.intp)
        self.qvel_idx = np.asarray(qvel_idx, dtype=np.intp)
        self._qpos_sel, self._qvel_sel = _selector(self.qpos_idx), _selector(self.qvel_idx)
        self.gear = np.asarray(gear, dtype=float)
        self.ctrl_low = np.asarray(ctrl_low, dtype=float)
        self.ctrl_high = np.asarray(ctrl_high, dtype=float)
        self.n = len(self.gear)
        self._unit_gear = bool(np.all(self.gear == 1.0))   # then u / gear is u: the division is left out
        self.damping = np.zeros(self.n)  # joint damping the drive owns (kd_as_joint_damping)
        self._bound = None
        self._tape = np.zeros((0, self.n))
        self._blocks: dict = {}          # work buffers of the law per leading shape
        self._records: dict = {}         # state rows recorded over a block of steps
        self.set_delay(delay_steps)

    def clone(self) -> "Drive":
        """A drive with the same law, limits, gains and delay, and a state of its own (unbound)."""
        raise NotImplementedError

    # -- state -----------------------------------------------------------------------------

    def set_delay(self, delay_steps: int) -> None:
        """Number of physics steps between computing a command and applying it."""
        if int(delay_steps) < 0:
            raise ValueError(f"delay_steps must be >= 0, got {delay_steps}")
        self.delay_steps = int(delay_steps)
        self.reset()

    def reset(self) -> None:
        """Zero the delay line and the torque record (at episode start)."""
        self._ensure_tape(1)
        self._tape[:] = 0.0
        self.torque_nm = np.zeros(self.n)

    def _ensure_tape(self, n_steps: int) -> None:
        rows = n_steps + self.delay_steps
        if self._tape.shape[0] < rows:
            tape = np.zeros((max(rows, 2 * self._tape.shape[0]), self.n))
            keep = min(self.delay_steps, self._tape.shape[0])
            tape[:keep] = self._tape[:keep]
            self._tape = tape
            self._rows = list(tape)          # row views, indexed without creating new ones
            self._qvel_log = np.zeros((tape.shape[0] + 1, self.n))

    def _carry(self, n_steps: int) -> None:
        """Move the commands still pending after ``n_steps`` steps to the front of the tape."""
        d = self.delay_steps
        if d:
            self._tape[:d] = self._tape[n_steps:n_steps + d]

    # -- the law ---------------------------------------------------------------------------

    def _command(self, out: np.ndarray, targets: np.ndarray, qpos: np.ndarray, qvel: np.ndarray,
                 actuator_velocity: np.ndarray) -> None:
        """Write the limited, undelayed actuator command for the current state into ``out``."""
        raise NotImplementedError  # each law defines it (PDDrive picks one of two versions)

    def ctrl(self, targets: np.ndarray, qpos: np.ndarray, qvel: np.ndarray,
             actuator_velocity: np.ndarray) -> np.ndarray:
        """Actuator commands for one physics step; also sets :attr:`torque_nm`.

        ``qpos``/``qvel`` are the full state vectors, ``actuator_velocity`` one value per
        drive actuator (motor side).
        """
        targets = np.asarray(targets, dtype=float)
        d = self.delay_steps
        self._command(self._rows[d], targets, qpos, qvel, np.asarray(actuator_velocity, dtype=float))
        applied = self._tape[0].copy()
        self._carry(1)
        # The damper acts on the velocity at the start of the step (MuJoCo integrates it
        # implicitly, so this is the explicit estimate of the same torque).
        self.torque_nm = applied * self.gear - self.damping * np.asarray(qvel)[self.qvel_idx]
        return applied

    # -- stepping MuJoCo ---------------------------------------------------------------------

    def bind(self, data: mujoco.MjData, actuator_ids) -> None:
        """Read and write ``data`` through views cached here (for :meth:`advance`)."""
        ids = np.asarray(actuator_ids, dtype=np.intp)
        every = len(ids) == data.ctrl.shape[0] and bool(np.all(ids == np.arange(len(ids))))
        self._bound = (data, None if every else ids)

    def advance(self, model: mujoco.MjModel, data: mujoco.MjData, targets: np.ndarray, n_steps: int,
                before_step: Optional[Callable[[], None]] = None,
                record: bool = True) -> Optional[tuple[np.ndarray, np.ndarray]]:
        """Step ``data`` ``n_steps`` physics steps, applying the law before each.

        ``targets`` are held; ``before_step`` (e.g. re-aiming an external force) runs just
        before each ``mj_step``. Sets :attr:`torque_nm` to the last step's torque. With
        ``record``, returns ``(torque, qvel)``: the joint-side torque of every step, shape
        (n_steps, n), and the joint velocities at the start of every step and after the
        last one, shape (n_steps + 1, n); these are buffers reused by the next call.
        """
        if self._bound is None or self._bound[0] is not data:
            raise RuntimeError("Drive.advance needs Drive.bind(data, actuator_ids) first")
        if n_steps < 1:
            raise ValueError(f"n_steps must be >= 1, got {n_steps}")
        self._ensure_tape(n_steps)
        if self.delay_steps:
            return self._advance_delayed(model, data, targets, n_steps, before_step, record)
        ids = self._bound[1]
        qpos, qvel, ctrl, actvel = data.qpos, data.qvel, data.ctrl, data.actuator_velocity
        rows, qv_log, d = self._rows, self._qvel_log, self.delay_steps
        qvel_idx, command, step = self._qvel_sel, self._command, mujoco.mj_step
        last = n_steps - 1
        if ids is None and before_step is None and not record:
            # The common case (all actuators, no push, no per-step record), kept lean.
            for i in range(last):
                command(rows[i + d], targets, qpos, qvel, actvel)
                ctrl[:] = rows[i]
                step(model, data)
            command(rows[last + d], targets, qpos, qvel, actvel)
            ctrl[:] = rows[last]
            qv_log[last] = qvel[qvel_idx]   # the damper's velocity in the last step
            step(model, data)
            self.torque_nm = rows[last] * self.gear - self.damping * qv_log[last]
            self._carry(n_steps)
            return None
        if record:
            qv_log[0] = qvel[qvel_idx]
        for i in range(n_steps):
            command(rows[i + d], targets, qpos, qvel, actvel if ids is None else actvel[ids])
            if ids is None:
                ctrl[:] = rows[i]
            else:
                ctrl[ids] = rows[i]
            if before_step is not None:
                before_step()
            if not record and i == last:
                qv_log[i] = qvel[qvel_idx]   # the damper's velocity in the last step
            step(model, data)
            if record:
                qv_log[i + 1] = qvel[qvel_idx]
        return self._finish(n_steps, record)

    def _finish(self, n_steps: int, record: bool) -> Optional[tuple[np.ndarray, np.ndarray]]:
        """Torques of the call's steps (and the tape carried): the end of :meth:`advance`."""
        gear, damping, last = self.gear, self.damping, n_steps - 1
        if record:
            qv = self._qvel_log[:n_steps + 1]
            torque = self._tape[:n_steps] * gear - damping * qv[:n_steps]
            self.torque_nm = torque[-1].copy()
            result = (torque, qv)
        else:
            # The same expression as a row of the recorded torque.
            self.torque_nm = self._rows[last] * gear - damping * self._qvel_log[last]
            result = None
        self._carry(n_steps)
        return result

    def _block_buffers(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(qpos, qvel, actuator velocity) rows recorded for one block of ``delay`` steps."""
        key = (data.qpos.shape[0], data.qvel.shape[0], self.delay_steps)
        bufs = self._records.get(key)
        if bufs is None:
            d = self.delay_steps
            bufs = self._records[key] = (np.zeros((d, key[0])), np.zeros((d, key[1])), np.zeros((d, self.n)))
        return bufs

    def _advance_delayed(self, model, data, targets, n_steps, before_step, record):
        """:meth:`advance` for a delay of ``d`` >= 1 steps: the command applied at step ``k`` was
        computed from the state at step ``k - d``, so ``d`` steps can be taken with commands
        already on the tape while their states are recorded, and the law then works out the
        next ``d`` commands in one pass over those states (element by element the same
        operations as one step at a time, so the same numbers)."""
        ids = self._bound[1]
        qpos, qvel, ctrl, actvel = data.qpos, data.qvel, data.ctrl, data.actuator_velocity
        rows, qv_log, d, tape = self._rows, self._qvel_log, self.delay_steps, self._tape
        qvel_idx, step, command = self._qvel_sel, mujoco.mj_step, self._command
        q_rec, v_rec, a_rec = self._block_buffers(data)
        with_velocity, last = self.reads_velocity, n_steps - 1
        lean = ids is None and before_step is None and not record and not with_velocity
        i = 0
        while i < n_steps:
            c = min(d, n_steps - i)
            if lean:
                # the common case (all actuators, no push, no record, the damper in MuJoCo), kept lean
                for j in range(c - 1 if i + c == n_steps else c):
                    q_rec[j] = qpos
                    a_rec[j] = actvel
                    ctrl[:] = rows[i + j]
                    step(model, data)
                if i + c == n_steps:
                    q_rec[c - 1] = qpos
                    a_rec[c - 1] = actvel
                    ctrl[:] = rows[last]
                    qv_log[last] = qvel[qvel_idx]   # the damper's velocity in the last step
                    step(model, data)
            else:
                for j in range(c):
                    k = i + j
                    q_rec[j] = qpos
                    if ids is None:
                        a_rec[j] = actvel
                        ctrl[:] = rows[k]
                    else:
                        a_rec[j] = actvel[ids]
                        ctrl[ids] = rows[k]
                    if with_velocity:
                        v_rec[j] = qvel
                    if record or k == last:
                        qv_log[k] = qvel[qvel_idx]   # the damper's velocity in step k
                    if before_step is not None:
                        before_step()
                    step(model, data)
            # the commands of steps i .. i+c-1, applied d steps later
            command(tape[i + d:i + c + d], targets, q_rec[:c], v_rec[:c], a_rec[:c])
            i += c
        if record:
            qv_log[n_steps] = qvel[qvel_idx]
        return self._finish(n_steps, record)


def rpm_to_rad_s(rpm) -> np.ndarray:
    """Motor speed in rad/s from revolutions per minute."""
    return np.asarray(rpm, dtype=float) * 2 * math.pi / 60
