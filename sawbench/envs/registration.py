"""Registration of ``sawbench/SaW-v0`` with Gymnasium.

Gymnasium 1.x no longer loads environment plugins from package entry points, so the
environment is registered by importing :mod:`sawbench.envs` (``import sawbench.envs``) or
by naming the module in the id, which Gymnasium imports first:
``gymnasium.make("sawbench.envs:sawbench/SaW-v0", ...)``.
"""
from __future__ import annotations

from ..errors import NotAvailable

ENV_ID = "sawbench/SaW-v0"
#: A factory: the environment in a ``TimeLimit`` of its recipe's episode (``spec.max_episode_steps``).
ENTRY_POINT = "sawbench.envs.saw_env:make_env"
#: The batched vector environment ``gymnasium.make_vec`` builds when no other mode is asked for.
VECTOR_ENTRY_POINT = "sawbench.envs.vector:SaWVectorEnv"


def register_envs() -> None:
    """Register ``sawbench/SaW-v0`` (once; a second call changes nothing)."""
    try:
        import gymnasium
    except ImportError:
        raise NotAvailable("the Gymnasium environment sawbench/SaW-v0", "gym") from None
    if ENV_ID not in gymnasium.registry:
        # max_episode_steps depends on the recipe: the entry point adds the TimeLimit itself
        gymnasium.register(id=ENV_ID, entry_point=ENTRY_POINT, vector_entry_point=VECTOR_ENTRY_POINT)
