"""A recurrent TorchScript policy on a 2 ms model, for the simulate benchmarks.

The Booster T1 model (12 leg joints, 2 ms step; read from ``../shared/third_party/booster-t1``
or $SAWBENCH_T1_DIR) driven at 50 Hz by a recurrent policy exported the way legged_gym /
unitree_rl_gym export theirs: TorchScript, the memory (an LSTM of 256 units, rsl_rl's
default) in buffers carried from one call to the next, and a ``reset_memory()`` method.
So that the robot stands and walks as the T1 does, the action is the booster_gym walking
policy's (the T1's ``T1.pt``, called inside the module) plus a linear read-out of the
LSTM whose weights are zero: every call runs the LSTM and carries its memory, as a
trained recurrent policy's would, at the cost of one. :func:`write_recurrent_policy`
writes the module and its policy spec (the T1 spec's observation, gains and action, with
``recurrent: {reset: method}``) into a folder.
"""
from __future__ import annotations

from pathlib import Path

import torch

HIDDEN = 256
OBS = 47
ACTIONS = 12


class RecurrentActor(torch.nn.Module):
    """The T1 walking policy plus an LSTM whose memory lives in buffers (see the module docstring)."""

    def __init__(self, walk: torch.nn.Module, n_in: int = OBS, n_out: int = ACTIONS, hidden: int = HIDDEN):
        super().__init__()
        self.walk = walk
        self.memory = torch.nn.LSTM(n_in, hidden, num_layers=1)
        self.read_out = torch.nn.Linear(hidden, n_out)
        torch.nn.init.zeros_(self.read_out.weight)
        torch.nn.init.zeros_(self.read_out.bias)
        self.register_buffer("hidden_state", torch.zeros(1, 1, hidden))
        self.register_buffer("cell_state", torch.zeros(1, 1, hidden))

    def forward(self, x):
        y, (h, c) = self.memory(x.unsqueeze(0), (self.hidden_state, self.cell_state))
        self.hidden_state[:] = h
        self.cell_state[:] = c
        return self.walk(x) + self.read_out(y.squeeze(0))

    @torch.jit.export
    def reset_memory(self):
        self.hidden_state[:] = 0.0
        self.cell_state[:] = 0.0


SPEC = """\
kind: policy
description: recurrent TorchScript policy (LSTM 256 + MLP, memory in buffers) for the simulate benchmark
policy: recurrent.pt
format: torchscript
decimation: 10
joints: [Left_Hip_Pitch, Left_Hip_Roll, Left_Hip_Yaw, Left_Knee_Pitch, Left_Ankle_Pitch, Left_Ankle_Roll,
         Right_Hip_Pitch, Right_Hip_Roll, Right_Hip_Yaw, Right_Knee_Pitch, Right_Ankle_Pitch, Right_Ankle_Roll]
default_pose_rad: [-0.2, 0.0, 0.0, 0.4, -0.25, 0.0, -0.2, 0.0, 0.0, 0.4, -0.25, 0.0]
gains:
  kp: [200, 200, 200, 200, 50, 50, 200, 200, 200, 200, 50, 50]
  kd: [5, 5, 5, 5, 1, 1, 5, 5, 5, 5, 1, 1]
action: {scale: 1.0, clip: 1.0}
gait: {frequency_hz: 1.5, stop_when_standing: true}
observation:
  - {term: projected_gravity, source: "sensor:orientation"}
  - {term: base_ang_vel, source: "sensor:angular-velocity"}
  - {term: command}
  - {term: gait_phase, functions: [cos, sin]}
  - {term: joint_pos}
  - {term: joint_vel, scale: 0.1}
  - {term: last_action}
recurrent: {reset: method}
"""


def write_recurrent_policy(folder: Path, t1_policy: Path, seed: int = 0) -> Path:
    """Write ``recurrent.pt`` (around the T1 policy ``t1_policy``) and its spec ``recurrent.yaml``
    into ``folder``; the spec's path."""
    folder.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(seed)
    torch.jit.script(RecurrentActor(torch.jit.load(str(t1_policy), map_location="cpu"))).save(str(folder / "recurrent.pt"))
    spec = folder / "recurrent.yaml"
    spec.write_text(SPEC)
    return spec
