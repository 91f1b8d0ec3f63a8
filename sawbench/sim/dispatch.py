"""The worker entry point: one trial task in, its result out (:func:`execute_trial`).

Process pools and Dask import it at module level. A task whose policy is batched (``policy_rows``
> 1) runs in a one-slot lock-step engine of this process (:mod:`sawbench.sim.lockstep`), so its
record is the one a lock-step batch would give it; any other task runs in
:func:`sawbench.sim.worker.run_task`.
"""
from __future__ import annotations

from typing import Any

from .lockstep import LockstepEngine
from .worker import TrialTask, run_task

#: Lock-step engines of this process for tasks with policy_rows > 1, by rows.
_ENGINES: dict[int, Any] = {}


def execute_trial(task: TrialTask) -> dict:
    """Worker entry point (module level, so process pools and Dask can import it).

    A task with ``policy_rows`` > 1 runs in a one-slot lock-step engine of this process, so
    that its record is the one a lock-step batch would give it; a trial error other than a
    fall or a blow-up is raised, as :func:`run_task` raises it.
    """
    if task.policy_rows <= 1:
        return run_task(task)
    engine = _ENGINES.get(task.policy_rows)
    if engine is None:
        engine = _ENGINES[task.policy_rows] = LockstepEngine(1, task.policy_rows)
    (result,) = engine.run([task])
    if "error" in result:
        raise result["error"]
    return result
