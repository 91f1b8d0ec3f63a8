"""Gymnasium environments on sawbench's robots: ``sawbench/SaW-v0`` (docs/gym.md).

Importing this package registers the environment::

    import gymnasium, sawbench.envs
    env = gymnasium.make("sawbench/SaW-v0", robot="default-biped", recipe="sc")

Needs the ``gym`` extra (``pip install sawbench[gym]``).
"""
from __future__ import annotations

from .registration import ENV_ID, register_envs

register_envs()


def __getattr__(name: str):
    if name == "SaWEnv":   # imported on use: registering needs no MuJoCo model
        from .saw_env import SaWEnv
        return SaWEnv
    if name == "SaWVectorEnv":
        from .vector import SaWVectorEnv
        return SaWVectorEnv
    raise AttributeError(name)


__all__ = ["ENV_ID", "SaWEnv", "SaWVectorEnv", "register_envs"]
