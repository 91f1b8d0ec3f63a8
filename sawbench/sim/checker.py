"""Checkers for plug-ins, in the spirit of Gymnasium's ``check_env``.

:func:`check_profile` validates a robot profile against its MuJoCo model (names exist,
counts match, the standing pose is sensible); :func:`check_controller` checks that a
controller honours the interface on a robot (rate, output shape, finite values, and
the same outputs for the same seed).
"""
from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from ..errors import SawbenchError, ValidationError
from .controller import STAND, Command, Controller
from .profile import RobotProfile, resolve_profile

_OBJ = mujoco.mjtObj


def _names(model, kind, count) -> list[str]:
    return [mujoco.mj_id2name(model, kind, i) or "" for i in range(count)]


def _closest(name: str, names: list[str]) -> str:
    import difflib

    near = difflib.get_close_matches(name, [n for n in names if n], n=3)
    return f" (did you mean {', '.join(repr(n) for n in near)}?)" if near else ""


def check_profile(profile: "RobotProfile | str | Path", raise_on_error: bool = False) -> list[str]:
    """Problems found checking ``profile`` against its model; empty when all is well.

    With ``raise_on_error`` a non-empty list is raised as :class:`ValidationError`.
    """
    profile = resolve_profile(profile)
    where = str(profile.source or profile.name)
    problems: list[str] = []

    def done() -> list[str]:
        if problems and raise_on_error:
            raise ValidationError(f"{where}: robot profile does not fit its model", problems)
        return problems

    try:
        path = profile.mjcf_path()
        model = mujoco.MjModel.from_xml_path(str(path))
    except SawbenchError as exc:
        problems.append(str(exc).replace("\n", " "))
        return done()
    except Exception as exc:  # MuJoCo's parser error
        problems.append(f"model.mjcf: MuJoCo cannot load it: {exc}")
        return done()

    bodies = _names(model, _OBJ.mjOBJ_BODY, model.nbody)
    geoms = _names(model, _OBJ.mjOBJ_GEOM, model.ngeom)
    sites = _names(model, _OBJ.mjOBJ_SITE, model.nsite)
    actuators = _names(model, _OBJ.mjOBJ_ACTUATOR, model.nu)
    joints = _names(model, _OBJ.mjOBJ_JOINT, model.njnt)

    def need(name, names, field, kind):
        if name not in names:
            problems.append(f"{field}: unknown {kind} {name!r}{_closest(name, names)}")
            return False
        return True

    need(profile.base_body, bodies, "base_body", "body")
    for i, foot in enumerate(profile.feet):
        for b in foot.bodies:
            need(b, bodies, f"feet[{i}].bodies", "body")
        for g in foot.geoms:
            need(g, geoms, f"feet[{i}].geoms", "geom")
    if profile.rope.site is not None:
        need(profile.rope.site, sites, "rope.site", "site")
    else:
        need(profile.rope.body, bodies, "rope.body", "body")
    if profile.fall.non_foot_contact:
        need(profile.model.floor_geom, geoms, "model.floor_geom", "geom")
    for b in profile.fall.allowed_contact_bodies:
        need(b, bodies, "fall.allowed_contact_bodies", "body")

    act = profile.actuation
    names = act.actuators if act.actuators is not None else actuators
    n = len(names)
    if model.nu == 0:
        problems.append("the model has no actuators")
    for a in names if act.actuators is not None else []:
        need(a, actuators, "actuation.actuators", "actuator")
    for a in names:
        if a in actuators:
            idx = actuators.index(a)
            if model.actuator_trntype[idx] != mujoco.mjtTrn.mjTRN_JOINT:
                problems.append(f"actuation: actuator {a!r} does not drive a joint")
    for field in ("kp", "kd", "torque_limit_nm"):
        value = getattr(act, field)
        if isinstance(value, list) and len(value) != n:
            problems.append(f"actuation.{field}: {len(value)} values for {n} actuators (wrong actuator count)")
        if value is not None and np.any(np.asarray(value, float) < 0):
            problems.append(f"actuation.{field}: values must be >= 0")
    if act.speed_torque_limit and (model.nuser_actuator < 1 or np.any(model.actuator_user[:, 0] <= 0)):
        problems.append("actuation.speed_torque_limit: every actuator needs its no-load motor speed (RPM) as `user`")

    pose = profile.standing_pose
    if pose.qpos is not None and len(pose.qpos) != model.nq:
        problems.append(f"standing_pose.qpos: {len(pose.qpos)} values, the model has nq={model.nq}")
    for j in pose.joint_positions_rad:
        need(j, joints, "standing_pose.joint_positions_rad", "joint")
    for name in profile.controllers:
        if not name:
            problems.append("controllers: empty controller name")
    if problems:
        return done()

    # The pose itself: build the robot (this also checks free-joint needs) and look at it.
    from .robot import SimRobot

    try:
        robot = SimRobot(profile)
    except SawbenchError as exc:
        problems.append(str(exc).replace("\n", " "))
        return done()
    reason = robot.fall_reason()
    if reason is not None:
        problems.append(f"standing_pose: the robot already counts as fallen at reset ({reason})")
    feet_z = min(float(p[:, 2].min()) for p in robot.foot_points().values())
    if feet_z > 0.05:
        problems.append(f"standing_pose: the feet start {feet_z:.3f} m above the floor")
    rope_z = float(robot.rope_point()[2])
    if not 0.0 < rope_z < 3.0:
        problems.append(f"rope: attachment point is at {rope_z:.2f} m height")
    return done()


def check_controller(controller: Controller, robot, seconds: float = 0.3, seed: int = 7,
                     command: Command = STAND) -> list[str]:
    """Problems found running ``controller`` on ``robot`` for ``seconds``; empty when fine.

    Checks the interface, that the physics rate is a multiple of the controller rate,
    the output shape and finiteness, and determinism: two runs with the same seed must
    give identical targets. Raises :class:`ValidationError` when problems are found.
    """
    problems: list[str] = []
    name = type(controller).__name__
    if not isinstance(controller, Controller):
        problems.append(f"{name} lacks rate_hz, reset(model, seed) or act(obs, command)")
        raise ValidationError(f"controller {name} does not honour the interface", problems)
    rate = float(getattr(controller, "rate_hz", 0) or 0)
    if not rate > 0 or not math.isfinite(rate):
        problems.append(f"rate_hz must be a positive number, got {controller.rate_hz!r}")
        raise ValidationError(f"controller {name} does not honour the interface", problems)
    ratio = 1.0 / (rate * robot.physics_dt_s)
    if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
        problems.append(f"rate_hz {rate} is not a divisor of the physics rate {1 / robot.physics_dt_s:g} Hz")
        raise ValidationError(f"controller {name} does not honour the interface", problems)
    n_sub = int(round(ratio))
    steps = max(2, int(round(seconds * rate)))

    def run() -> list[np.ndarray]:
        robot.reset(seed)
        controller.reset(robot.model, seed)
        outs = []
        for _ in range(steps):
            out = np.asarray(controller.act(robot.observation(), command))
            outs.append(out.copy())
            if out.shape != (robot.n_actuators,):
                problems.append(f"act returned shape {out.shape}, expected ({robot.n_actuators},) "
                                f"(one target per actuator of robot {robot.profile.name!r})")
                return outs
            if not np.all(np.isfinite(out)):
                problems.append("act returned non-finite targets")
                return outs
            robot.step(out, n_sub)
        return outs

    first = run()
    if not problems:
        second = run()
        if len(first) != len(second) or any(not np.array_equal(a, b) for a, b in zip(first, second)):
            worst = max(float(np.max(np.abs(a - b))) for a, b in zip(first, second))
            problems.append(f"not deterministic: two runs with seed {seed} differ by up to {worst:.3g}")
    if problems:
        raise ValidationError(f"controller {name} on robot {robot.profile.name!r} failed its check", problems)
    return problems
