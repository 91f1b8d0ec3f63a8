"""Roadrunner (osudrl) Digit LSTM policies: clock-free (70 inputs) and clock (76 inputs).

The observation, heading handling, clock and action mapping follow roadrunner's
``LocomotionEnv`` / ``LocomotionClockEnv`` at evaluation (no noise, no randomization):

- torso quaternion with the reference heading ψ_ref removed, sign fixed to w ≥ 0;
- the IMU gyro sensor (its frame is rotated, so it is not the torso-frame qvel);
- actuated and passive joint positions and velocities; the command (vx, vy, ω);
- for the clock policy: swing ratios, period shifts and sin/cos of the cycle phase.

ψ_ref starts at the robot's yaw and grows by ω / rate at every policy step: that growing
heading error is what makes the robot turn. The network is a two-layer LSTM followed by
a linear head; its output plus the per-joint offset is the joint position setpoint.

Weights load from ``actor.pt`` through torch when torch is installed, otherwise (or
with ``backend: numpy``) from ``actor_weights.npz`` + ``actor_meta.json``.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Literal, Optional

import mujoco
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ...errors import NotAvailable, ValidationError
from ...yamlio import validate_document
from ..controller import Command, Observation
from ..batching import NetworkController
from ..specpaths import PathCandidates, resolve_path
from .batched import _sigmoid


class ClockSpec(BaseModel):
    """Roadrunner's linear clock (LocomotionClockEnv)."""

    model_config = ConfigDict(extra="forbid")
    cycle_time_s: float = Field(0.7, gt=0)
    swing_ratios: tuple[float, float] = (0.5, 0.5)
    period_shifts: tuple[float, float] = (0.0, 0.5)


class RoadrunnerSpec(BaseModel):
    """A roadrunner LSTM checkpoint and how it sees the robot."""

    model_config = ConfigDict(extra="forbid")
    kind: Literal["roadrunner-lstm"]
    description: str = ""
    checkpoint: PathCandidates = Field(description="Folder with actor.pt and/or actor_weights.npz + actor_meta.json.")
    backend: Literal["auto", "torch", "numpy"] = "auto"
    rate_hz: float = Field(50.0, gt=0)
    action_offset_rad: list[float]
    passive_joints: list[str]
    gyro_sensor: str
    clock: Optional[ClockSpec] = None
    version: str = ""


# -- networks -----------------------------------------------------------------------------


class NumpyLSTM:
    """Stacked LSTM + linear head in numpy (PyTorch gate order i, f, g, o; float32)."""

    def __init__(self, weights: dict[str, np.ndarray], layers: int):
        f32 = np.float32
        self.layers = [(weights[f"lstm.weight_ih_l{k}"].astype(f32), weights[f"lstm.weight_hh_l{k}"].astype(f32),
                        (weights[f"lstm.bias_ih_l{k}"] + weights[f"lstm.bias_hh_l{k}"]).astype(f32))
                       for k in range(layers)]
        self.head_w = weights["means.weight"].astype(f32)
        self.head_b = weights["means.bias"].astype(f32)
        self.hidden = self.layers[0][1].shape[1]
        self.obs_dim = self.layers[0][0].shape[1]
        self.action_dim = self.head_w.shape[0]
        self.reset()

    def reset(self) -> None:
        self.h = [np.zeros(self.hidden, np.float32) for _ in self.layers]
        self.c = [np.zeros(self.hidden, np.float32) for _ in self.layers]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = obs.astype(np.float32)
        n = self.hidden
        for k, (w_ih, w_hh, b) in enumerate(self.layers):
            gates = w_ih @ x + w_hh @ self.h[k] + b
            i, f = _sigmoid(gates[:n]), _sigmoid(gates[n:2 * n])
            g, o = np.tanh(gates[2 * n:3 * n]), _sigmoid(gates[3 * n:])
            self.c[k] = f * self.c[k] + i * g
            self.h[k] = o * np.tanh(self.c[k])
            x = self.h[k]
        return (self.head_w @ x + self.head_b).astype(np.float64)

    def batched(self, rows: int):
        """The same network over ``rows`` lock-step trials (:mod:`sawbench.sim.adapters.batched`)."""
        from .batched import NumpyLSTMBatch
        return NumpyLSTMBatch(self, rows)


class TorchLSTM:
    """The same network run by torch from ``actor.pt``."""

    def __init__(self, path: Path):
        try:
            import torch
        except ImportError:
            raise NotAvailable("loading actor.pt", "torch") from None
        self.torch = torch
        _single_thread(torch)
        try:
            ckpt = torch.load(str(path), map_location="cpu", weights_only=True)
        except Exception as exc:
            raise ValidationError(f"{path}: cannot read the checkpoint: {exc}") from None
        state = ckpt.get("model_state_dict", ckpt) if isinstance(ckpt, dict) else None
        if state is None or "means.weight" not in state:
            raise ValidationError(f"{path}: expected a roadrunner LSTMActor checkpoint (model_state_dict with "
                                  "lstm.* and means.*)")
        _check_prenorm(ckpt.get("welford_state_n", 1), path)
        layers = sum(1 for k in state if k.startswith("lstm.weight_ih_l"))
        hidden = state["lstm.weight_hh_l0"].shape[1]
        self.obs_dim = state["lstm.weight_ih_l0"].shape[1]
        self.action_dim = state["means.weight"].shape[0]
        self.lstm = torch.nn.LSTM(self.obs_dim, hidden, num_layers=layers)
        self.head = torch.nn.Linear(hidden, self.action_dim)
        self.lstm.load_state_dict({k[5:]: v for k, v in state.items() if k.startswith("lstm.")})
        self.head.load_state_dict({"weight": state["means.weight"], "bias": state["means.bias"]})
        self.lstm.eval()
        self.reset()

    def reset(self) -> None:
        self.state = None

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        torch = self.torch
        with torch.no_grad():
            x = torch.as_tensor(obs, dtype=torch.float32).view(1, 1, -1)
            y, self.state = self.lstm(x, self.state)
            return self.head(y[0, 0]).numpy().astype(np.float64)

    def batched(self, rows: int):
        """The same network over ``rows`` lock-step trials (:mod:`sawbench.sim.adapters.batched`)."""
        from .batched import TorchLSTMBatch
        return TorchLSTMBatch(self, rows)


def _single_thread(torch) -> None:
    """Use one intra-op thread: a 64-unit LSTM gains nothing from threads, and parallel
    trial workers would otherwise oversubscribe the cores (measured: 10x slower)."""
    if torch.get_num_threads() > 1:
        torch.set_num_threads(1)


def _check_prenorm(n, path) -> None:
    n = int(np.asarray(n).reshape(-1)[0]) if n is not None else 1
    if n != 1:
        raise ValidationError(f"{path}: the policy uses input normalization (welford n={n}); "
                              "sawbench supports roadrunner policies trained without prenormalization")


def load_network(folder: Path, backend: str = "auto"):
    """The LSTM of a roadrunner checkpoint folder, with torch if possible (``auto``)."""
    pt, npz, meta = folder / "actor.pt", folder / "actor_weights.npz", folder / "actor_meta.json"
    use_torch = backend == "torch" or (backend == "auto" and pt.exists() and _torch_available())
    if use_torch:
        if not pt.exists():
            raise ValidationError(f"{folder}: backend torch needs actor.pt")
        return TorchLSTM(pt)
    if not (npz.exists() and meta.exists()):
        hint = " (or install torch to read actor.pt)" if pt.exists() else ""
        raise ValidationError(f"{folder}: expected actor_weights.npz and actor_meta.json{hint}")
    info = json.loads(meta.read_text())
    if info.get("model_class_name") != "LSTMActor" or info.get("bounded"):
        raise ValidationError(f"{meta}: expected an unbounded LSTMActor, got {info.get('model_class_name')}")
    _check_prenorm(info.get("welford_state_n", 1), meta)
    with np.load(npz) as z:
        weights = {k: z[k] for k in z.files}
    return NumpyLSTM(weights, layers=len(info.get("layers", [64, 64])))


def _torch_available() -> bool:
    try:
        import torch  # noqa: F401
    except ImportError:
        return False
    return True


# -- the controller ----------------------------------------------------------------------------


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (w, x, y, z) quaternions."""
    w1, x1, y1, z1 = a.tolist() if isinstance(a, np.ndarray) else a   # (Python floats: the same
    w2, x2, y2, z2 = b.tolist() if isinstance(b, np.ndarray) else b   # products, computed faster)
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


class RoadrunnerController(NetworkController):
    """A roadrunner Digit LSTM policy behind sawbench's controller interface."""

    def __init__(self, spec: RoadrunnerSpec, network, actuator_names: list[str], base_body: str):
        self.spec = spec
        self.net = network
        self.rate_hz = spec.rate_hz
        self.actuator_names = list(actuator_names)
        self.base_body = base_body
        self.offset = np.asarray(spec.action_offset_rad, dtype=float)
        n_in = 7 + 2 * len(actuator_names) + 2 * len(spec.passive_joints) + 3 + (6 if spec.clock else 0)
        self.obs_size = int(n_in)
        if network.obs_dim != n_in:
            raise ValidationError(f"roadrunner policy expects {network.obs_dim} inputs; this spec builds {n_in} "
                                  f"({'with' if spec.clock else 'without'} clock); check 'clock' in the spec")
        if network.action_dim != len(actuator_names) or len(self.offset) != len(actuator_names):
            raise ValidationError(f"roadrunner policy has {network.action_dim} outputs, action_offset_rad "
                                  f"{len(self.offset)}, robot {len(actuator_names)} actuators; they must agree")
        self.psi_ref = None
        self.phase_s = 0.0

    def reset(self, model: mujoco.MjModel, seed: int) -> None:
        """Look up the observed joints and sensor on ``model``; zero the LSTM state."""
        def joint(name):
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0:
                raise ValidationError(f"roadrunner spec: joint {name!r} is not in the model")
            return j

        acts = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in self.actuator_names]
        motor_j = [int(model.actuator_trnid[a, 0]) for a in acts]
        passive_j = [joint(n) for n in self.spec.passive_joints]
        self.motor_qpos = model.jnt_qposadr[motor_j].copy()
        self.motor_qvel = model.jnt_dofadr[motor_j].copy()
        self.passive_qpos = model.jnt_qposadr[passive_j].copy()
        self.passive_qvel = model.jnt_dofadr[passive_j].copy()
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, self.base_body)
        self.quat_adr = None
        for k in range(model.body_jntnum[body]):
            j = model.body_jntadr[body] + k
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
                self.quat_adr = int(model.jnt_qposadr[j])
            elif model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                self.quat_adr = int(model.jnt_qposadr[j]) + 3
        if self.quat_adr is None:
            raise ValidationError(f"roadrunner spec: base body {self.base_body!r} has no ball or free joint")
        sensor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, self.spec.gyro_sensor)
        if sensor < 0:
            raise ValidationError(f"roadrunner spec: gyro_sensor {self.spec.gyro_sensor!r} is not in the model")
        self.gyro_adr = int(model.sensor_adr[sensor])
        self.net.reset()
        self.psi_ref = None  # set from the robot's heading at the first call
        rng = np.random.default_rng(seed)
        # Roadrunner starts the clock at a random phase in [0, T).
        self.phase_s = float(rng.uniform(0.0, self.spec.clock.cycle_time_s)) if self.spec.clock else 0.0

    def observation_vector(self, obs: Observation, command: Command) -> np.ndarray:
        """The policy input for ``obs`` and ``command`` (updates nothing)."""
        q = obs.qpos[self.quat_adr:self.quat_adr + 4]
        psi = self.psi_ref if self.psi_ref is not None else _yaw(q)
        q_obs = quat_mul((math.cos(-psi / 2), 0.0, 0.0, math.sin(-psi / 2)), q)
        if q_obs[0] < 0:
            q_obs = -q_obs
        parts = [q_obs, obs.sensordata[self.gyro_adr:self.gyro_adr + 3],
                 obs.qpos[self.motor_qpos], obs.qvel[self.motor_qvel],
                 obs.qpos[self.passive_qpos], obs.qvel[self.passive_qvel],
                 (command.vx_m_s, command.vy_m_s, command.yaw_rate_rad_s)]
        if self.spec.clock is not None:
            c = self.spec.clock
            angle = 2 * math.pi * self.phase_s / c.cycle_time_s
            parts.append((*c.swing_ratios, *c.period_shifts, math.sin(angle), math.cos(angle)))
        x = np.empty(self.obs_size)
        start = 0
        for part in parts:     # written in place: the values np.concatenate would give
            end = start + len(part)
            x[start:end] = part
            start = end
        return x

    # -- lock-step batching (sawbench.sim.batching); act: NetworkController's ----------------

    @property
    def input_size(self) -> int:
        """Length of the network's input."""
        return self.obs_size

    def batch_candidates(self, rows: int) -> list:
        """Makers of the LSTM over ``rows`` trials (one way: the LSTM's batch dimension)."""
        return [lambda: self.net.batched(rows)] if hasattr(self.net, "batched") else []

    def begin_act(self, obs: Observation, command: Command) -> np.ndarray:
        """The network input of :meth:`act`."""
        if self.psi_ref is None:
            self.psi_ref = _yaw(obs.qpos[self.quat_adr:self.quat_adr + 4])
        return self.observation_vector(obs, command)

    def end_act(self, action: np.ndarray, command: Command) -> np.ndarray:
        """The setpoints of :meth:`act` for the network's ``action``."""
        # Roadrunner updates the heading reference and the clock after choosing the
        # action and before the next observation.
        self.psi_ref += command.yaw_rate_rad_s / self.rate_hz
        if self.spec.clock is not None:
            self.phase_s += 1.0 / self.rate_hz
            if self.phase_s > self.spec.clock.cycle_time_s:
                self.phase_s -= self.spec.clock.cycle_time_s
        return action + self.offset


def _yaw(q) -> float:
    w, x, y, z = q.tolist() if isinstance(q, np.ndarray) else q
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def controller_from_spec(data: dict, path: Path, lines, robot) -> RoadrunnerController:
    """Build a :class:`RoadrunnerController` from a parsed spec file for ``robot``."""
    spec = validate_document(RoadrunnerSpec, data, str(path), lines, "roadrunner-lstm spec")
    if robot.profile.actuation.mode != "pd":
        raise ValidationError(f"{path}: roadrunner policies output joint setpoints; robot "
                              f"{robot.profile.name!r} is {robot.profile.actuation.mode}-driven")
    folder = resolve_path(spec.checkpoint, path.parent, f"{path}: checkpoint")
    network = load_network(folder, spec.backend)
    return RoadrunnerController(spec, network, robot.actuator_names(), robot.profile.base_body)
