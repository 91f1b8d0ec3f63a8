"""The stop rules: which planned trials are not run because of earlier failures.

- ``first_failure`` (the paper: "For each impulse, we attempt 5 trials ... and stop
  testing at the first failure"): once a trial of a condition fell, the remaining
  repeats of that condition are not run.
- ``escalation``: as ``first_failure``, and every stronger impulse in the same
  direction and duration (same controller) is not run either.
- ``none``: every planned trial is run.
- ``search`` (the slots of an adaptive push search, simulation only): a fall does not end
  the search; the search's own design decides when it stops, and the simulation records
  the slots it leaves as ``not_run`` (:mod:`sawbench.sim.search_chain`). Nothing here skips them.
"""
from __future__ import annotations

from typing import Iterable, Mapping

from ..trials.trial import TestName, Trial


def trials_to_skip(schedule: Iterable[Trial], fell_by_trial: Mapping[str, bool],
                   recorded: set[str] | frozenset[str] = frozenset()) -> dict[str, str]:
    """Trials that the stop rule removes, mapped to the reason (naming the failed trial).

    ``schedule``: the campaign's trials. ``fell_by_trial``: outcome of the
    trials done so far (True = fell). ``recorded``: trials that already have a record
    (never skipped: what was recorded stays).
    """
    rows = [r for r in schedule if r.test == TestName.PUSH]
    # Only trials after the failure in run order are skipped: an earlier repeat still
    # pending (entered out of order) was meant to be run before the failure happened.
    failed = {}  # (controller, condition) -> first failed trial id (schedule order)
    for r in sorted(rows, key=lambda r: r.order):
        if not r.is_search_slot and fell_by_trial.get(r.trial_id) is True:
            failed.setdefault((r.controller, r.condition_id), r)
    skip: dict[str, str] = {}
    for r in rows:
        tid = r.trial_id
        if tid in recorded or tid in fell_by_trial:
            continue
        rule = r.stop_rule
        if rule in ("none", "search"):
            continue
        hit = failed.get((r.controller, r.condition_id))
        if hit is not None and r.order > hit.order:
            skip[tid] = f"stop rule {rule}: {hit.trial_id} fell"
            continue
        if rule == "escalation":
            for f in failed.values():
                if (f.controller == r.controller and f.direction == r.direction
                        and f.duration_ms == r.duration_ms and r.impulse_ns > f.impulse_ns
                        and r.order > f.order):
                    skip[tid] = f"stop rule escalation: weaker impulse {f.trial_id} fell"
                    break
    return skip
