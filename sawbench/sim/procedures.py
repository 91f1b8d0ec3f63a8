"""The virtual test procedures: push, rotation, velocity and energy, run in MuJoCo.

Each procedure mirrors the manual one of the paper and returns the same measurements an
operator would write down (plus simulation-only ``details``):

- push: stand for the protocol's ``settle_s`` (plus a seeded onset jitter), pull
  horizontally at the rope point with ``force_n`` for ``duration_ms`` along the robot's
  heading frame *at push onset*, then watch the recovery window; a fall is judged by the
  robot profile's fall criteria (:meth:`SimRobot.fall_reason`).
- rotation: stand for the protocol's ``settle_s``, command the yaw rate for the
  duration, stand again and wait; the rotation is the unwrapped base yaw change, the
  drift the furthest sole point outside the start circle (centred on the base's start
  position on the ground).
- velocity: stand for the protocol's ``settle_s``, command the velocity for the
  duration, stand again and wait; the distance is the displacement of the base on the
  ground plane (the tape runs from the base's start mark to its end position),
  projected on the commanded direction in the heading frame at the start (signed), the
  lateral offset its perpendicular part.
- energy: the same walk; work is integrated over the walking window (walk command to
  stand command) from the drive torque and joint velocity sampled every physics step.

A fall outside a push trial, or a numerical blow-up of the simulator, is an error of the
trial (:class:`TrialError`, a :class:`SimulationError`), never a push fall.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np

from ..errors import SimulationError
from ..logs import measure
from ..trials.trial import Trial
from .controller import STAND, Command, Controller

if TYPE_CHECKING:  # pragma: no cover
    from .robot import SimRobot

#: Called after every controller period with the robot; used to grab video frames.
Observer = Callable[["SimRobot"], None]

#: A foot counts as lifted when its lowest sole point rises this far above the ground...
STEP_LIFT_M = 0.02
#: ... and as touching down again when it is back within this height.
STEP_TOUCHDOWN_M = 0.008


class TrialError(SimulationError):
    """A trial could not be completed (the robot fell outside a push, or the sim failed).

    ``kind`` is ``"fell"`` or ``"numerical"``; ``time_s`` the simulated time.
    """

    def __init__(self, message: str, kind: str = "fell", time_s: float | None = None):
        super().__init__(message)
        self.kind, self.time_s = kind, time_s


# ---------------------------------------------------------------------------------------
# Measurement math (pure functions, tested on hand-made data)
# ---------------------------------------------------------------------------------------

def heading_unit(yaw_rad: float, direction: str) -> np.ndarray:
    """World-frame horizontal unit vector of ``direction`` ("+x", "-x", "+y", "-y").

    The axes are the robot's heading frame for heading ``yaw_rad``: +x the facing
    direction, +y its left.
    """
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    axes = {"+x": (c, s), "-x": (-c, -s), "+y": (-s, c), "-y": (s, -c)}
    if direction not in axes:
        raise SimulationError(f"push direction {direction!r}: expected one of {', '.join(axes)}")
    return np.array(axes[direction], dtype=float)


# The distance, rotation and drift definitions are shared with the pose logs of real runs.
walk_displacement = measure.walk_displacement
unwrapped_rotation_deg = measure.unwrapped_rotation_deg
drift_outside_circle = measure.drift_outside_circle


def integrate_work(time_s, torque_nm, velocity_rad_s, definition: str) -> float:
    """Motor work (J) of the samples by ``definition`` (see :mod:`sawbench.logs.work`)."""
    from ..logs.work import integrate_work as _integrate

    return float(_integrate(np.asarray(time_s), np.asarray(torque_nm), np.asarray(velocity_rad_s), definition))


class StepCounter:
    """Counts steps (lift-off followed by touchdown) from each foot's lowest sole point."""

    def __init__(self, foot_points: Mapping[str, np.ndarray]):
        self.ground = {k: float(np.min(v[:, 2])) for k, v in foot_points.items()}
        self.lifted = {k: False for k in foot_points}
        self.steps = 0

    def update(self, foot_points: Mapping[str, np.ndarray]) -> None:
        """Feed the current sole points (per foot, (k, 3) world)."""
        for name, pts in foot_points.items():
            height = float(np.min(pts[:, 2])) - self.ground[name]
            if not self.lifted[name] and height > STEP_LIFT_M:
                self.lifted[name] = True
            elif self.lifted[name] and height < STEP_TOUCHDOWN_M:
                self.lifted[name] = False
                self.steps += 1


# ---------------------------------------------------------------------------------------
# The episode loop
# ---------------------------------------------------------------------------------------

class Episode:
    """Steps a robot under a controller, with the command switched at chosen times.

    The controller is called every ``physics_rate / rate_hz`` physics steps and its
    targets are held in between. The robot is stepped in whole controller periods unless
    an event (command change, push on/off) falls inside one, so the loop adds little to
    the cost of the physics.
    """

    def __init__(self, robot: "SimRobot", controller: Controller, seed: int,
                 observer: Observer | None = None):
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

    @property
    def time_s(self) -> float:
        """Simulated time since reset."""
        return self.step * self.dt

    def steps_for(self, seconds: float) -> int:
        """Whole physics steps closest to ``seconds``."""
        return int(round(seconds / self.dt))

    def run(self, n_steps: int, on_control: Callable[["Episode"], bool | None] | None = None,
            work_log: list | None = None) -> bool:
        """Advance ``n_steps`` physics steps.

        ``on_control`` is called after each controller period boundary (and at the end);
        returning True stops early. With ``work_log``, (time, torque, velocity) is appended
        after every physics step. Returns True when stopped early.
        """
        end = self.step + n_steps
        robot = self.robot
        while self.step < end:
            if self.step == self._next_control:
                self.targets = np.asarray(self.controller.act(robot.observation(), self.command), dtype=float)
                self._next_control += self.substeps
            n = min(self._next_control, end) - self.step
            if work_log is None:
                self._advance(n)
            else:
                for _ in range(n):
                    self._advance(1)
                    work_log.append((self.time_s, robot.drive_torque_nm().copy(), robot.joint_velocity_rad_s().copy()))
            if self.step == self._next_control or self.step == end:
                if self.observer is not None:
                    self.observer(robot)
                if on_control is not None and on_control(self):
                    return True
        return False

    def _advance(self, n: int) -> None:
        try:
            self.robot.step(self.targets, n)
        except SimulationError as exc:
            raise TrialError(f"simulation failed at t = {self.time_s:.3f} s: {exc}", "numerical", self.time_s) from exc
        except FloatingPointError as exc:
            raise TrialError(f"simulation failed at t = {self.time_s:.3f} s: {exc}", "numerical", self.time_s) from exc
        self.step += n
        self.physics_steps += n

    def stand_checked(self, seconds: float, phase: str, extra: Callable[["Episode"], None] | None = None) -> None:
        """Run ``seconds`` under the current command; a fall is a :class:`TrialError`."""
        def check(ep: "Episode"):
            if extra is not None:
                extra(ep)
            reason = ep.robot.fall_reason()
            if reason is not None:
                raise TrialError(f"robot fell {phase} at t = {ep.time_s:.2f} s ({reason})", "fell", ep.time_s)
        self.run(self.steps_for(seconds), check)


def _settle_s(protocol) -> float:
    """Standing time before the trial's command: the protocol's ``settle_s`` (every test)."""
    return float(protocol.settle_s)


# ---------------------------------------------------------------------------------------
# The procedures
# ---------------------------------------------------------------------------------------

def run_push_trial(robot: "SimRobot", controller: Controller, protocol, trial: Trial,
                   seed: int, variation: Mapping[str, Any] | None = None,
                   observer: Observer | None = None) -> dict:
    """One push trial; returns ``fell``, ``steps_taken``, ``measured_force_n``,
    ``measured_duration_ms`` and ``details``.

    ``variation["push_onset_jitter_s"]`` (seconds) is added to the protocol's settle time.
    """
    variation = variation or {}
    ep = Episode(robot, controller, seed, observer)
    force_n, duration_ms, direction = float(trial.force_n), float(trial.duration_ms), str(trial.direction)
    ep.stand_checked(_settle_s(protocol) + float(variation.get("push_onset_jitter_s", 0.0)), "before the push")

    onset_s = ep.time_s
    yaw = robot.base_yaw()
    unit = heading_unit(yaw, direction)
    force = np.array([unit[0] * force_n, unit[1] * force_n, 0.0])
    push_steps = max(1, ep.steps_for(duration_ms / 1000.0))
    rope = robot.rope_point()
    counter = StepCounter(robot.foot_points())
    fall: dict = {}

    def watch(e: Episode) -> bool:
        counter.update(e.robot.foot_points())
        reason = e.robot.fall_reason()
        if reason is not None:
            fall.update(reason=reason, time_s=e.time_s)
            return True
        return False

    robot.set_external_force(force)
    try:
        stopped = ep.run(push_steps, watch)
    finally:
        robot.set_external_force(None)
    if not stopped:
        ep.run(ep.steps_for(float(protocol.recovery_window_s)), watch)
    return {
        "fell": bool(fall),
        "steps_taken": counter.steps,
        "measured_force_n": force_n,
        "measured_duration_ms": push_steps * ep.dt * 1000.0,
        "details": {
            "push_onset_s": round(onset_s, 6),
            "heading_at_onset_rad": yaw,
            "force_world_n": [float(x) for x in force],
            "rope_point_m": [float(x) for x in rope],
            "fall_reason": fall.get("reason"),
            "fall_time_s": fall.get("time_s"),
            "physics_steps": ep.physics_steps,
            "sim_time_s": ep.time_s,
        },
    }


def run_rotation_trial(robot: "SimRobot", controller: Controller, protocol, trial: Trial,
                       seed: int, variation: Mapping[str, Any] | None = None,
                       observer: Observer | None = None) -> dict:
    """One in-place rotation; returns ``angle_error_deg``, ``actual_rotation_deg``,
    ``drift_m`` and ``details``."""
    ep = Episode(robot, controller, seed, observer)
    omega, duration_s = float(trial.omega_rad_s), float(trial.duration_s)
    radius = float(protocol.circle_diameter_m) / 2.0
    ep.stand_checked(_settle_s(protocol), "while standing before the rotation")

    centre = robot.base_position()[:2].copy()
    yaws = [robot.base_yaw()]

    def sample(e: Episode) -> None:
        yaws.append(e.robot.base_yaw())

    t0 = ep.time_s
    ep.command = Command(yaw_rate_rad_s=omega)
    ep.stand_checked(duration_s, "while rotating", sample)
    t_stand = ep.time_s
    ep.command = STAND
    ep.stand_checked(float(protocol.settle_after_s), "after the stand command", sample)

    actual = unwrapped_rotation_deg(np.array(yaws))
    commanded = math.degrees(omega * duration_s)
    feet = robot.foot_points()
    points = np.concatenate([np.asarray(p) for p in feet.values()])
    per_foot = {k: drift_outside_circle(v, centre, radius) for k, v in feet.items()}
    return {
        "angle_error_deg": actual - commanded,
        "actual_rotation_deg": actual,
        "drift_m": drift_outside_circle(points, centre, radius),
        "details": {
            "commanded_rotation_deg": commanded,
            "circle_centre_m": [float(x) for x in centre],
            "drift_per_foot_m": per_foot,
            "window_s": [t0, t_stand],
            "physics_steps": ep.physics_steps,
            "sim_time_s": ep.time_s,
        },
    }


def run_walk_trial(robot: "SimRobot", controller: Controller, protocol, trial: Trial,
                   seed: int, variation: Mapping[str, Any] | None = None,
                   observer: Observer | None = None, measure_energy: bool | None = None,
                   work_definition: str | None = None) -> dict:
    """One commanded walk: ``distance_m``, ``lateral_offset_m`` and, when energy is
    measured, ``positive_work_j``, ``work_definition`` and ``window_s``."""
    ep = Episode(robot, controller, seed, observer)
    vx, vy, duration_s = float(trial.velocity_x_m_s or 0.0), float(trial.velocity_y_m_s or 0.0), float(trial.duration_s)
    if measure_energy is None:
        measure_energy = trial.takes_energy
    definition = work_definition or getattr(protocol, "work_definition", "positive_per_joint")
    ep.stand_checked(_settle_s(protocol), "while standing before the walk")

    start = robot.base_position()[:2].copy()
    start_yaw = robot.base_yaw()
    t0 = ep.time_s
    work_log: list | None = None
    if measure_energy:
        # The first sample opens the window: the state at the walk command.
        work_log = [(t0, robot.drive_torque_nm().copy(), robot.joint_velocity_rad_s().copy())]
    ep.command = Command(vx_m_s=vx, vy_m_s=vy)

    def check(e: Episode) -> bool:
        reason = e.robot.fall_reason()
        if reason is not None:
            raise TrialError(f"robot fell while walking at t = {e.time_s:.2f} s ({reason})", "fell", e.time_s)
        return False

    ep.run(ep.steps_for(duration_s), check, work_log)
    t_stand = ep.time_s
    ep.command = STAND
    ep.stand_checked(float(protocol.settle_after_s), "after the stand command")

    distance, lateral = walk_displacement(start, robot.base_position()[:2], start_yaw, vx, vy)
    outcome: dict = {
        "distance_m": distance,
        "lateral_offset_m": lateral,
        "details": {
            "start_xy_m": [float(x) for x in start],
            "end_xy_m": [float(x) for x in robot.base_position()[:2]],
            "heading_at_start_rad": start_yaw,
            "distance_reference": "base",
            "physics_steps": ep.physics_steps,
            "sim_time_s": ep.time_s,
        },
    }
    if measure_energy:
        times = np.array([w[0] for w in work_log])
        torque = np.stack([w[1] for w in work_log])
        velocity = np.stack([w[2] for w in work_log])
        outcome.update(
            positive_work_j=integrate_work(times, torque, velocity, definition),
            work_definition=definition,
            window_s=[t0, t_stand],
        )
        outcome["details"]["work_samples"] = len(times)
    return outcome


def run_velocity_trial(robot, controller, protocol, trial, seed, variation=None, observer=None,
                       work_definition: str | None = None) -> dict:
    """A velocity trial; carries the energy too when the schedule row says ``measures_energy``
    (``work_definition`` then comes from the campaign's energy protocol)."""
    return run_walk_trial(robot, controller, protocol, trial, seed, variation, observer,
                          work_definition=work_definition)


def run_energy_trial(robot, controller, protocol, trial, seed, variation=None, observer=None) -> dict:
    """An energy trial: the walk with work over the walking window, by the protocol's definition."""
    return run_walk_trial(robot, controller, protocol, trial, seed, variation, observer,
                          measure_energy=True, work_definition=protocol.work_definition)


#: Procedure per test name.
PROCEDURES: dict[str, Callable[..., dict]] = {
    "push": run_push_trial,
    "rotation": run_rotation_trial,
    "velocity": run_velocity_trial,
    "energy": run_energy_trial,
}
