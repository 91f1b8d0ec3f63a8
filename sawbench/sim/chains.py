"""Chains: the trials the stop rule links, which therefore run one after another.

The repeats of a push condition (``first_failure``) form one chain, and so do all
conditions of one direction and duration in ascending impulse (``escalation``), and so do
the slots of one adaptive push search (controller x direction x duration, ``search``: each
next force depends on the outcomes so far, :mod:`sawbench.sim.search_chain`); every other
trial is a chain of its own. A chain runs one trial at a time, and after each result
the campaign's stop rule decides what is skipped, exactly as on hardware; different
chains run in parallel (:func:`sawbench.sim.runner.simulate_campaign`).
"""
from __future__ import annotations

from ..trials.trial import TestName, Trial


def chain_key(trial: Trial) -> tuple:
    """Trials with the same key must run one after another (the stop rule links them)."""
    if trial.test == TestName.PUSH:
        if trial.stop_rule == "first_failure":
            return (TestName.PUSH.value, trial.controller, trial.condition_id)
        if trial.stop_rule == "escalation":
            return (TestName.PUSH.value, trial.controller, trial.direction, trial.duration_ms)
        if trial.is_search_slot:
            return ("search", trial.protocol, trial.controller, trial.direction, trial.duration_ms)
    return ("trial", trial.trial_id)


def build_chains(trials: list[Trial]) -> list[list[Trial]]:
    """Trials grouped into chains, each in schedule order (ascending impulse for pushes);
    chains are ordered by their first trial."""
    groups: dict[tuple, list[Trial]] = {}
    for t in sorted(trials, key=lambda t: t.order):
        groups.setdefault(chain_key(t), []).append(t)
    return sorted(groups.values(), key=lambda g: g[0].order)
