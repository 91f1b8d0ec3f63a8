"""The embedded default controller's cost per tick against the physics it drives.

Run:  python benchmarks/bench_default_controller.py  [--seconds 4] [--controller default]

The default biped's controller (a whole-body QP in Python, at every 500 Hz physics step) is
most of the time of every simulation of the default biped: the demo, the README's Quick start
and most simulation tests. This runs it in a closed loop on the embedded model, standing and
then walking at 1 m/s, and prints side by side, per tick: the controller's ``act``, the
robot's ``step`` (drive law and ``mj_step``), and a bare ``mj_step`` loop on the same model;
with the ratio of the controller to the physics. The machine's load average is printed with
the figures: compare the ratios, not the absolute microseconds.
"""
from __future__ import annotations

import argparse
import os
import time

import mujoco

from sawbench.sim.controller import Command
from sawbench.sim.registry import resolve_controller
from sawbench.sim.robot import SimRobot


def closed_loop(robot: SimRobot, controller, command: Command, ticks: int, per_tick: int) -> tuple[float, float]:
    """Seconds spent in ``act`` and in ``step`` over ``ticks`` control ticks of ``per_tick``
    physics steps each, from a standing reset."""
    robot.reset(seed=0)
    controller.reset(robot.model, seed=0)
    t_act = t_step = 0.0
    for _ in range(ticks):
        obs = robot.observation()
        t0 = time.perf_counter()
        targets = controller.act(obs, command)
        t1 = time.perf_counter()
        robot.step(targets, per_tick)
        t_act += t1 - t0
        t_step += time.perf_counter() - t1
    return t_act, t_step


def bare_steps(robot: SimRobot, steps: int) -> float:
    """Seconds of ``steps`` bare ``mj_step`` calls on the robot's model, from its standing pose."""
    robot.reset(seed=0)
    m, d = robot.model, robot.data
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0, help="simulated seconds per phase")
    parser.add_argument("--controller", default="default", help="controller spec (default: the embedded one)")
    args = parser.parse_args()
    robot = SimRobot.from_profile("default-biped")
    controller = resolve_controller(args.controller, robot)
    ticks = int(args.seconds * controller.rate_hz)
    per_tick = max(1, round(1.0 / (controller.rate_hz * robot.model.opt.timestep)))  # physics steps a tick
    print(f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(f"{'phase':<10}{'act µs/tick':>14}{'step µs/tick':>15}{'bare mj_step µs':>18}{'act / physics':>15}"
          f"{'moved m':>9}{'pelvis z m':>11}")
    for name, command in (("standing", Command()), ("walking", Command(vx_m_s=1.0))):
        t_act, t_step = closed_loop(robot, controller, command, ticks, per_tick)
        moved, height = float(robot.data.qpos[0]), float(robot.data.qpos[2])  # walked, and still up
        bare = bare_steps(robot, ticks * per_tick)  # (resets the robot: the state above is read first)
        print(f"{name:<10}{t_act / ticks * 1e6:>14.1f}{t_step / ticks * 1e6:>15.1f}{bare / ticks * 1e6:>18.1f}"
              f"{t_act / bare:>15.1f}{moved:>9.2f}{height:>11.2f}")
    print(f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
