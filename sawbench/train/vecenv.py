"""The training's vector environment: ``SaWVectorEnv`` seen as a Stable-Baselines3 ``VecEnv``.

``sawbench train`` steps all its environments as one batch (``SaWVectorEnv``, the
registered ``vector_entry_point`` of ``sawbench/SaW-v0``) in Gymnasium's same-step
autoreset mode, which returns what Stable-Baselines3 expects: an episode's end gives the
first observation of the next episode with the last one in ``info["terminal_observation"]``,
``info["TimeLimit.truncated"]`` when the episode was cut by time (so PPO bootstraps its
value), and ``info["episode"]`` (``r``: return, ``l``: length, ``t``: wall time) at the end
of every episode. Other steps get empty infos: the per-term rewards are summed here, over
the robots and steps, from the vector info's arrays (:meth:`GymnasiumVecEnv.take_terms`),
also per command phase (:data:`PHASES`, from each step's ``info["command"]``;
:meth:`GymnasiumVecEnv.take_phases`), and so is the time spent stepping the environment
(:attr:`GymnasiumVecEnv.env_seconds`).
"""
from __future__ import annotations

import time
from typing import Any, Callable, Optional

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv


#: The command phases the reward log splits the terms by: ``standing`` (``c = [0, 0, 0]``, the
#: reward's ``c_s`` branches), ``turning`` (in place: ``c_x = c_y = 0``, ``c_yaw != 0``) and
#: ``walking`` (``c_x`` or ``c_y`` not 0).
PHASES = ("standing", "turning", "walking")


def command_phase(command) -> np.ndarray:
    """The index into :data:`PHASES` of each command ``[c_x, c_y, c_yaw]`` (any leading axes)."""
    c = np.asarray(command, dtype=float)
    walking = np.any(c[..., :2] != 0.0, axis=-1)
    turning = ~walking & (c[..., 2] != 0.0)
    return np.where(walking, 2, np.where(turning, 1, 0))


def same_step_kwargs() -> dict:
    """The keyword arguments of ``gymnasium.make_vec`` this adapter needs."""
    from gymnasium.vector import AutoresetMode

    return {"autoreset_mode": AutoresetMode.SAME_STEP}


def split_info(info: dict, i: int) -> dict:
    """Environment ``i``'s part of a Gymnasium vector info (arrays with ``_key`` masks)."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if key.startswith("_"):
            continue
        mask = info.get(f"_{key}")
        if mask is not None and not bool(mask[i]):
            continue
        out[key] = split_info(value, i) if isinstance(value, dict) else value[i]
    return out


def flat_terms(terms: Any, prefix: str = "") -> dict[str, float]:
    """Reward terms as ``{name: float}``; a nested mapping gives ``outer.inner`` names."""
    out: dict[str, float] = {}
    if not isinstance(terms, dict):
        return out
    for key, value in terms.items():
        if isinstance(value, dict):
            out.update(flat_terms(value, f"{prefix}{key}."))
        else:
            try:
                out[f"{prefix}{key}"] = float(value)
            except (TypeError, ValueError):
                continue
    return out


class GymnasiumVecEnv(VecEnv):
    """Stable-Baselines3's view of a Gymnasium ``VectorEnv`` in same-step autoreset mode."""

    def __init__(self, venv):
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: Optional[np.ndarray] = None
        self._return = np.zeros(self.num_envs)
        self._length = np.zeros(self.num_envs, dtype=int)
        self._start = time.time()
        self._term_sums: dict[str, float] = {}
        self._term_steps = 0
        self._phase_sums: list[dict[str, float]] = [{} for _ in PHASES]
        self._phase_steps = np.zeros(len(PHASES), dtype=int)
        #: Wall time spent in the vector environment's ``step`` (s).
        self.env_seconds = 0.0

    def reset(self) -> np.ndarray:
        """Reset every environment (with the seeds given to :meth:`seed`, once)."""
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        obs, info = self.venv.reset(seed=seeds)
        self._reset_seeds()
        self.reset_infos = [split_info(info, i) for i in range(self.num_envs)]
        self._return[:] = 0.0
        self._length[:] = 0
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        t = time.perf_counter()
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        self.env_seconds += time.perf_counter() - t
        dones = np.logical_or(terminated, truncated)
        self._add_terms(info, dones)
        infos: list[dict] = [{} for _ in range(self.num_envs)]
        self._return += rewards
        self._length += 1
        final = info.get("final_info", {})
        for i in np.flatnonzero(dones):
            infos[i] = dict(split_info(final, i))
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i]) and not bool(terminated[i])
            infos[i]["episode"] = {"r": float(self._return[i]), "l": int(self._length[i]),
                                   "t": round(time.time() - self._start, 6)}
            self._return[i] = 0.0
            self._length[i] = 0
        return obs, np.asarray(rewards, dtype=np.float32), dones, infos

    def _add_terms(self, info: dict, dones: np.ndarray) -> None:
        """Sum this step's weighted reward terms over the robots, in all and per command phase
        (a finished episode's last step's terms and command come from its ``final_info``)."""
        final = info.get("final_info", {})
        phase = None
        if "command" in info or "command" in final:
            command = np.zeros((self.num_envs, 3))
            for part, mask in ((info, ~dones), (final, dones)):
                if "command" in part:
                    sel = mask & np.asarray(part.get("_command", np.ones(self.num_envs, dtype=bool)), dtype=bool)
                    command[sel] = np.asarray(part["command"], dtype=float)[sel]
            phase = command_phase(command)
            self._phase_steps += np.bincount(phase, minlength=len(PHASES))
        for part, mask in ((info.get("reward_terms"), None), (final.get("reward_terms"), dones)):
            if not part:
                continue
            for name, values in part.items():
                if name.startswith("_"):
                    continue
                have = part.get(f"_{name}")
                sel = np.ones(self.num_envs, dtype=bool) if have is None else np.asarray(have, dtype=bool)
                if mask is not None:
                    sel = sel & mask
                values = np.asarray(values, float)
                self._term_sums[name] = self._term_sums.get(name, 0.0) + float(values[sel].sum())
                if phase is not None:
                    for k, total in enumerate(np.bincount(phase[sel], weights=values[sel], minlength=len(PHASES))):
                        self._phase_sums[k][name] = self._phase_sums[k].get(name, 0.0) + float(total)
        self._term_steps += self.num_envs

    def take_terms(self) -> tuple[dict[str, float], int]:
        """The sums of each weighted reward term since the last call, and the robot-steps they cover."""
        out = (dict(self._term_sums), self._term_steps)
        self._term_sums, self._term_steps = {}, 0
        return out

    def take_phases(self) -> dict[str, tuple[dict[str, float], int]]:
        """Per command phase (:data:`PHASES`): the sums of each weighted term since the last call
        and the robot-steps of that phase (empty when the environment reports no command)."""
        out = {p: (dict(self._phase_sums[k]), int(self._phase_steps[k])) for k, p in enumerate(PHASES)}
        self._phase_sums, self._phase_steps = [{} for _ in PHASES], np.zeros(len(PHASES), dtype=int)
        return out if any(steps for _, steps in out.values()) else {}

    def close(self) -> None:
        self.venv.close()

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)

    def get_attr(self, attr_name: str, indices=None) -> list:
        values = self.venv.get_attr(attr_name)
        return [values[i] for i in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        values = list(self.venv.get_attr(attr_name))
        for i in self._indices(indices):
            values[i] = value
        self.venv.set_attr(attr_name, values)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list:
        results = self.venv.call(method_name, *args, **kwargs)
        return [results[i] for i in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self):  # pragma: no cover - training renders nothing
        return [None for _ in range(self.num_envs)]


def make_vec_env(env_id: str, n_envs: int, env_kwargs: dict, make_vec: Callable | None = None) -> GymnasiumVecEnv:
    """``gymnasium.make_vec(env_id, n_envs, **env_kwargs)`` in same-step autoreset mode as a
    ``VecEnv``: the environment's own vector entry point (``SaWVectorEnv`` for ``sawbench/SaW-v0``),
    else Gymnasium's synchronous vector env."""
    import gymnasium

    make = make_vec or gymnasium.make_vec
    spec = gymnasium.spec(env_id)
    if spec.vector_entry_point is not None:    # sawbench/SaW-v0: the batched SaWVectorEnv
        venv = make(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", **same_step_kwargs(),
                    **env_kwargs)
    else:
        venv = make(env_id, num_envs=n_envs, vectorization_mode="sync", vector_kwargs=same_step_kwargs(),
                    **env_kwargs)
    return GymnasiumVecEnv(venv)
