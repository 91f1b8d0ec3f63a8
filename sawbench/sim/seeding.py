"""Per-trial seeds: a trial's randomness comes from (campaign seed, trial id), never from run order.

Every trial gets its own seed by hashing (:func:`trial_seed`), so one worker and many
workers, or any order of the trials, give the same records. The seed draws the trial's
variation (:class:`~sawbench.sim.variation.Variation`) and, for pushes, the onset
jitter (:func:`push_onset_jitter_s`) from its own stream.
"""
from __future__ import annotations

import hashlib

import numpy as np


def trial_seed(campaign_seed: int, trial_id: str) -> int:
    """The trial's seed: a stable 32-bit hash of the campaign seed and the trial id."""
    digest = hashlib.sha256(f"sawbench-sim:{int(campaign_seed)}:{trial_id}".encode()).digest()
    return int.from_bytes(digest[:4], "little")


def push_onset_jitter_s(seed: int, jitter_max_s: float) -> float:
    """Seeded push-onset delay, uniform in [0, jitter_max_s] (its own stream of ``seed``)."""
    if jitter_max_s <= 0:
        return 0.0
    return float(np.random.default_rng([seed, 1]).uniform(0.0, jitter_max_s))
