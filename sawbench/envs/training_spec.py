"""The default training spec of a robot: the generic policy spec the environment trains.

The environment's observation and action *are* a generic policy spec's
(:mod:`sawbench.sim.adapters.policy_spec`, ``kind: policy``), so a trained network runs
unchanged in ``sawbench simulate``: write this spec with ``policy: <file>`` beside it.

Per robot (:func:`training_spec`):

- ``joints``: every actuator of the profile, in profile order;
- ``default_pose_rad``: the standing pose's angle of each actuated joint;
- ``gains``: the profile's PD gains; a torque-driven profile (the default biped) has
  none, so they are derived from its torque limits: ``kp`` reaches the limit at
  :data:`FULL_TORQUE_ERROR_RAD` of error, ``kd = KD_PER_KP·kp`` (docs/gym.md);
- ``decimation``: the recipe's control period in physics steps of the profile's model;
- ``action``: ``setpoint = default + scale·clip(action, ±1)``, ``scale`` :data:`ACTION_SCALE_RAD`;
- ``observation``: projected gravity, base angular velocity (body frame; both from the
  base's free joint, or from the base's orientation and gyro sensors, :func:`base_sources`),
  the command, joint positions (relative to the default pose), joint velocities (× 0.1) and
  the last action, each element clipped to ±:data:`OBSERVATION_CLIP`. No gait clock: the
  paper's controller "does not require any form of reference or clock-based inputs";
- a recipe with a ``clock`` (the clock baseline) adds the clock's inputs as the authors'
  ``LocomotionClockEnv`` gives them: the swing ratios ``[r, 1 − r]``, the period shifts and
  the sine and cosine of the phase (the adapter's ``gait_phase``, running while standing too).
"""
from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from ..errors import ValidationError
from ..reward import Recipe
from ..sim.robot import SimRobot

#: Joint error (rad) at which a derived PD gain reaches the drive's torque limit.
FULL_TORQUE_ERROR_RAD = 0.5
#: Derived damping gain per unit of stiffness (s).
KD_PER_KP = 0.05
#: Setpoint offset (rad) of a full action (``|action| = 1``).
ACTION_SCALE_RAD = 0.5
#: Scale of the joint-velocity observation.
JOINT_VEL_SCALE = 0.1
#: Every observation element is clipped to ``±OBSERVATION_CLIP`` (the adapter's
#: ``observation_clip``), which bounds the observation space.
OBSERVATION_CLIP = 100.0

OBSERVATION_TERMS: list[dict[str, Any]] = [
    {"term": "projected_gravity"},
    {"term": "base_ang_vel"},
    {"term": "command"},
    {"term": "joint_pos"},
    {"term": "joint_vel", "scale": JOINT_VEL_SCALE},
    {"term": "last_action"},
]


def decimation(robot: SimRobot, recipe: Recipe) -> int:
    """Physics steps per control step: the recipe's ``control.dt_s`` over the model's timestep."""
    ratio = recipe.control.dt_s / robot.physics_dt_s
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-6:
        raise ValidationError(f"recipe {recipe.name!r}: control.dt_s {recipe.control.dt_s} s is not a whole number "
                              f"of robot {robot.profile.name!r}'s {robot.physics_dt_s} s physics steps")
    return n


def base_sources(robot: SimRobot) -> dict[str, str]:
    """Where the orientation and angular velocity come from: ``base`` (the base body's free
    joint) or, for a base without one (Digit's slide and ball joints), the orientation and
    gyro sensors on the base body or its sites (``sensor:<name>``)."""
    m = robot.model
    joints = range(m.body_jntadr[robot.base_id], m.body_jntadr[robot.base_id] + m.body_jntnum[robot.base_id])
    if any(m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE for j in joints):
        return {"projected_gravity": "base", "base_ang_vel": "base"}
    found: dict[str, str] = {}
    wanted = {int(mujoco.mjtSensor.mjSENS_FRAMEQUAT): "projected_gravity",
              int(mujoco.mjtSensor.mjSENS_GYRO): "base_ang_vel"}
    for i in range(m.nsensor):
        term = wanted.get(int(m.sensor_type[i]))
        if term is None or term in found:
            continue
        obj, kind = int(m.sensor_objid[i]), int(m.sensor_objtype[i])
        body = (int(m.site_bodyid[obj]) if kind == int(mujoco.mjtObj.mjOBJ_SITE)
                else obj if kind == int(mujoco.mjtObj.mjOBJ_BODY) else -1)
        if body == robot.base_id:
            found[term] = f"sensor:{m.sensor(i).name}"
    missing = [t for t in wanted.values() if t not in found]
    if missing:
        kinds = " or ".join("orientation (framequat)" if t == "projected_gravity" else "gyro" for t in missing)
        raise ValidationError(f"robot {robot.profile.name!r}: the base body has no free joint and no {kinds} "
                              f"sensor on it, so the observation has no source for {', '.join(missing)}")
    return found


def pd_gains(robot: SimRobot) -> tuple[list[float], list[float]]:
    """``(kp, kd)`` per actuator: the profile's, or derived from the torque limits (module docstring)."""
    act, n = robot.profile.actuation, robot.n_actuators
    if act.mode == "pd":
        kp = np.broadcast_to(np.asarray(act.kp, dtype=float), (n,))
        kd = np.broadcast_to(np.asarray(act.kd, dtype=float), (n,))
    else:
        lim = robot.torque_limits
        tau = np.minimum(np.abs(lim.low_nm), np.abs(lim.high_nm))
        if not np.all(np.isfinite(tau)):
            raise ValidationError(f"robot {robot.profile.name!r}: deriving PD gains needs a finite torque limit "
                                  "per actuator (ctrlrange or actuation.torque_limit_nm)")
        kp = tau / FULL_TORQUE_ERROR_RAD
        kd = KD_PER_KP * kp
    return [float(x) for x in kp], [float(x) for x in kd]


def training_spec(robot: SimRobot, recipe: Recipe) -> dict[str, Any]:
    """The generic policy spec (without ``policy``) the environment of ``robot`` trains."""
    kp, kd = pd_gains(robot)
    sources = base_sources(robot)
    default = robot.standing_qpos()[robot.qpos_idx]
    observation = [_with_source(t, sources) for t in OBSERVATION_TERMS]
    extra = {}
    if recipe.clock is not None:
        c = recipe.clock
        observation += [{"term": "constant", "values": [c.swing_ratio, 1.0 - c.swing_ratio]},
                        {"term": "constant", "values": [float(x) for x in c.period_shifts]},
                        {"term": "gait_phase", "functions": ["sin", "cos"]}]
        extra["gait"] = {"frequency_hz": 1.0 / c.cycle_time_s, "stop_when_standing": False,
                         "zero_command_when_stopped": False}
    return {
        "kind": "policy",
        "description": f"trained in sawbench/SaW-v0 on {robot.profile.name} with recipe {recipe.name}",
        "decimation": decimation(robot, recipe),
        "joints": robot.actuator_names(),
        "default_pose_rad": [float(x) for x in default],
        "gains": {"kp": kp, "kd": kd},
        "action": {"scale": ACTION_SCALE_RAD, "clip": 1.0},
        "observation": observation,
        "observation_clip": OBSERVATION_CLIP,
        **extra,
    }


def _with_source(term: dict, sources: dict[str, str]) -> dict:
    out = dict(term)
    if term["term"] in sources:
        out["source"] = sources[term["term"]]
    return out
