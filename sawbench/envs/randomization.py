"""One training episode drawn from a recipe, and its domain randomization applied to a robot.

:func:`plan_episode` draws, in a fixed order from one generator (so a seed replays an
episode): the domain randomization (:func:`sawbench.reward.sample_domain`), the commands
(:func:`sawbench.reward.sample_commands`) and the pushes (:func:`sawbench.reward.sample_pushes`).
:class:`DomainRandomizer` applies a draw to a :class:`~sawbench.sim.robot.SimRobot`,
always starting again from the model as built, so episodes never compound:

- friction and mass scale: through the robot's :class:`~sawbench.sim.variation.Variation`
  (the same code ``simulate``'s seeded variation uses);
- extra action delay: ``delay_steps`` control steps, as physics steps of the drive's delay line;
- damping scale: every joint's passive damping (not the PD damping of a drive that runs
  its ``kd`` as joint damping);
- centre-of-mass offset: added to the base body's centre of mass.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..reward import Recipe, sample_commands, sample_domain, sample_pushes
from ..sim.robot import SimRobot
from ..sim.variation import Variation


@dataclass(frozen=True)
class EpisodePlan:
    """What one episode holds, per control step."""

    #: ``(n_steps, 3)`` command ``[c_x, c_y, c_yaw]``.
    command: np.ndarray
    #: ``(n_steps, 3)`` push force at the rope point (N, world frame), 0 without a push.
    push_force: np.ndarray
    #: The domain randomization draw (:func:`sawbench.reward.sample_domain`).
    domain: dict


def plan_episode(recipe: Recipe, rng: np.random.Generator) -> EpisodePlan:
    """Domain, commands and pushes of one episode of ``recipe`` (module docstring)."""
    domain = sample_domain(recipe, rng)
    commands = sample_commands(recipe, rng)
    pushes = sample_pushes(recipe, rng)
    return EpisodePlan(commands.command, pushes.force, domain)


class DomainRandomizer:
    """Applies domain draws to one robot (its model as built is kept here)."""

    def __init__(self, robot: SimRobot, decimation: int):
        self.robot, self.decimation = robot, int(decimation)
        m = robot.model
        self._damping = m.dof_damping.copy()
        self._ipos = m.body_ipos[robot.base_id].copy()
        self._moved = False   # the base's centre of mass is off its place in the model
        drive = robot.drive
        self._free = np.ones(m.nv, dtype=bool)   # dofs whose damping is passive
        if getattr(drive, "kd_as_joint_damping", False):
            self._free[robot.qvel_idx] = False

    def apply(self, domain: dict) -> None:
        """Give the robot ``domain`` (resets it to the standing pose)."""
        robot, m = self.robot, self.robot.model
        robot.set_variation(Variation(friction_scale=domain["friction_scale"], mass_scale=domain["mass_scale"],
                                      delay_steps=int(domain["delay_steps"]) * self.decimation))
        m.dof_damping[self._free] = self._damping[self._free] * domain["damping_scale"]
        offset = np.asarray(domain["com_offset_m"], dtype=float)
        m.body_ipos[robot.base_id] = self._ipos + offset
        moved = bool(np.any(offset != 0.0))
        if moved or self._moved:   # derived constants follow the centre of mass
            mujoco.mj_setConst(m, robot.data)
        self._moved = moved
        robot.reset(0, noise=False)
