"""The training spec's observation for a batch of robots at once, noise included.

The environment's observation *is* the generic policy adapter's
(:meth:`sawbench.sim.adapters.policy_spec.PolicyController.observation_vector`), so a
trained network runs unchanged in ``simulate``. :class:`ObservationBatch` computes the
same numbers for ``N`` robots in one pass: the same operations on the same values, so
without noise the result equals the adapter's bit for bit (``tests/envs/test_observation.py``
checks it on random states). The orientation goes through MuJoCo's own ``mju_quat2Mat``,
as the adapter's does, and the gait phase through :mod:`math`, once per robot.

Noise (a recipe's ``observation_noise``, :meth:`ObservationBatch.noise`) comes from each
robot's own draws for its episode: the base orientation turned by three small angles in
the world frame, then Gaussian noise on the angular velocity, the joint angles and the
joint velocities (before the joint velocity's scale), as the authors' training code adds
it. A joint encoder offset (``encoder_offset``) is added to the joint angles the policy reads.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import ValidationError
from ..reward import quaternions as quat

#: Terms the batch computes (the ones training specs use).
TERMS = ("projected_gravity", "base_ang_vel", "command", "joint_pos", "joint_vel", "last_action", "gait_phase",
         "constant")


@dataclass
class _Term:
    kind: str
    start: int
    size: int
    scale: np.ndarray
    adr: int = 0          # qpos/qvel/sensordata address of a base term
    sensor: bool = False
    functions: tuple = ()
    values: np.ndarray | None = None


class ObservationBatch:
    """Observations of ``n`` robots with one controller spec (``controller``: a reset
    :class:`~sawbench.sim.adapters.policy_spec.PolicyController` of the first robot)."""

    def __init__(self, controller, n: int):
        spec = controller.spec
        self.n, self.clip = int(n), spec.observation_clip
        self.qpos_idx, self.qvel_idx = controller.qpos_idx, controller.qvel_idx
        self.default = controller.default
        self.gait = spec.gait
        self.terms: list[_Term] = []
        start = 0
        for t in spec.observation:
            if t.term not in TERMS:
                raise ValidationError(f"the training environment computes no {t.term!r} observation term")
            size = controller._size(t)
            term = _Term(t.term, start, size, np.broadcast_to(np.asarray(t.scale, float), (size,)).copy(),
                         functions=tuple(t.functions), values=np.asarray(t.values, float))
            if t.term in ("projected_gravity", "base_ang_vel"):
                if t.source.startswith("sensor:"):
                    term.adr, term.sensor = controller.sensors[t.source[7:]][0], True
                else:
                    qa, va = controller.free
                    term.adr = qa + 3 if t.term == "projected_gravity" else va + 3
            self.terms.append(term)
            start += size
        self.dim = start
        self.out = np.zeros((self.n, self.dim))
        self._mat = np.zeros((self.n, 9))

    def compute(self, qpos: np.ndarray, qvel: np.ndarray, sensordata: np.ndarray, command: np.ndarray,
                last_action: np.ndarray, phase: np.ndarray, rows: np.ndarray,
                noise: "dict | None" = None, encoder_offset: "np.ndarray | None" = None) -> np.ndarray:
        """Observations ``(len(rows), dim)`` as float32 of robots ``rows``, from their ``qpos``,
        ``qvel``, ``sensordata`` (rows of the batch), commands ``(n, 3)``, last actions, gait
        phases (cycles) and, optionally, noise (:meth:`noise`) and encoder offsets (policy order)."""
        out, mat = self.out, self._mat
        gait_on = np.ones(self.n, dtype=bool)
        if self.gait is not None and self.gait.stop_when_standing:
            gait_on = ~np.all(command == 0.0, axis=1)
        for t in self.terms:
            block = out[rows, t.start:t.start + t.size]
            if t.kind == "projected_gravity":
                src = sensordata if t.sensor else qpos
                q = np.ascontiguousarray(src[rows, t.adr:t.adr + 4])
                if noise is not None:     # turned in the world frame: q_noise ⊗ q
                    q = np.ascontiguousarray(quat.multiply(noise["orientation"][rows], q))
                for j, i in enumerate(rows):
                    mujoco.mju_quat2Mat(mat[i], q[j])
                # R^T·(0, 0, −1): minus the matrix's last row (the adapter's product, term by term)
                block = -mat[rows][:, 6:9]
            elif t.kind == "base_ang_vel":
                src = sensordata if t.sensor else qvel
                block = src[rows, t.adr:t.adr + 3]
                if noise is not None:
                    block = block + noise["angular_velocity"][rows]
            elif t.kind == "command":
                block = command[rows]
                if self.gait is not None and self.gait.zero_command_when_stopped:
                    block = np.where(gait_on[rows, None], block, 0.0)
            elif t.kind == "joint_pos":
                block = qpos[rows][:, self.qpos_idx]
                if encoder_offset is not None:
                    block = block + encoder_offset[rows]
                if noise is not None:
                    block = block + noise["joint_position"][rows]
                block = block - self.default
            elif t.kind == "joint_vel":
                block = qvel[rows][:, self.qvel_idx]
                if noise is not None:
                    block = block + noise["joint_velocity"][rows]
            elif t.kind == "last_action":
                block = last_action[rows]
            elif t.kind == "gait_phase":
                block = np.array([[math.sin(2 * math.pi * phase[i]) if f == "sin" else math.cos(2 * math.pi * phase[i])
                                   for f in t.functions] if gait_on[i] else [0.0] * t.size for i in rows])
            else:
                block = np.broadcast_to(t.values, (len(rows), t.size))
            out[rows, t.start:t.start + t.size] = np.asarray(block, float) * t.scale
        x = out[rows]
        if self.clip is not None:
            x = np.clip(x, -self.clip, self.clip)
        return x.astype(np.float32)

    def noise(self, z: np.ndarray, rows, std: dict) -> dict:
        """The observation noise of robots ``rows`` from standard normal draws ``z``
        ``(len(rows), 6 + 2·J)`` (each robot's own, :class:`~sawbench.envs.randomization.EpisodePlan`)
        scaled by ``std``, the recipe's ``observation_noise`` as a mapping; arrays of the batch."""
        n, na = self.n, len(self.qpos_idx)
        scale = np.concatenate([np.full(3, std["orientation_rad"]), np.full(3, std["angular_velocity_radps"]),
                                np.full(na, std["joint_position_rad"]), np.full(na, std["joint_velocity_radps"])])
        z = np.asarray(z, dtype=float) * scale
        draws = {"orientation": np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)), "angular_velocity": np.zeros((n, 3)),
                 "joint_position": np.zeros((n, na)), "joint_velocity": np.zeros((n, na))}
        draws["orientation"][rows] = quat.from_euler_xyz(z[:, :3])
        draws["angular_velocity"][rows] = z[:, 3:6]
        draws["joint_position"][rows] = z[:, 6:6 + na]
        draws["joint_velocity"][rows] = z[:, 6 + na:]
        return draws
