"""The hyper-parameters of a training run: defaults, the recipe's control rate, the command line.

The network follows the paper ("a (64, 64) two-layer long short-term memory (LSTM)
recurrent neural network" whose output is the PD setpoints): two LSTM layers of 64 units
for the actor, the same for the critic, and a linear layer from the last LSTM layer to the
action mean. The PPO settings are common choices for MuJoCo locomotion (docs/train.md);
the paper does not list its own.
"""
from __future__ import annotations

import math
from typing import Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError as PydanticError, model_validator

from ..errors import ValidationError


#: The ``sawbench train`` option of each field (errors name both).
OPTIONS = {"steps": "--steps", "seed": "--seed", "n_envs": "--envs", "n_steps": "--rollout-steps",
           "batch_size": "--batch-size", "n_epochs": "--epochs", "checkpoint_every": "--checkpoint-every",
           "mirror_coef": "--mirror"}

#: The authors' PPO settings (both published policies' experiment.info: "discount: 0.95",
#: "learn_stddev: False" with "std: 0.15" (rad of setpoint; 0.3 of sawbench's 0.5 rad action
#: unit), "grad_clip: 0.05", "epochs: 5", "a_lr: 0.0003", "clip: 0.2", "entropy_coeff: 0.0",
#: "mirror: 1", "num_steps: 50000" per update): ``--hyperparameters authors``.
AUTHORS = {"gamma": 0.95, "learn_std": False, "log_std_init": -1.2039728043259361, "max_grad_norm": 0.05,
           "n_epochs": 5, "learning_rate": 3e-4, "clip_range": 0.2, "ent_coef": 0.0, "mirror_coef": 1.0,
           "rollout_target": 50000}


def _name(field: str) -> str:
    """``field`` with its command-line option, e.g. ``n_steps (--rollout-steps)``."""
    return f"{field} ({OPTIONS[field]})" if field in OPTIONS else field


class TrainConfig(BaseModel):
    """Everything that decides a training run besides the robot, the recipe and the reward."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    steps: int = Field(ge=1, description="Environment steps (control steps summed over the envs) to train for.")
    seed: int = Field(0, ge=0, description="Seed of the networks, the sampling and the environments.")
    n_envs: int = Field(16, ge=1, le=256, description="Environments stepped together as one batch (one process).")
    n_steps: int = Field(128, ge=2, description="Steps per environment in one rollout.")
    batch_size: int = Field(512, ge=2, description="Steps per minibatch (RecurrentPPO cuts them into sequences).")
    n_epochs: int = Field(4, ge=1, description="Passes over each rollout.")
    learning_rate: float = Field(3e-4, gt=0)
    gamma: float = Field(0.99, gt=0, le=1, description="Discount per control step (0.99 at 50 Hz: about 2 s).")
    gae_lambda: float = Field(0.95, ge=0, le=1)
    clip_range: float = Field(0.2, gt=0)
    ent_coef: float = Field(0.0, ge=0)
    vf_coef: float = Field(0.5, gt=0)
    max_grad_norm: float = Field(0.5, gt=0)
    log_std_init: float = Field(-1.0, description="Initial log standard deviation of the Gaussian actions.")
    learn_std: bool = Field(True, description="Learn the actions' standard deviation (false: keep it fixed).")
    mirror_coef: float = Field(0.0, ge=0, description="Weight of the mirror loss (0: none).")
    torch_threads: int = Field(1, ge=1, le=64, description="Threads of torch's updates (the environment uses one).")
    lstm_hidden_size: int = Field(64, ge=1, description="Units per LSTM layer (the paper: 64).")
    n_lstm_layers: int = Field(2, ge=1, description="LSTM layers (the paper: 2).")
    normalize_observations: bool = Field(True, description="Running mean/variance normalisation of the "
                                         "observation (baked into the exported ONNX actor).")
    normalize_rewards: bool = Field(True, description="Scale the rewards by a running estimate of the return's "
                                    "spread (training only; the reward log has the environment's rewards).")
    checkpoint_every: Optional[int] = Field(None, ge=1, description="Steps between checkpoints (default: about a "
                                            "tenth of the run, whole rollouts).")

    @model_validator(mode="after")
    def _batch(self):
        if self.batch_size > self.rollout_steps:
            raise ValueError(f"{_name('batch_size')} {self.batch_size} is larger than a rollout "
                             f"({_name('n_steps')} {self.n_steps} x {_name('n_envs')} {self.n_envs} = "
                             f"{self.rollout_steps})")
        return self

    @property
    def rollout_steps(self) -> int:
        """Steps collected before each update (``n_steps`` per environment)."""
        return self.n_steps * self.n_envs

    @property
    def checkpoint_interval(self) -> int:
        """Steps between checkpoints: ``checkpoint_every``, else a tenth of the run in whole rollouts."""
        if self.checkpoint_every is not None:
            return self.checkpoint_every
        rollouts = math.ceil(self.steps / self.rollout_steps)
        return self.rollout_steps * max(1, math.ceil(rollouts / 10))

    @classmethod
    def build(cls, preset: str = "default", **values) -> "TrainConfig":
        """A config from keyword values (``None`` means the default); bad values raise
        :class:`~sawbench.errors.ValidationError` naming each option. ``preset`` ``authors``
        starts from the authors' settings (:data:`AUTHORS`; rollouts of about 50 000 steps
        over the environments) instead of sawbench's defaults."""
        if preset not in ("default", "authors"):
            raise ValidationError(f"--hyperparameters: {preset!r} is not one of: default, authors")
        given = {k: v for k, v in values.items() if v is not None}
        if preset == "authors":
            base = {k: v for k, v in AUTHORS.items() if k != "rollout_target"}
            n_envs = int(given.get("n_envs", cls.model_fields["n_envs"].default))
            n_steps = max(2, AUTHORS["rollout_target"] // n_envs)
            base.update(n_steps=n_steps, batch_size=min(8 * 300, n_steps * n_envs))   # 8 trajectories of 300 steps
            given = {**base, **given}
        try:
            return cls(**given)
        except PydanticError as exc:
            problems = [f"{_name('.'.join(str(p) for p in e['loc'])) or 'options'}: {e['msg']}" for e in exc.errors()]
            raise ValidationError("training options", problems) from None

    def policy_kwargs(self) -> dict:
        """Keyword arguments of sb3-contrib's ``MlpLstmPolicy`` for this config."""
        return {"lstm_hidden_size": self.lstm_hidden_size, "n_lstm_layers": self.n_lstm_layers,
                "enable_critic_lstm": True, "shared_lstm": False, "net_arch": {"pi": [], "vf": []},
                "log_std_init": self.log_std_init}
