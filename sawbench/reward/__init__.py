"""The paper's reward (Table I) and its training recipes (Single Contact, Single Contact++).

- :class:`RewardState`, :class:`RewardTargets`: the documented per-step state (arrays over
  time and/or robots) and the robot-specific targets (docs/reward.md has the layout);
- :mod:`~sawbench.reward.terms`: each Table I term as a pure vectorized function;
- :class:`RewardSpec`, :func:`load_reward_spec`, :func:`paper_reward_spec`,
  :func:`compute_reward`, :func:`resolve_reward_spec`: the weighted sum, as YAML a lab can vary;
- :mod:`~sawbench.reward.history`: the history-dependent fields, from traces or step by step;
- :class:`Recipe`, :func:`load_recipe`, :func:`shipped_recipe` and the samplers
  :func:`sample_commands`, :func:`sample_pushes`, :func:`sample_domain`.

This package imports only ``errors``, ``inputs`` and ``yamlio`` from sawbench.
"""
from __future__ import annotations

from .documents import document_kind
from .history import ContactTracker
from .recipe import CATEGORIES, RECIPE_NAMES, Recipe, load_recipe, shipped_recipe
from .sampling import CommandSchedule, PushSchedule, sample_commands, sample_domain, sample_pushes
from .spec import (SHIPPED_SPECS, RewardResult, RewardSpec, clock_reward_spec, compute_reward, load_reward_spec,
                   paper_reward_spec, resolve_reward_spec, shipped_reward_spec)
from .state import RewardState, RewardTargets, targets_from_profile
from .terms import TERMS, is_standing

__all__ = [
    "CATEGORIES", "RECIPE_NAMES", "TERMS", "CommandSchedule", "ContactTracker", "PushSchedule", "Recipe",
    "RewardResult", "RewardSpec", "RewardState", "RewardTargets", "SHIPPED_SPECS", "clock_reward_spec",
    "compute_reward", "document_kind", "is_standing", "load_recipe", "load_reward_spec", "paper_reward_spec",
    "resolve_reward_spec", "sample_commands", "sample_domain", "sample_pushes", "shipped_recipe",
    "shipped_reward_spec", "targets_from_profile",
]
