"""One training episode drawn from a recipe, and its randomization applied to a robot.

:func:`plan_episode` draws, in a fixed order from one generator (so a seed replays an
episode): the domain randomization (:func:`sawbench.reward.sample_domain`), the commands
(:func:`sawbench.reward.sample_commands`), the pushes (:func:`sawbench.reward.sample_pushes`),
then the initial state (heading, joint noise), the joint encoder offsets and the clock's
phase, and the whole episode's policy-rate jitter and observation noise (one draw each per
episode). :class:`DomainRandomizer` applies a draw to a :class:`~sawbench.sim.robot.SimRobot`,
always starting again from the model as built, so episodes never compound:

- friction (every geom's sliding friction) and one mass scale: through the robot's
  :class:`~sawbench.sim.variation.Variation` (the code ``simulate``'s variation uses);
  with ``per_body``, one mass scale per body (its inertia scaled alike);
- the drive's delay: ``delay_steps`` control steps plus ``torque_delay_steps`` physics
  steps, on the drive's delay line (the command computed from the state that long ago);
- damping: every joint's passive damping (not the PD damping of a drive that runs its
  ``kd`` as joint damping), one scale for all or one per dof;
- centre of mass: added to the base body's (or, with ``per_body``, every body's);
- motor strength: the gain of every motor (its torque for a given command);
- PD gains: kp and kd scaled together; floor tilt: the floor geom's roll and pitch;
- contact stiffness: the time constant of the feet geoms' contacts; springs: every
  joint stiffness the model has.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import ValidationError
from ..reward import Recipe, sample_commands, sample_domain, sample_pushes
from ..reward import quaternions as quat
from ..sim.drives import PDDrive
from ..sim.robot import SimRobot
from ..sim.variation import Variation


@dataclass(frozen=True)
class EpisodePlan:
    """What one episode holds, per control step, and its first state."""

    #: ``(n_steps, 3)`` command ``[c_x, c_y, c_yaw]``.
    command: np.ndarray
    #: ``(n_steps, 3)`` push force at the rope point (N, world frame), 0 without a push.
    push_force: np.ndarray
    #: The domain randomization draw (:func:`sawbench.reward.sample_domain`).
    domain: dict
    #: The base's heading at the start (rad, added to the standing pose's).
    heading_rad: float = 0.0
    #: Noise on the actuated joints' angles at the start (rad, robot order).
    joint_noise_rad: np.ndarray | None = None
    #: Each joint encoder's offset for the episode (rad, robot order).
    encoder_offset_rad: np.ndarray | None = None
    #: The gait clock's phase at the start (cycles).
    clock_phase: float = 0.0
    #: ``(n_steps,)`` extra policy rate (Hz) of each step (None: none).
    rate_jitter_hz: np.ndarray | None = None
    #: ``(n_steps + 1, 6 + 2·J)`` standard normal draws of the observation noise of the first
    #: observation and of each step's (orientation 3, angular velocity 3, joint angles, joint
    #: velocities), scaled by the recipe's standard deviations when used (None: no noise).
    noise: np.ndarray | None = None


def plan_episode(recipe: Recipe, rng: np.random.Generator, robot: SimRobot | None = None) -> EpisodePlan:
    """Domain, commands, pushes and first state of one episode of ``recipe`` (module docstring).
    ``robot`` gives the physics step and the model's sizes (per-body draws need them)."""
    sizes = {} if robot is None else {"physics_dt_s": robot.physics_dt_s, "n_bodies": robot.model.nbody - 1,
                                      "n_dofs": robot.model.nv}
    domain = sample_domain(recipe, rng, **sizes)
    commands = sample_commands(recipe, rng)
    pushes = sample_pushes(recipe, rng)
    init, na = recipe.initial_state, (robot.n_actuators if robot is not None else 0)
    heading = float(rng.uniform(*init.heading_rad))
    noise = rng.normal(0.0, init.joint_position_noise_rad, na) if init.joint_position_noise_rad > 0 else np.zeros(na)
    offset = recipe.domain_randomization.encoder_offset_rad
    encoder = rng.uniform(-offset, offset, na) if offset > 0 else np.zeros(na)
    clock = recipe.clock
    phase = float(rng.uniform(0.0, 1.0)) if clock is not None and clock.random_phase else 0.0
    n = commands.command.shape[0]
    lo, hi = recipe.control.rate_jitter_hz
    jitter = rng.integers(lo, hi + 1, n) if hi > 0 else None
    std = recipe.observation_noise
    noisy = any(v > 0 for v in std.model_dump().values())
    draws = rng.standard_normal((n + 1, 6 + 2 * na)) if noisy else None
    return EpisodePlan(commands.command, pushes.force, domain, heading, noise, encoder, phase, jitter, draws)


class DomainRandomizer:
    """Applies domain draws to one robot (its model as built is kept here)."""

    def __init__(self, robot: SimRobot, decimation: int):
        self.robot, self.decimation = robot, int(decimation)
        m = robot.model
        self._nominal = {name: getattr(m, name).copy() for name in
                         ("dof_damping", "body_ipos", "actuator_gainprm", "geom_quat", "geom_sameframe",
                          "geom_solref", "jnt_stiffness")}
        self._changed = False   # masses or centres of mass off their place in the model
        drive = robot.drive
        self._free = np.ones(m.nv, dtype=bool)   # dofs whose damping is passive
        if getattr(drive, "kd_as_joint_damping", False):
            self._free[robot.qvel_idx] = False
        self._feet = np.array(sorted(robot.foot_geom_ids), dtype=int)
        self._springs = np.flatnonzero(self._nominal["jnt_stiffness"] > 0)
        self._fixed_gain = m.actuator_gaintype[robot.actuator_ids] == int(mujoco.mjtGain.mjGAIN_FIXED)
        self._gains = (drive.kp.copy(), drive.kd.copy()) if isinstance(drive, PDDrive) else None
        self._quat_adr = base_quaternion_address(robot)

    def apply(self, domain: dict) -> None:
        """Give the robot ``domain`` (resets it to the standing pose)."""
        robot, m = self.robot, self.robot.model
        per_body = np.ndim(domain["mass_scale"]) > 0
        delay = int(domain["delay_steps"]) * self.decimation + int(domain.get("torque_delay_steps", 0))
        robot.set_variation(Variation(friction_scale=domain["friction_scale"],
                                      mass_scale=1.0 if per_body else domain["mass_scale"], delay_steps=delay))
        nominal = self._nominal
        damping = np.broadcast_to(np.asarray(domain["damping_scale"], dtype=float), (m.nv,))
        m.dof_damping[self._free] = nominal["dof_damping"][self._free] * damping[self._free]
        offset = np.asarray(domain["com_offset_m"], dtype=float)
        m.body_ipos[:] = nominal["body_ipos"]
        if per_body:
            m.body_mass[1:] *= domain["mass_scale"]
            m.body_inertia[1:] *= np.asarray(domain["mass_scale"])[:, None]
            m.body_ipos[1:] += offset
        else:
            m.body_ipos[robot.base_id] += offset
        changed = per_body or bool(np.any(offset != 0.0))
        if changed or self._changed:   # derived constants follow the masses and centres of mass
            mujoco.mj_setConst(m, robot.data)
        self._changed = changed
        self._motors(domain)
        self._floor(domain)
        m.geom_solref[:] = nominal["geom_solref"]
        m.geom_solref[self._feet, 0] *= domain.get("contact_stiffness_scale", 1.0)
        m.jnt_stiffness[:] = nominal["jnt_stiffness"]
        m.jnt_stiffness[self._springs] *= domain.get("spring_scale", 1.0)
        robot.reset(0, noise=False)

    def _motors(self, domain: dict) -> None:
        robot, m = self.robot, self.robot.model
        strength = float(domain.get("motor_strength", 1.0))
        ids = robot.actuator_ids
        m.actuator_gainprm[ids] = self._nominal["actuator_gainprm"][ids]
        if strength != 1.0:
            if not np.all(self._fixed_gain):
                raise ValidationError(f"robot {robot.profile.name!r}: motor strength randomization needs actuators "
                                      "with a fixed gain (motor actuators)")
            m.actuator_gainprm[ids, 0] *= strength
        scale = float(domain.get("pd_gain_scale", 1.0))
        if self._gains is not None:
            robot.set_pd_gains(self._gains[0] * scale, self._gains[1] * scale)
        elif scale != 1.0:
            raise ValidationError(f"robot {robot.profile.name!r} has no PD drive; pd_gain_scale_range must be [1, 1]")

    def _floor(self, domain: dict) -> None:
        robot, m = self.robot, self.robot.model
        tilt = np.asarray(domain.get("floor_tilt_rad", (0.0, 0.0)), dtype=float)
        m.geom_quat[:] = self._nominal["geom_quat"]
        m.geom_sameframe[:] = self._nominal["geom_sameframe"]
        if np.any(tilt != 0.0):
            if robot.floor_id < 0:
                raise ValidationError(f"robot {robot.profile.name!r}: floor tilt needs the profile's floor geom")
            f = robot.floor_id
            m.geom_quat[f] = quat.multiply(quat.from_euler_xyz([tilt[0], tilt[1], 0.0]), self._nominal["geom_quat"][f])
            m.geom_sameframe[f] = int(mujoco.mjtSameFrame.mjSAMEFRAME_NONE)

    def start(self, plan: EpisodePlan) -> None:
        """Put the robot in the episode's first state: the standing pose turned to the plan's
        heading, with its joint noise (call after :meth:`apply`)."""
        robot = self.robot
        d = robot.data
        if plan.heading_rad and self._quat_adr is not None:
            a = self._quat_adr
            d.qpos[a:a + 4] = quat.multiply(quat.from_yaw(plan.heading_rad), d.qpos[a:a + 4])
        if plan.joint_noise_rad is not None and np.any(plan.joint_noise_rad):
            d.qpos[robot.qpos_idx] += plan.joint_noise_rad
        mujoco.mj_forward(robot.model, d)


def base_quaternion_address(robot: SimRobot) -> int | None:
    """qpos address of the base's orientation (its free or ball joint), or None."""
    m, base = robot.model, robot.base_id
    for j in range(m.body_jntadr[base], m.body_jntadr[base] + m.body_jntnum[base]):
        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            return int(m.jnt_qposadr[j]) + 3
        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
            return int(m.jnt_qposadr[j])
    return None
