"""A synthetic robot with a known logistic push boundary, and a search protocol for it.

The outcome of a push is drawn from the trial's own seed, so a campaign of it is
deterministic; :func:`synthetic_trial` stands in for the simulator's worker entry point.
"""
from __future__ import annotations

import math
import random

SEARCH = """\
test: push
name: search
directions: ["+x", "-y"]
forces: [{force_n: 79}, {force_n: 214}]
durations_ms: [200, 300]
stop_rule: first_failure
max_impulse_ns: 130
search:
  budget: 7
  min_trials: 3
  stop_width_ns: %s
"""
#: The synthetic robot: P(stand | F) = 1 / (1 + exp((F - F50) / SPREAD)), F50 per duration (N).
TRUE_F50 = {200.0: 160.0, 300.0: 110.0}
SPREAD = 5.0


def write_protocol(tmp_path, width=12.0, name="search.yaml"):
    path = tmp_path / name
    path.write_text(SEARCH % width)
    return path


def stands(force_n: float, duration_ms: float, seed: int) -> bool:
    """The synthetic robot's outcome: stood (True) or fell, from the trial's seed."""
    p = 1.0 / (1.0 + math.exp((force_n - TRUE_F50[duration_ms]) / SPREAD))
    return random.Random(seed).random() < p


def synthetic_trial(task):
    """Stands in for :func:`sawbench.sim.dispatch.execute_trial` (in process, workers=1)."""
    t = task.trial
    assert t.force_n is not None, "a search slot must reach the worker with its force"
    return {"status": "done", "notes": "", "trace": None,
            "outcome": {"fell": not stands(t.force_n, t.duration_ms, task.seed), "measured_force_n": t.force_n,
                        "measured_duration_ms": t.duration_ms},
            "sim": {"details": {"sim_time_s": 1.0, "physics_steps": 500}}}
