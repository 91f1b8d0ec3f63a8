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
- energy: the same walk; the work over the walking window (walk command to stand
  command) is summed per physics step from the drive torque of the step and the joint
  velocity after it (:mod:`sawbench.sim.energy`), which the trial's trace holds
  (:mod:`sawbench.sim.trace`).

Every procedure records the trial's trace into a :class:`~sawbench.sim.trace.TraceRecorder`
(its own, or the ``trace`` argument, which the runner passes to keep it).

Each procedure is written once, as a generator of an episode's steps (:data:`STEPS`: it
yields at every controller tick, :mod:`sawbench.sim.episode`); ``run_*_trial`` drives it
with the controller's own ``act`` (:data:`PROCEDURES`), the lock-step engine
(:mod:`sawbench.sim.lockstep`) drives many at once.

A fall outside a push trial, or a numerical blow-up of the simulator, is an error of the
trial (:class:`TrialError`, a :class:`SimulationError`), never a push fall.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np

from ..errors import SimulationError
from ..logs import measure
from ..trials.trial import TestName, Trial
from .controller import STAND, Command, Controller
from .energy import step_energy
from .episode import Episode, Observer, Steps, TrialError, drive
from .trace import TraceRecorder

__all__ = ["PROCEDURES", "STEPS", "Episode", "Observer", "StepCounter", "TrialError", "heading_unit",
           "run_energy_trial", "run_push_trial", "run_rotation_trial", "run_velocity_trial", "run_walk_trial",
           "trace_energy"]

if TYPE_CHECKING:  # pragma: no cover
    from .robot import SimRobot

#: A foot counts as lifted when its lowest sole point rises this far above the ground...
STEP_LIFT_M = 0.02
#: ... and as touching down again when it is back within this height.
STEP_TOUCHDOWN_M = 0.008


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


def _settle_s(protocol) -> float:
    """Standing time before the trial's command: the protocol's ``settle_s`` (every test)."""
    return float(protocol.settle_s)


# ---------------------------------------------------------------------------------------
# The procedures
# ---------------------------------------------------------------------------------------

def run_push_trial(robot: "SimRobot", controller: Controller, protocol, trial: Trial,
                   seed: int, variation: Mapping[str, Any] | None = None,
                   observer: Observer | None = None, trace: TraceRecorder | None = None) -> dict:
    """One push trial; returns ``fell``, ``steps_taken``, ``measured_force_n``,
    ``measured_duration_ms`` and ``details``.

    ``variation["push_onset_jitter_s"]`` (seconds) is added to the protocol's settle time.
    """
    return drive(push_steps(robot, controller, protocol, trial, seed, variation, observer, trace))


def push_steps(robot: "SimRobot", controller: Controller, protocol, trial: Trial, seed: int,
               variation: Mapping[str, Any] | None = None, observer: Observer | None = None,
               trace: TraceRecorder | None = None) -> "Steps[dict]":
    """:func:`run_push_trial` as the steps of an episode (see :mod:`sawbench.sim.episode`)."""
    variation = variation or {}
    ep = Episode(robot, controller, seed, observer, trace)
    force_n, duration_ms, direction = float(trial.force_n), float(trial.duration_ms), str(trial.direction)
    yield from ep.checked(_settle_s(protocol) + float(variation.get("push_onset_jitter_s", 0.0)), "before the push")

    onset_s = ep.time_s
    yaw = robot.base_yaw()
    unit = heading_unit(yaw, direction)
    force = np.array([unit[0] * force_n, unit[1] * force_n, 0.0])
    push_n = max(1, ep.steps_for(duration_ms / 1000.0))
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
        stopped = yield from ep.steps(push_n, watch)
    finally:
        robot.set_external_force(None)
    if not stopped:
        yield from ep.steps(ep.steps_for(float(protocol.recovery_window_s)), watch)
    ep.finish()
    ep.trace.meta.update(push_window_s=[onset_s, onset_s + push_n * ep.dt])
    return {
        "fell": bool(fall),
        "steps_taken": counter.steps,
        "measured_force_n": force_n,
        "measured_duration_ms": push_n * ep.dt * 1000.0,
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
                       observer: Observer | None = None, trace: TraceRecorder | None = None) -> dict:
    """One in-place rotation; returns ``angle_error_deg``, ``actual_rotation_deg``,
    ``drift_m`` and ``details``."""
    return drive(rotation_steps(robot, controller, protocol, trial, seed, variation, observer, trace))


def rotation_steps(robot: "SimRobot", controller: Controller, protocol, trial: Trial, seed: int,
                   variation: Mapping[str, Any] | None = None, observer: Observer | None = None,
                   trace: TraceRecorder | None = None) -> "Steps[dict]":
    """:func:`run_rotation_trial` as the steps of an episode."""
    ep = Episode(robot, controller, seed, observer, trace)
    omega, duration_s = float(trial.omega_rad_s), float(trial.duration_s)
    radius = float(protocol.circle_diameter_m) / 2.0
    yield from ep.checked(_settle_s(protocol), "while standing before the rotation")

    centre = robot.base_position()[:2].copy()
    yaws = [robot.base_yaw()]

    def sample(e: Episode) -> None:
        yaws.append(e.robot.base_yaw())

    t0 = ep.time_s
    ep.command = Command(yaw_rate_rad_s=omega)
    yield from ep.checked(duration_s, "while rotating", sample)
    t_stand = ep.time_s
    ep.command = STAND
    yield from ep.checked(float(protocol.settle_after_s), "after the stand command", sample)
    ep.finish()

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
                   work_definition: str | None = None, trace: TraceRecorder | None = None) -> dict:
    """One commanded walk: ``distance_m``, ``lateral_offset_m`` and, when energy is
    measured, ``positive_work_j``, ``work_definition`` and ``window_s``.

    The energy is the work over the walking window summed per physics step from the
    trace's rows (one per physics step there, :func:`trace_energy`).
    """
    return drive(walk_steps(robot, controller, protocol, trial, seed, variation, observer, measure_energy,
                            work_definition, trace))


def walk_steps(robot: "SimRobot", controller: Controller, protocol, trial: Trial, seed: int,
               variation: Mapping[str, Any] | None = None, observer: Observer | None = None,
               measure_energy: bool | None = None, work_definition: str | None = None,
               trace: TraceRecorder | None = None) -> "Steps[dict]":
    """:func:`run_walk_trial` as the steps of an episode."""
    ep = Episode(robot, controller, seed, observer, trace)
    vx, vy, duration_s = float(trial.velocity_x_m_s or 0.0), float(trial.velocity_y_m_s or 0.0), float(trial.duration_s)
    if measure_energy is None:
        measure_energy = trial.takes_energy
    definition = work_definition or getattr(protocol, "work_definition", "positive_per_joint")
    yield from ep.checked(_settle_s(protocol), "while standing before the walk")

    start = robot.base_position()[:2].copy()
    start_yaw = robot.base_yaw()
    t0 = ep.time_s
    ep.command = Command(vx_m_s=vx, vy_m_s=vy)

    def check(e: Episode) -> bool:
        reason = e.robot.fall_reason()
        if reason is not None:
            raise TrialError(f"robot fell while walking at t = {e.time_s:.2f} s ({reason})", "fell", e.time_s)
        return False

    # The trace's row at t0 (the state at the walk command) opens the window.
    yield from ep.steps(ep.steps_for(duration_s), check, dense=bool(measure_energy))
    t_stand = ep.time_s
    ep.command = STAND
    yield from ep.checked(float(protocol.settle_after_s), "after the stand command")
    ep.finish()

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
        energy = trace_energy(ep.trace, (t0, t_stand), definition)
        outcome.update(positive_work_j=energy.work_j, work_definition=definition, window_s=[t0, t_stand])
        outcome["details"]["work_steps"] = energy.steps
        ep.trace.meta.update(energy_window_s=[t0, t_stand], work_definition=definition)
    return outcome


def trace_energy(trace: TraceRecorder, window_s: tuple[float, float], definition: str):
    """The work over ``window_s`` of a trace's motor columns, summed per physics step (a
    :class:`~sawbench.sim.energy.StepEnergy`; see :mod:`sawbench.sim.energy`)."""
    return step_energy(trace.time_s, trace.matrix("torque_nm"), trace.matrix("velocity_rad_s"), trace.physics_dt_s,
                       window_s, definition)


def velocity_steps(robot, controller, protocol, trial, seed, variation=None, observer=None,
                   work_definition: str | None = None, trace: TraceRecorder | None = None) -> "Steps[dict]":
    """A velocity trial; carries the energy too when the schedule row says ``measures_energy``
    (``work_definition`` then comes from the campaign's energy protocol)."""
    return walk_steps(robot, controller, protocol, trial, seed, variation, observer,
                      work_definition=work_definition, trace=trace)


def energy_steps(robot, controller, protocol, trial, seed, variation=None, observer=None,
                 trace: TraceRecorder | None = None) -> "Steps[dict]":
    """An energy trial: the walk with work over the walking window, by the protocol's definition."""
    return walk_steps(robot, controller, protocol, trial, seed, variation, observer,
                      measure_energy=True, work_definition=protocol.work_definition, trace=trace)


def run_velocity_trial(robot, controller, protocol, trial, seed, variation=None, observer=None,
                       work_definition: str | None = None, trace: TraceRecorder | None = None) -> dict:
    """A velocity trial (:func:`velocity_steps`, driven by the controller's own ``act``)."""
    return drive(velocity_steps(robot, controller, protocol, trial, seed, variation, observer,
                                work_definition=work_definition, trace=trace))


def run_energy_trial(robot, controller, protocol, trial, seed, variation=None, observer=None,
                     trace: TraceRecorder | None = None) -> dict:
    """An energy trial (:func:`energy_steps`, driven by the controller's own ``act``)."""
    return drive(energy_steps(robot, controller, protocol, trial, seed, variation, observer, trace=trace))


#: Procedure per test name, run to the end: ``procedure(robot, controller, protocol, trial, seed,
#: variation=..., observer=..., trace=..., [work_definition=...])`` returns the outcome.
PROCEDURES: dict[str, Callable[..., dict]] = {
    TestName.PUSH: run_push_trial,
    TestName.ROTATION: run_rotation_trial,
    TestName.VELOCITY: run_velocity_trial,
    TestName.ENERGY: run_energy_trial,
}
#: The same procedures as generators of an episode's steps (the same arguments).
STEPS: dict[str, Callable[..., "Steps[dict]"]] = {
    TestName.PUSH: push_steps,
    TestName.ROTATION: rotation_steps,
    TestName.VELOCITY: velocity_steps,
    TestName.ENERGY: energy_steps,
}
