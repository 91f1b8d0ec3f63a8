"""Checkers for plug-ins, in the spirit of Gymnasium's ``check_env``.

:func:`check_profile` validates a robot profile against its MuJoCo model (names exist,
counts match, the standing pose is sensible); :func:`check_controller` checks that a
controller honours the interface on a robot (rate, output shape, finite values, and
the same outputs for the same seed, i.e. every episode starts afresh) and says which
torque limit applies per joint; :func:`check_loaded_controller` is the short version of
that determinism check ``sawbench simulate`` runs whenever it loads a controller, and
:func:`check_setup` what ``sawbench simulate --check`` prints
(:mod:`sawbench.sim.setup_check`).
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


def _difference(first, second, differ, seed, rate, robot) -> str:
    """What differed between two runs that should have been identical, in words."""
    if not differ:
        return f"not deterministic: two runs with seed {seed} made {len(first)} and {len(second)} calls"
    k = differ[0]
    a, b = first[k], second[k]
    j = int(np.argmax(np.abs(a - b)))
    names = robot.actuator_names() if hasattr(robot, "actuator_names") else [str(i) for i in range(len(a))]
    worst = max(float(np.max(np.abs(x - y))) for x, y in zip(first, second))
    return (f"not deterministic: two runs from a reset with seed {seed} differ from call {k + 1} of {len(first)} "
            f"(t={k / rate:.3f} s) on, first at actuator {names[j]!r} ({float(a[j])!r} then {float(b[j])!r}); "
            f"up to {worst:.3g} over {len(differ)} of {len(first)} calls")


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
            plain = (model.actuator_gaintype[idx] == mujoco.mjtGain.mjGAIN_FIXED
                     and model.actuator_gainprm[idx, 0] == 1.0
                     and model.actuator_biastype[idx] == mujoco.mjtBias.mjBIAS_NONE
                     and model.actuator_dyntype[idx] == mujoco.mjtDyn.mjDYN_NONE)
            if not plain:
                problems.append(f"actuation: actuator {a!r} is not a plain <motor> (force = ctrl); the drives "
                                "command ctrl = torque / gear, so its torque and limits would be wrong")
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


#: What to do about a controller whose episodes do not start afresh.
RESET_HINT = ("every reset(model, seed) must clear the controller's memory: for a recurrent policy give the "
              "module a reset_memory() method, declare its recurrent.hidden_state, or set recurrent.reset: "
              "reload in the policy spec (docs/simulate.md, 'Independent trials')")


def limit_lines(robot) -> list[str]:
    """Per actuator, the torque limit that applies and where it comes from (see
    :class:`sawbench.sim.limits.TorqueLimits`)."""
    limits = getattr(robot, "torque_limits", None)
    return [] if limits is None else [f"torque limit {line}" for line in limits.describe()]


def check_controller(controller: Controller, robot, seconds: float = 0.3, seed: int = 7,
                     command: Command = STAND, notes: "list[str] | None" = None) -> list[str]:
    """Problems found running ``controller`` on ``robot`` for ``seconds``; empty when fine.

    Checks the interface, that the physics rate is a multiple of the controller rate,
    the output shape and finiteness, and determinism: two runs from a reset with the same
    seed must give bit-for-bit identical targets (a controller whose memory survives
    ``reset`` fails this). Raises :class:`ValidationError` when problems are found.
    ``notes``, when given, receives what the check found out besides problems: the torque
    limit that applies per joint and its source, and how a policy clears its memory.
    """
    if notes is not None:
        notes.extend(limit_lines(robot))
        runner = getattr(controller, "runner", None)
        if runner is not None and hasattr(runner, "describe_reset"):
            notes.append(f"memory: at every reset the policy {runner.describe_reset()}")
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
        differ = [k for k, (a, b) in enumerate(zip(first, second)) if not np.array_equal(a, b)]
        if differ or len(first) != len(second):
            problems.append(_difference(first, second, differ, seed, rate, robot))
    if problems:
        raise ValidationError(f"controller {name} on robot {robot.profile.name!r} failed its check", problems)
    return problems


def check_loaded_controller(controller: Controller, robot, spec: str, seconds: float = 0.2) -> None:
    """The determinism check ``sawbench simulate`` runs when it loads a controller.

    The same short standing episode twice, each from ``robot.reset`` and
    ``controller.reset`` with the same seed; the targets must agree bit for bit, or the
    trials of a campaign would depend on their order and on the number of workers.
    Raises :class:`ValidationError` naming ``spec`` and what differed.
    """
    try:
        check_controller(controller, robot, seconds=seconds, seed=7, command=STAND)
    except ValidationError as exc:
        head = str(exc).split("\n")[0]
        raise ValidationError(f"controller spec {spec!r} cannot be simulated ({head})",
                              list(exc.problems) + [RESET_HINT]) from None


def check_setup(robot_spec: "str | Path", controller_spec: "str | None" = None) -> tuple[list[str], list[str]]:
    """``(problems, notes)`` of a robot profile and (optionally) a controller on it.

    What ``sawbench simulate --check`` prints: the profile checked against its model,
    then the controller checked on the robot (:func:`check_controller`), with the torque
    limit per joint and its source, the model's files and hash, and how a policy clears
    its memory.
    """
    from .provenance import model_files, model_sha256
    from .registry import resolve_controller
    from .robot import SimRobot

    problems = check_profile(robot_spec)
    if problems:
        return problems, []
    robot = SimRobot.from_profile(robot_spec)
    path = robot.profile.mjcf_path()
    files = model_files(path)
    notes = [f"model {path}: {len(files)} file(s), model_sha256 {model_sha256(path)}"]
    if controller_spec is None:
        notes.extend(limit_lines(robot))
        return [], notes
    try:
        controller = resolve_controller(controller_spec, robot)
        check_controller(controller, robot, notes=notes)
    except ValidationError as exc:
        problems = [str(exc).split("\n")[0], *exc.problems]
        if any(p.startswith("not deterministic") for p in exc.problems):
            problems.append(RESET_HINT)
    except SawbenchError as exc:
        problems = [str(exc)]
    return problems, notes
