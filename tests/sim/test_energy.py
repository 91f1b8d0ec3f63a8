"""The simulated energy is the motors' work summed physics step by physics step.

Each test runs an energy walk through the procedure (``run_walk_trial``) and, independently,
the same walk as a plain loop: the robot stepped one physics step at a time, the controller
called at its rate, and after every step of the walking window the work ``τ·ω·dt`` of each
joint added up (``τ`` the torque the drive applied in the step, ``ω`` the joint velocity
after it). The record must equal that sum to 1e-9, for the three work definitions, on a
torque-driven 2 ms robot and on a PD-driven one with a delay line, its damper as MuJoCo's
joint damping and the speed-torque limit.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from sawbench.errors import ValidationError
from sawbench.protocols import parse_protocol
from sawbench.sim.controller import Command
from sawbench.sim.energy import step_energy, trace_step_energy
from sawbench.sim.procedures import run_walk_trial
from sawbench.sim.robot import SimRobot
from sawbench.sim.trace import TraceRecorder
from sawbench.trials.trial import Trial

sys.path.insert(0, str(Path(__file__).resolve().parent))
import toy_robots as toys  # noqa: E402

SETTLE_S, WALK_S, AFTER_S = 0.3, 0.8, 0.2
PROTOCOL = ("test: velocity\nvelocity_x_m_s: 0.5\nduration_s: %s\ntrials: 1\nsettle_s: %s\nsettle_after_s: %s\n"
            % (WALK_S, SETTLE_S, AFTER_S))


class Swing:
    """Leg setpoints swinging at 2 Hz while walking is commanded, held otherwise."""

    rate_hz = 250.0

    def reset(self, model, seed):
        self.k = 0

    def act(self, obs, command):
        self.k += 1
        a = 0.6 * math.sin(2 * math.pi * 2.0 * self.k / self.rate_hz) if not command.is_stand else 0.0
        return np.array([0.3 + a, -0.6 - a, 0.3])


def _leg(tmp_path) -> SimRobot:
    act = "{mode: pd, kp: [30, 20, 5], kd: [1.0, 0.8, 0.2], delay_steps: 3, kd_as_joint_damping: true, " \
          "speed_torque_limit: true}"
    return SimRobot.from_profile(toys.write_leg(tmp_path, act))


ROBOTS = {
    "glider, torque, 2 ms": (lambda tmp: SimRobot.from_profile(toys.write_glider(tmp)), toys.GliderController),
    "leg, PD with delay and damper": (_leg, Swing),
}


def independent_loop(robot: SimRobot, controller, seed: int, definition: str) -> tuple[float, int]:
    """The walk stepped by hand; (work over the walking window, physics steps in it)."""
    dt = robot.physics_dt_s
    sub = int(round(1.0 / (controller.rate_hz * dt)))
    settle, walk, after = (int(round(s / dt)) for s in (SETTLE_S, WALK_S, AFTER_S))
    robot.reset(seed)
    controller.reset(robot.model, seed)
    work, steps, targets = 0.0, 0, None
    for k in range(settle + walk + after):
        command = Command(vx_m_s=0.5) if settle <= k < settle + walk else Command()
        if k % sub == 0:
            targets = controller.act(robot.observation(), command)
        robot.step(targets, 1)
        if settle <= k < settle + walk:
            power = robot.drive.torque_nm * robot.data.qvel[robot.qvel_idx]
            if definition == "positive_per_joint":
                power = np.maximum(power, 0.0)
            elif definition == "absolute":
                power = np.abs(power)
            work += float(power.sum()) * dt
            steps += 1
    return work, steps


@pytest.mark.parametrize("definition", ["positive_per_joint", "net", "absolute"])
@pytest.mark.parametrize("which", list(ROBOTS))
def test_the_record_is_the_sum_over_physics_steps(tmp_path, which, definition):
    make_robot, make_controller = ROBOTS[which]
    robot = make_robot(tmp_path)
    protocol = parse_protocol(PROTOCOL)
    row = Trial.standalone("velocity", velocity_x_m_s=0.5, duration_s=WALK_S)
    trace = TraceRecorder(robot)
    out = run_walk_trial(robot, make_controller(), protocol, row, seed=3, measure_energy=True,
                         work_definition=definition, trace=trace)
    expected, steps = independent_loop(robot, make_controller(), 3, definition)
    assert out["details"]["work_steps"] == steps == round(WALK_S / robot.physics_dt_s)
    assert abs(expected) > 0.05
    assert out["positive_work_j"] == pytest.approx(expected, rel=1e-9, abs=0)
    # the trial's trace holds what the sum needs: summing its rows gives the record
    trace.meta.update(energy_window_s=out["window_s"], work_definition=definition)
    assert trace_step_energy(trace).work_j == out["positive_work_j"]


def test_the_definitions_agree_with_each_other():
    rng = np.random.default_rng(1)
    t = np.arange(1, 201) * 0.002
    tau, omega = rng.normal(size=(200, 3)), rng.normal(size=(200, 3))
    parts = {d: step_energy(t, tau, omega, 0.002, (0.1, 0.3), d) for d in ("positive_per_joint", "net", "absolute")}
    assert parts["net"].steps == 100
    # |p| = 2·max(p, 0) − p, step by step
    assert parts["absolute"].work_j == pytest.approx(2 * parts["positive_per_joint"].work_j - parts["net"].work_j,
                                                     rel=1e-12)
    inside = slice(50, 150)                     # the steps ending in (0.1, 0.3]
    assert parts["net"].work_j == pytest.approx(float((tau[inside] * omega[inside]).sum()) * 0.002, rel=1e-12)


def test_a_window_without_a_row_per_step_is_refused():
    t = np.array([0.0, 0.002, 0.004, 0.008])   # the step ending at 0.006 s has no row
    with pytest.raises(ValidationError, match="one row per step"):
        step_energy(t, np.ones((4, 1)), np.ones((4, 1)), 0.002, (0.0, 0.008))
