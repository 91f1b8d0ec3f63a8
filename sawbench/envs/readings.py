"""What the batch reads from one robot's MuJoCo data after a step (:func:`read_robot`).

Into the batch's arrays, row ``i``: ``qpos``, ``qvel`` and ``sensordata`` (for the
observation) and the reward's readings (:class:`~sawbench.envs.state.Readings`): the base
body's orientation, position and velocity, each foot's first body's position and
orientation, the feet's floor contacts, the arm joints, and the drive's joint-side torque
in the last physics step (scaled by the episode's motor strength, which acts on the
motor's gain). Body frames, contacts and velocities are MuJoCo's from the last physics
step, as ``simulate``'s fall criteria read them.

The periodic clock reward also reads each foot's ground reaction force and 6-D velocity
(:func:`reads_of` says when); they cost a loop over the contacts, so only then.
"""
from __future__ import annotations

import mujoco
import numpy as np

from ..reward import RewardSpec
from ..reward.terms import TERM_READS

_BODY = mujoco.mjtObj.mjOBJ_BODY


def reads_of(spec: RewardSpec) -> frozenset:
    """The optional state fields the terms of ``spec`` read (``feet_force``, ``feet_lin_vel``, ...)."""
    out: set = set()
    for name in spec.used_terms():
        out.update(TERM_READS.get(name, ()))
    return frozenset(out)


def read_robot(batch, i: int) -> None:
    """Read robot ``i`` of ``batch`` (an :class:`~sawbench.envs.batch.EnvBatch`) into its arrays."""
    r = batch.robots[i]
    sim = r.sim
    d, m = sim.data, sim.model
    batch.qpos[i] = d.qpos
    batch.qvel[i] = d.qvel
    if m.nsensordata:
        batch.sensordata[i] = d.sensordata
    g = batch.readings
    base, feet = sim.base_id, batch.robot_targets.foot_bodies
    g.base_quat[i] = d.xquat[base]
    g.base_pos[i] = d.xpos[base]
    g.base_vel[i] = sim.base_velocity()
    g.feet_pos[i] = d.xpos[feet]
    g.feet_quat[i] = d.xquat[feet]
    g.contact[i] = sim.foot_contacts()
    g.arm_qpos[i] = d.qpos[batch.robot_targets.arm_qpos_idx]
    strength = float(r.plan.domain.get("motor_strength", 1.0)) if r.plan is not None else 1.0
    torque = sim.drive.torque_nm
    if strength != 1.0:   # the drive reports its command; the motor applied strength × it
        torque = torque + (strength - 1.0) * d.ctrl[sim.actuator_ids] * sim.drive.gear
    g.torque[i] = torque
    if "feet_force" in batch.reads:
        g.feet_force[i] = feet_forces(sim, r.foot_of_geom)
    if "feet_lin_vel" in batch.reads or "feet_ang_vel" in batch.reads:
        v = np.zeros(6)
        for f, body in enumerate(feet):
            mujoco.mj_objectVelocity(m, d, _BODY, int(body), v, 0)
            g.feet_vel[i, f, :3], g.feet_vel[i, f, 3:] = v[3:], v[:3]


def read_state_only(batch, i: int) -> None:
    """Only ``qpos``, ``qvel`` and ``sensordata`` of robot ``i`` (after a failed step)."""
    d = batch.robots[i].sim.data
    batch.qpos[i] = d.qpos
    batch.qvel[i] = d.qvel
    if d.sensordata.size:
        batch.sensordata[i] = d.sensordata


def foot_of_geom(sim) -> dict[int, int]:
    """Geom id → foot index (profile order) of every geom of each foot's bodies."""
    m, out = sim.model, {}
    for f, bodies in enumerate(sim.foot_body_ids.values()):
        for g in np.flatnonzero(np.isin(m.geom_bodyid, bodies)):
            out.setdefault(int(g), f)
    return out


def feet_forces(sim, feet: dict[int, int]) -> np.ndarray:
    """``(2,)`` magnitude of the summed contact force between each foot and the floor (N);
    ``feet``: :func:`foot_of_geom` of the robot."""
    m, d = sim.model, sim.data
    total = np.zeros((2, 3))
    if d.ncon == 0:
        return np.zeros(2)
    floor = sim.floor_id
    local, frame = np.zeros(6), np.zeros((3, 3))
    for c in range(d.ncon):
        contact = d.contact[c]
        g1, g2 = int(contact.geom1), int(contact.geom2)
        for mine, other in ((g1, g2), (g2, g1)):
            foot = feet.get(mine)
            if foot is not None and (other == floor if floor >= 0 else feet.get(other) != foot):
                mujoco.mj_contactForce(m, d, c, local)
                frame[:] = contact.frame.reshape(3, 3)
                total[foot] += local[:3] @ frame
    return np.linalg.norm(total, axis=1)
