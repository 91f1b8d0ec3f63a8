"""A generic adapter for exported TorchScript or ONNX locomotion policies.

Most legged_gym / IsaacLab-style policies are an MLP from a flat observation vector to
joint position offsets around a default pose. A declarative YAML spec says how the
observation is assembled and how the action becomes joint setpoints, so such a policy
needs no Python code. Example (Booster T1)::

    kind: policy
    policy: ${SAWBENCH_T1_DIR}/policy/T1.pt      # .pt/.jit = TorchScript, .onnx = ONNX
    decimation: 10                               # physics steps per policy step
    joints: [Left_Hip_Pitch, ...]                # policy order, by actuator name
    default_pose_rad: [-0.2, 0, 0, 0.4, -0.25, 0, ...]
    gains: {kp: [...], kd: [...]}                # replaces the profile's PD gains (a torque-driven
                                                 # robot needs them: its motors then run this PD law)
    action: {scale: 1.0, clip: 1.0}              # setpoint = default + scale·clip(action)
    gait: {frequency_hz: 1.5, stop_when_standing: true}
    observation:
      - {term: projected_gravity, source: "sensor:orientation"}
      - {term: base_ang_vel, source: "sensor:angular-velocity"}
      - {term: command, scale: [1.0, 1.0, 1.0]}
      - {term: gait_phase, functions: [cos, sin]}
      - {term: joint_pos}                         # relative to default_pose_rad
      - {term: joint_vel, scale: 0.1}
      - {term: last_action}

Observation terms (each with an optional ``scale``, one number or one per element):
``projected_gravity`` (3), ``base_ang_vel`` (3, body frame), ``base_lin_vel`` (3, body
frame), ``base_quat`` (4, w x y z), ``command`` (3: vx, vy, yaw rate), ``gait_phase``
(one per function of 2π·phase), ``joint_pos`` (q − default), ``joint_vel``,
``last_action`` (the clipped raw action of the previous step) and ``constant``.
``source`` for base terms is ``base`` (the base body's free joint) or ``sensor:<name>``.

Recurrent networks keep a memory between calls; the optional ``recurrent`` section says how
it is cleared at every trial start (:mod:`sawbench.sim.adapters.network`).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Literal, Optional, Union

import mujoco
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ...errors import ValidationError
from ...yamlio import validate_document
from ..controller import Command, Observation
from ..batching import NetworkController
from ..specpaths import PathCandidates, resolve_path
from .network import NetworkRunner, RecurrentSpec

FloatOrList = Union[float, list[float]]
TERM_SIZES = {"projected_gravity": 3, "base_ang_vel": 3, "base_lin_vel": 3, "base_quat": 4, "command": 3}


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ObsTerm(Strict):
    """One block of the observation vector, in order."""

    term: Literal["projected_gravity", "base_ang_vel", "base_lin_vel", "base_quat", "command", "gait_phase",
                  "joint_pos", "joint_vel", "last_action", "constant"]
    scale: FloatOrList = 1.0
    source: str = Field("base", description="'base' (free joint of the base body) or 'sensor:<name>'.")
    functions: list[Literal["sin", "cos"]] = Field(default_factory=lambda: ["sin", "cos"])
    values: list[float] = Field(default_factory=list, description="For term constant.")

    @model_validator(mode="after")
    def _source(self):
        if self.source != "base" and not self.source.startswith("sensor:"):
            raise ValueError(f"source must be 'base' or 'sensor:<name>', got {self.source!r}")
        if self.term == "constant" and not self.values:
            raise ValueError("term constant needs values")
        return self


class ActionSpec(Strict):
    scale: FloatOrList = 1.0
    clip: Optional[float] = Field(None, gt=0)


class GainsSpec(Strict):
    kp: FloatOrList
    kd: FloatOrList


class GaitSpec(Strict):
    frequency_hz: float = Field(gt=0)
    stop_when_standing: bool = Field(True, description="On the stand command the phase stops and gait inputs are zero.")
    zero_command_when_stopped: bool = True


class PolicySpec(Strict):
    """A TorchScript/ONNX policy and its observation/action conventions."""

    kind: Literal["policy"]
    description: str = ""
    policy: PathCandidates
    format: Literal["auto", "torchscript", "onnx"] = "auto"
    decimation: Optional[int] = Field(None, ge=1, description="Physics steps per policy step.")
    rate_hz: Optional[float] = Field(None, gt=0)
    joints: Optional[list[str]] = Field(None, description="Actuator names in policy order (default: the robot's order).")
    default_pose_rad: list[float]
    gains: Optional[GainsSpec] = None
    action: ActionSpec = Field(default_factory=ActionSpec)
    gait: Optional[GaitSpec] = None
    observation: list[ObsTerm] = Field(min_length=1)
    observation_clip: Optional[float] = Field(None, gt=0)
    recurrent: RecurrentSpec = Field(default_factory=RecurrentSpec)
    version: str = ""

    @model_validator(mode="after")
    def _rate(self):
        if (self.decimation is None) == (self.rate_hz is None):
            raise ValueError("give exactly one of decimation or rate_hz")
        if any(t.term == "gait_phase" for t in self.observation) and self.gait is None:
            raise ValueError("a gait_phase observation term needs a gait section")
        return self


_DOWN = np.array([0.0, 0.0, -1.0])


def _rotate_inverse(q, v) -> np.ndarray:
    """v expressed in the frame of the (w, x, y, z) rotation q."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(q, dtype=float))
    return mat.reshape(3, 3).T @ v


class PolicyController(NetworkController):
    """An exported policy run as the spec says (see the module docstring)."""

    _network_attr = "runner"

    def __init__(self, spec: PolicySpec, runner, robot):
        self.spec = spec
        self.version = spec.version  # the records' controller version
        self.runner = runner
        names = robot.actuator_names()
        joints = spec.joints or names
        unknown = [j for j in joints if j not in names]
        if unknown or sorted(joints) != sorted(names):
            raise ValidationError(f"policy spec joints must name each actuator of robot {robot.profile.name!r} "
                                  f"once; unknown {unknown}, robot has {names}")
        # policy index i drives robot actuator order[i]
        self.order = np.array([names.index(j) for j in joints])
        self.n = len(joints)
        self.default = np.asarray(spec.default_pose_rad, dtype=float)
        if len(self.default) != self.n:
            raise ValidationError(f"default_pose_rad has {len(self.default)} values for {self.n} joints")
        self.action_scale = np.broadcast_to(np.asarray(spec.action.scale, float), (self.n,))
        self.rate_hz = spec.rate_hz or 1.0 / (spec.decimation * robot.physics_dt_s)
        if spec.gains is not None:
            kp = np.empty(self.n)
            kd = np.empty(self.n)
            kp[self.order] = np.broadcast_to(np.asarray(spec.gains.kp, float), (self.n,))
            kd[self.order] = np.broadcast_to(np.asarray(spec.gains.kd, float), (self.n,))
            if robot.profile.actuation.mode == "torque":
                robot.use_pd_drive(kp, kd)   # a torque-driven robot: the spec's PD law
            else:
                robot.set_pd_gains(kp, kd)
        self.base_body = robot.profile.base_body
        self.last_action = np.zeros(self.n)
        self.phase = 0.0

    def _base_adr(self, model):
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, self.base_body)
        for k in range(model.body_jntnum[body]):
            j = model.body_jntadr[body] + k
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                return int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])
        return None

    def reset(self, model: mujoco.MjModel, seed: int) -> None:
        """Resolve sensors and joints on ``model``; zero the previous action and the phase and
        clear the network's memory (:meth:`NetworkRunner.reset`), so every trial starts afresh."""
        acts = [int(a) for a in range(model.nu)]
        names = [model.actuator(a).name for a in acts]
        joint_ids = [int(model.actuator_trnid[names.index(n), 0]) for n in self._policy_joint_names(model)]
        self.qpos_idx = model.jnt_qposadr[joint_ids].copy()
        self.qvel_idx = model.jnt_dofadr[joint_ids].copy()
        self.free = self._base_adr(model)
        self.sensors: dict[str, tuple[int, int]] = {}
        self._plan: list = []    # (term, start, end, scale or None for one) of the observation vector
        total = 0
        for t in self.spec.observation:
            if t.source.startswith("sensor:"):
                name = t.source.split(":", 1)[1]
                sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
                if sid < 0:
                    raise ValidationError(f"policy spec: sensor {name!r} ({t.term}) is not in the model")
                self.sensors[name] = (int(model.sensor_adr[sid]), int(model.sensor_dim[sid]))
            elif t.term in TERM_SIZES and t.term != "command" and self.free is None:
                raise ValidationError(f"policy spec: {t.term} from 'base' needs a free joint on the base body")
            size = self._size(t)
            scale = np.asarray(t.scale, float)
            self._plan.append((t, total, total + size, None if np.all(scale == 1.0) else scale))
            total += size
        self.obs_dim = total
        self.last_action = np.zeros(self.n)
        self.phase = 0.0
        if hasattr(self.runner, "reset"):
            self.runner.reset()

    def _policy_joint_names(self, model) -> list[str]:
        return self.spec.joints or [model.actuator(int(a)).name for a in range(model.nu)]

    def _size(self, t: ObsTerm) -> int:
        if t.term in TERM_SIZES:
            return TERM_SIZES[t.term]
        if t.term == "gait_phase":
            return len(t.functions)
        if t.term == "constant":
            return len(t.values)
        return self.n

    def _quat(self, obs, t) -> np.ndarray:
        if t.source.startswith("sensor:"):
            adr, _ = self.sensors[t.source[7:]]
            return obs.sensordata[adr:adr + 4]
        qa, _ = self.free
        return obs.qpos[qa + 3:qa + 7]

    def _vector(self, obs, t) -> np.ndarray:
        if t.source.startswith("sensor:"):
            adr, dim = self.sensors[t.source[7:]]
            return obs.sensordata[adr:adr + dim]
        qa, va = self.free
        if t.term == "base_ang_vel":
            return obs.qvel[va + 3:va + 6]  # MuJoCo's free-joint angular velocity is in the body frame
        return _rotate_inverse(obs.qpos[qa + 3:qa + 7], obs.qvel[va:va + 3])

    def _gait_on(self, command: Command) -> bool:
        g = self.spec.gait
        return g is not None and not (g.stop_when_standing and command.is_stand)

    def observation_vector(self, obs: Observation, command: Command) -> np.ndarray:
        """The policy input for ``obs`` and ``command`` (updates nothing)."""
        x = np.empty(self.obs_dim)
        gait_on = self._gait_on(command)
        for t, lo, hi, scale in self._plan:
            if t.term == "projected_gravity":
                v = _rotate_inverse(self._quat(obs, t), _DOWN)
            elif t.term == "base_quat":
                v = np.asarray(self._quat(obs, t), float)
            elif t.term in ("base_ang_vel", "base_lin_vel"):
                v = np.asarray(self._vector(obs, t), float)
            elif t.term == "command":
                v = np.array([command.vx_m_s, command.vy_m_s, command.yaw_rate_rad_s])
                if self.spec.gait is not None and self.spec.gait.zero_command_when_stopped and not gait_on:
                    v = np.zeros(3)
            elif t.term == "gait_phase":
                angle = 2 * math.pi * self.phase
                v = np.array([math.sin(angle) if f == "sin" else math.cos(angle) for f in t.functions])
                if not gait_on:
                    v = np.zeros(len(t.functions))
            elif t.term == "joint_pos":
                v = obs.qpos[self.qpos_idx] - self.default
            elif t.term == "joint_vel":
                v = obs.qvel[self.qvel_idx]
            elif t.term == "last_action":
                v = self.last_action
            else:
                v = np.asarray(t.values, float)
            if scale is None:           # a scale of one: x * 1.0 is x
                x[lo:hi] = v
            else:
                np.multiply(v, scale, out=x[lo:hi])
        if self.spec.observation_clip is not None:
            x = np.clip(x, -self.spec.observation_clip, self.spec.observation_clip)
        return x

    # -- lock-step batching (sawbench.sim.batching); act: NetworkController's ----------------

    @property
    def input_size(self) -> int:
        """Length of the network's input."""
        return int(self.obs_dim)

    def batch_candidates(self, rows: int) -> list:
        """Makers of the network over ``rows`` trials (:meth:`NetworkRunner.batch_candidates`)."""
        return self.runner.batch_candidates(rows, self.obs_dim) if hasattr(self.runner, "batch_candidates") else []

    def begin_act(self, obs: Observation, command: Command) -> np.ndarray:
        """The network input of :meth:`act`."""
        return self.observation_vector(obs, command)

    def end_act(self, action: np.ndarray, command: Command) -> np.ndarray:
        """The setpoints of :meth:`act` for the network's ``action``."""
        if action.shape != (self.n,):
            raise ValidationError(f"policy returned {action.shape[0]} actions for {self.n} joints")
        return self.apply_action(action, command)

    def apply_action(self, action: np.ndarray, command: Command) -> np.ndarray:
        """Setpoints (robot actuator order) of a raw ``action`` (policy order): clip, remember
        it as the last action, advance the gait phase; what :meth:`act` does after the network."""
        if self.spec.action.clip is not None:
            action = np.clip(action, -self.spec.action.clip, self.spec.action.clip)
        self.last_action = action
        if self._gait_on(command):
            self.phase = math.fmod(self.phase + self.spec.gait.frequency_hz / self.rate_hz, 1.0)
        setpoints = np.empty(self.n)
        setpoints[self.order] = self.default + self.action_scale * action
        return setpoints


def controller_from_spec(data: dict, path: Path, lines, robot) -> PolicyController:
    """Build a :class:`PolicyController` from a parsed spec file for ``robot``."""
    spec = validate_document(PolicySpec, data, str(path), lines, "policy spec")
    if robot.profile.actuation.mode != "pd" and spec.gains is None:
        raise ValidationError(f"{path}: policy specs produce joint setpoints; robot {robot.profile.name!r} "
                              f"is {robot.profile.actuation.mode}-driven, so the spec must give the PD gains")
    policy_path = resolve_path(spec.policy, path.parent, f"{path}: policy")
    controller = PolicyController(spec, NetworkRunner(policy_path, spec.format, spec.recurrent), robot)
    controller.reset(robot.model, 0)
    probe = controller.runner(np.zeros(controller.obs_dim))
    if probe.shape != (controller.n,):
        raise ValidationError(f"{path}: the policy maps {controller.obs_dim} inputs to {probe.shape[0]} outputs; "
                              f"the spec has {controller.n} joints")
    controller.reset(robot.model, 0)   # the probe leaves no state behind
    return controller
