"""The lock-step engine: a worker advances a batch of trials together, one policy call a tick.

:class:`LockstepEngine` holds up to ``batch`` trials per (robot, controller) pair, each in a
*slot*: a robot of its own (an ``MjData`` on the pair's shared model, with the trial's
variation, :class:`sawbench.sim.backend.MujocoBatch`) and a controller of its own. Every
trial's procedure is the generator of :mod:`sawbench.sim.procedures` (:data:`STEPS`), the
code a lone trial runs, so every test keeps its meaning. One :meth:`LockstepEngine.advance`
is one controller period of every trial:

1. trials waiting in the queue start in the free slots (the engine's caller feeds it the
   next trial of a stop-rule chain once the last one's result is stored, so chains join
   and leave as their trials start and end);
2. at the tick every trial of a pair is at, the policy is called once for all of them:
   each trial's observation in a row of a fixed-size batch (:data:`POLICY_ROWS` rows,
   zeros where no trial is), each row with its own network memory
   (:mod:`sawbench.sim.batching`); a controller that cannot be batched is called per trial;
3. each trial is then stepped through its period on its own (its variation put back in
   the shared model first), through the drive law, pushes, measurements and trace rows of
   its procedure, up to its next tick or its end.

Independence: a trial's record depends on its task and on the number of policy rows (1
when the controller is called per trial, else :data:`POLICY_ROWS`, stored as
``sim.policy_rows``), never on the other trials of its batch, their number or their order.
The batched call is checked when a worker loads the policy (a row's output does not change
by a bit with its row or with the other rows); with one row per call the engine gives the
records of the one-trial engine (:func:`sawbench.sim.worker.run_task`) bit for bit.
"""
from __future__ import annotations

from collections import deque
from typing import Any, Optional

import numpy as np

from .backend import MujocoBatch
from .batching import POLICY_ROWS, RowHandle, fork_controller, policy_batch
from .episode import TrialError
from .worker import TrialRun, TrialTask, _load, finish_trial, start_trial

#: Trials a worker advances together when the robot profile says nothing and ``--batch`` is not given.
DEFAULT_BATCH = 1


class _Slot:
    """One place of a batch: its robot and controller, and the trial under way in it."""

    __slots__ = ("index", "robot", "controller", "row", "run", "ep")

    def __init__(self, index: int, robot, controller, row: Optional[tuple[int, int]]):
        self.index, self.robot, self.controller, self.row = index, robot, controller, row
        self.run: Optional[TrialRun] = None
        self.ep = None   # the trial's episode while it waits for its targets


class _Group:
    """The trials of one (robot, controller) pair in this worker."""

    def __init__(self, robot_spec: str, controller_spec: str, capacity: int, policy_rows: int):
        self.loaded = _load(robot_spec, controller_spec)
        self.spec = controller_spec
        self.capacity = max(1, int(capacity))
        self.physics = MujocoBatch(self.loaded.robot)
        self.maker, self.not_batched = (policy_batch(self.loaded.controller, policy_rows) if policy_rows > 1
                                        else (None, "one row per call"))
        self.rows = policy_rows if self.maker is not None else 1
        self.batches: list = []
        self.slots: list[_Slot] = []
        self.queue: deque[tuple[TrialTask, Any]] = deque()   # (task, observer)
        self.inputs: list[np.ndarray] = []

    @property
    def busy(self) -> int:
        """Trials queued or running."""
        return len(self.queue) + sum(1 for s in self.slots if s.run is not None)

    def _new_slot(self) -> _Slot:
        index = self.physics.add_slot()
        robot = self.physics.robots[index]
        base = self.loaded.controller
        if self.maker is None:
            from .registry import resolve_controller
            return _Slot(index, robot, fork_controller(base, lambda: resolve_controller(self.spec, robot)), None)
        chunk, row = divmod(index, self.rows)
        while len(self.batches) <= chunk:
            self.batches.append(self.maker())
            self.inputs.append(np.zeros((self.rows, base.input_size)))
        return _Slot(index, robot, base.with_network(RowHandle(self.batches[chunk], row)), (chunk, row))

    def _start(self, slot: _Slot, queued: tuple, done: list) -> None:
        physics = self.physics
        task, observer = queued
        try:
            slot.run = start_trial(task, self.loaded, slot.robot, slot.controller, observer=observer,
                                   apply_variation=lambda v: physics.start(slot.index, v),
                                   policy_rows=self.rows if self.maker is not None else None)
        except Exception as exc:  # noqa: BLE001 (a protocol or variation this robot cannot take)
            done.append({"trial_id": task.trial_id, "error": exc})
            return
        self._resume(slot, done, first=True)

    def _resume(self, slot: _Slot, done: list, first: bool = False) -> None:
        run = slot.run
        try:
            slot.ep = next(run.steps) if first else run.steps.send(None)
            return
        except StopIteration as stop:
            done.append(finish_trial(run, stop.value))
        except TrialError as exc:
            done.append(finish_trial(run, error=exc))
        except Exception as exc:  # noqa: BLE001 (the trial's error, reported with it)
            run.steps.close()
            done.append({"trial_id": run.task.trial_id, "error": exc})
        slot.run, slot.ep = None, None

    def _fill(self, done: list) -> None:
        for slot in self.slots:
            if not self.queue:
                return
            if slot.run is None:
                self._start(slot, self.queue.popleft(), done)
        while self.queue and len(self.slots) < self.capacity:
            self.slots.append(self._new_slot())
            self._start(self.slots[-1], self.queue.popleft(), done)

    def tick(self) -> list[dict]:
        """One controller period of every trial of the pair; the results of the trials that ended."""
        done: list[dict] = []
        self.physics.current = None   # the model may have been changed since (another engine, a lone trial)
        self._fill(done)
        active = [s for s in self.slots if s.ep is not None]
        if self.maker is not None:
            self._batched_targets(active, done)
            active = [s for s in active if s.ep is not None]
        for slot in active:
            self.physics.select(slot.index)
            if self.maker is None:
                ep = slot.ep
                try:
                    ep.targets = np.asarray(slot.controller.act(ep.robot.observation(), ep.command), dtype=float)
                except Exception as exc:  # noqa: BLE001 (raised into the trial's steps, as a lone trial sees it)
                    self._throw(slot, exc, done)
                    continue
            self._resume(slot, done)
        return done

    def _batched_targets(self, active: list[_Slot], done: list) -> None:
        """Every active trial's targets from one call per chunk of :data:`POLICY_ROWS` rows."""
        for x in self.inputs:
            x[:] = 0.0
        for slot in active:
            chunk, row = slot.row
            try:
                self.inputs[chunk][row] = slot.controller.begin_act(slot.ep.robot.observation(), slot.ep.command)
            except Exception as exc:  # noqa: BLE001
                self._throw(slot, exc, done)
        outputs = [batch(x) for batch, x in zip(self.batches, self.inputs)]
        for slot in active:
            if slot.ep is None:
                continue
            chunk, row = slot.row
            ep = slot.ep
            try:
                ep.targets = np.asarray(slot.controller.end_act(outputs[chunk][row], ep.command), dtype=float)
            except Exception as exc:  # noqa: BLE001
                self._throw(slot, exc, done)

    def _throw(self, slot: _Slot, exc: BaseException, done: list) -> None:
        """End the slot's trial with ``exc`` raised where its steps wait (as a lone trial's act would)."""
        run = slot.run
        try:
            run.steps.throw(exc)
        except TrialError as err:
            done.append(finish_trial(run, error=err))
        except Exception as err:  # noqa: BLE001
            done.append({"trial_id": run.task.trial_id, "error": err})
        else:  # pragma: no cover (the procedures never catch a controller's error)
            run.steps.close()
            done.append({"trial_id": run.task.trial_id, "error": exc})
        slot.run, slot.ep = None, None


class LockstepEngine:
    """Trials advanced together in this process (see the module docstring).

    ``batch``: trials per (robot, controller) pair at once; ``policy_rows``: rows of every
    policy call (1: the controller's own ``act`` per trial, the one-trial engine's records).
    """

    def __init__(self, batch: int = 16, policy_rows: int = POLICY_ROWS):
        self.batch, self.policy_rows = max(1, int(batch)), max(1, int(policy_rows))
        self.groups: dict[tuple[str, str], _Group] = {}

    def add(self, task: TrialTask, observer=None) -> None:
        """Queue ``task``; it starts at the next :meth:`advance` with a free slot of its pair.
        ``observer(robot)`` is called after every controller period of the trial (video frames)."""
        key = (task.robot, task.controller)
        group = self.groups.get(key)
        if group is None:
            group = self.groups[key] = _Group(task.robot, task.controller, self.batch, self.policy_rows)
        group.queue.append((task, observer))

    @property
    def busy(self) -> int:
        """Trials queued or running."""
        return sum(g.busy for g in self.groups.values())

    def advance(self) -> list[dict[str, Any]]:
        """One controller period of every trial; the results of those that ended (as
        :func:`sawbench.sim.worker.run_task` gives them, or ``{"trial_id", "error"}`` when a
        trial raised another error than a fall or a blow-up)."""
        done: list[dict] = []
        for group in list(self.groups.values()):
            if group.busy:
                done.extend(group.tick())
        return done

    def run(self, tasks) -> list[dict[str, Any]]:
        """Run ``tasks`` to the end; their results in the order they finished."""
        for task in tasks:
            self.add(task)
        done: list[dict] = []
        while self.busy:
            done.extend(self.advance())
        return done

    def rows_of(self, task: TrialTask) -> int:
        """Rows of the policy calls of ``task``'s pair (1 when its controller is called per trial)."""
        group = self.groups.get((task.robot, task.controller))
        return 1 if group is None else group.rows
