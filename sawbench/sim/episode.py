"""The episode loop: a robot stepped under a controller, the command switched at chosen times.

:class:`Episode` is what every simulated procedure runs (:mod:`sawbench.sim.procedures`):
the controller called at its rate, its targets held in between, the robot stepped in
whole controller periods unless an event falls inside one, and every row of the trial's
trace (:mod:`sawbench.sim.trace`) recorded on the way.

The loop is a generator: at every controller tick it yields the episode and waits for its
:attr:`Episode.targets`. :func:`drive` answers each tick with the controller's own
``act`` (one trial at a time, :meth:`Episode.run`); the lock-step engine
(:mod:`sawbench.sim.lockstep`) answers the ticks of many trials with one batched policy
call. Between two ticks a trial is stepped on its own, so both give the same trial.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Callable, Generator, TypeVar

import numpy as np

from ..errors import SimulationError
from .controller import STAND, Command, Controller
from .trace import TraceRecorder

if TYPE_CHECKING:  # pragma: no cover
    from .robot import SimRobot

#: Called after every controller period with the robot; used to grab video frames.
Observer = Callable[["SimRobot"], None]

T = TypeVar("T")
#: An episode's steps: yields the episode at every controller tick (set its ``targets``, then
#: resume), returns the procedure's result.
Steps = Generator["Episode", None, T]


def drive(steps: "Steps[T]") -> T:
    """Run ``steps`` to the end, answering every controller tick with the controller's own ``act``."""
    try:
        ep = next(steps)
        while True:
            ep.targets = np.asarray(ep.controller.act(ep.robot.observation(), ep.command), dtype=float)
            ep = steps.send(None)
    except StopIteration as stop:
        return stop.value


class TrialError(SimulationError):
    """A trial could not be completed (the robot fell outside a push, or the sim failed).

    ``kind`` is ``"fell"`` or ``"numerical"``; ``time_s`` the simulated time.
    """

    def __init__(self, message: str, kind: str = "fell", time_s: float | None = None):
        super().__init__(message)
        self.kind, self.time_s = kind, time_s


class Episode:
    """Steps a robot under a controller, with the command switched at chosen times.

    The controller is called every ``physics_rate / rate_hz`` physics steps and its
    targets are held in between. The robot is stepped in whole controller periods unless
    an event (command change, push on/off) falls inside one, so the loop adds little to
    the cost of the physics. Period boundaries (at most ``trace.max_rate_hz`` a second)
    and events are rows of :attr:`trace` with the full state, and so is every physics
    step of a ``dense`` run (motor columns only).
    """

    def __init__(self, robot: "SimRobot", controller: Controller, seed: int,
                 observer: Observer | None = None, trace: TraceRecorder | None = None):
        self.robot, self.controller, self.observer = robot, controller, observer
        self.dt = float(robot.physics_dt_s)
        ratio = 1.0 / (float(controller.rate_hz) * self.dt)
        self.substeps = int(round(ratio))
        if self.substeps < 1 or abs(ratio - self.substeps) > 1e-6:
            raise SimulationError(
                f"controller rate {controller.rate_hz} Hz does not divide the physics rate "
                f"{1.0 / self.dt:g} Hz of robot {robot.profile.name!r}")
        robot.reset(seed)
        controller.reset(robot.model, seed)
        self.step = 0                 # physics steps since reset
        self.command: Command = STAND
        self.targets: np.ndarray | None = None
        self._next_control = 0
        self.physics_steps = 0
        self.trace = trace if trace is not None else TraceRecorder(robot)
        # full-state rows at the controller rate, at most trace.max_rate_hz (events always)
        self._full_every = max(1, int(round(1.0 / (self.trace.max_rate_hz * self.dt))))
        self._last_full = 0
        self.trace.meta.update(control_rate_hz=float(controller.rate_hz), substeps=self.substeps,
                               full_rows_every_s=max(self._full_every, self.substeps) * self.dt)
        self._sample()

    def _sample(self) -> None:
        """A full trace row now (the command and push force from now on)."""
        self._last_full = self.step
        self.trace.sample(self.robot, self.time_s, self.command, self.robot.external_force_n)

    @property
    def time_s(self) -> float:
        """Simulated time since reset."""
        return self.step * self.dt

    def steps_for(self, seconds: float) -> int:
        """Whole physics steps closest to ``seconds``."""
        return int(round(seconds / self.dt))

    def run(self, n_steps: int, on_control: Callable[["Episode"], bool | None] | None = None,
            work_log: list | None = None, dense: bool = False) -> bool:
        """Advance ``n_steps`` physics steps, the controller called at its rate.

        ``on_control`` is called after each controller period boundary (and at the end);
        returning True stops early. ``dense`` adds a trace row (motor columns) after every
        physics step, as the energy needs. With ``work_log``, (time, torque, velocity) is
        appended after every physics step (stepping one step at a time). Returns True when
        stopped early.
        """
        return drive(self.steps(n_steps, on_control, work_log, dense))

    def steps(self, n_steps: int, on_control: Callable[["Episode"], bool | None] | None = None,
              work_log: list | None = None, dense: bool = False) -> "Steps[bool]":
        """:meth:`run` as a generator: yields this episode at every controller tick for its targets."""
        end = self.step + n_steps
        self._sample()   # the command or push force may have changed since the last row
        self.trace.reserve((n_steps if dense else 0) + n_steps // self.substeps + 2)
        try:
            return (yield from self._run(end, on_control, work_log, dense))
        finally:
            self._sample()   # the state where the run ends (the end of a phase, a fall, a failure)

    def _run(self, end: int, on_control, work_log, dense: bool) -> "Steps[bool]":
        robot, trace, dt = self.robot, self.trace, self.dt
        while self.step < end:
            if self.step == self._next_control:
                yield self   # the driver sets self.targets
                self._next_control += self.substeps
            n = min(self._next_control, end) - self.step
            if work_log is not None:
                for _ in range(n):
                    self._advance(1)
                    work_log.append((self.time_s, robot.drive_torque_nm().copy(), robot.joint_velocity_rad_s().copy()))
            elif dense:
                first = self.step + 1
                torque, qvel = self._advance(n, record=True)
                trace.dense_at(np.arange(first, first + n) * dt, torque, qvel[1:], self.command,
                               robot.external_force_n)
            else:
                self._advance(n)
            if self.step - self._last_full >= self._full_every:
                self._sample()
            if self.step == self._next_control or self.step == end:
                if self.observer is not None:
                    self.observer(robot)
                if on_control is not None and on_control(self):
                    return True
        return False

    def _advance(self, n: int, record: bool = False):
        try:
            recorded = self.robot.step(self.targets, n, record)
        except SimulationError as exc:
            raise TrialError(f"simulation failed at t = {self.time_s:.3f} s: {exc}", "numerical", self.time_s) from exc
        except FloatingPointError as exc:
            raise TrialError(f"simulation failed at t = {self.time_s:.3f} s: {exc}", "numerical", self.time_s) from exc
        self.step += n
        self.physics_steps += n
        return recorded

    def stand_checked(self, seconds: float, phase: str, extra: Callable[["Episode"], None] | None = None,
                      dense: bool = False) -> None:
        """Run ``seconds`` under the current command; a fall is a :class:`TrialError`."""
        drive(self.checked(seconds, phase, extra, dense))

    def checked(self, seconds: float, phase: str, extra: Callable[["Episode"], None] | None = None,
                dense: bool = False) -> "Steps[None]":
        """:meth:`stand_checked` as a generator (see :meth:`steps`)."""
        def check(ep: "Episode"):
            if extra is not None:
                extra(ep)
            reason = ep.robot.fall_reason()
            if reason is not None:
                raise TrialError(f"robot fell {phase} at t = {ep.time_s:.2f} s ({reason})", "fell", ep.time_s)
        yield from self.steps(self.steps_for(seconds), check, dense=dense)

    def finish(self) -> None:
        """Close the trace: a last row with the command and push force as they are now."""
        self._sample()
