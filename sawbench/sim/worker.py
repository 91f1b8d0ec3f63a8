"""The worker side of a simulate run: one trial, in whatever process runs it.

- :class:`TrialTask` is everything a worker needs (plain, picklable data); the worker
  entry point that takes one is :func:`sawbench.sim.dispatch.execute_trial`.
- :func:`_load` builds the robot and controller of a (robot, controller) pair once per
  process and checks that the controller starts every episode afresh
  (:func:`sawbench.sim.checker.check_loaded_controller`); every trial then re-applies
  its own variation to the cached robot.
- :func:`run_task` runs the trial's procedure (:data:`sawbench.sim.procedures.STEPS`)
  and returns its outcome, its provenance (``sim``) and its trace as Parquet bytes,
  compressed here; :func:`start_trial` and :func:`finish_trial` are its two ends, which
  the lock-step engine (:mod:`sawbench.sim.lockstep`) uses for many trials at once.
  Workers never write into the campaign folder: the process that runs the campaign
  writes traces and records (:mod:`sawbench.sim.runner`).
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .. import __version__
from ..trials.trial import TestName, Trial
from .episode import TrialError
from .seeding import push_onset_jitter_s


@dataclass(frozen=True)
class TrialTask:
    """Everything a worker needs to run one trial (plain data, picklable)."""

    trial_id: str
    trial: Trial
    protocol: dict              # the resolved protocol (``model_dump(mode="json")``)
    robot: str                  # profile name or YAML path
    controller: str             # controller spec
    seed: int
    campaign_seed: int
    work_definition: str | None = None
    traces: bool = True         # return the trial's trace (Parquet bytes) with the result
    policy_rows: int = 1        # rows of the policy calls (> 1: a lock-step engine's records, sawbench.sim.lockstep)


_CACHE: dict[tuple[str, str], Any] = {}
#: Pairs kept per process. A campaign of several controllers interleaves their trials, so
#: a worker alternates between pairs; keeping one would rebuild the robot (compile the
#: MuJoCo model, about a second for Digit) at every switch.
CACHED_PAIRS = 4


@dataclass
class _Loaded:
    robot: Any
    controller: Any
    info: dict = field(default_factory=dict)


def _file_sha(path) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    except (OSError, TypeError):
        return None


def _files_sha(paths) -> str | None:
    """Hash of a profile's file, or, for a variant that extends others, of all of them in order."""
    paths = [p for p in paths if p is not None]
    if len(paths) <= 1:
        return _file_sha(paths[0]) if paths else None
    try:
        h = hashlib.sha256()
        for p in paths:
            h.update(hashlib.sha256(Path(p).read_bytes()).digest())
        return h.hexdigest()[:16]
    except OSError:
        return None


def _model_sha(mjcf) -> str:
    """Hash of the model's MJCF, its includes and its assets (:mod:`sawbench.sim.provenance`)."""
    from .provenance import RECORD_DIGITS, model_sha256
    return model_sha256(mjcf)[:RECORD_DIGITS]


def _load(robot_spec: str, controller_spec: str) -> _Loaded:
    """Robot and controller of a (robot, controller) pair, built once per process.

    Building a robot compiles its MuJoCo model (about a second for Digit), so workers
    keep the last :data:`CACHED_PAIRS` pairs, each with a robot of its own (a controller
    may set its robot's PD gains), and re-apply each trial's variation to it.
    """
    key = (robot_spec, controller_spec)
    if key in _CACHE:
        _CACHE[key] = _CACHE.pop(key)   # the most recently used pair last
        return _CACHE[key]
    from .registry import resolve_controller
    from .robot import SimRobot

    robot = SimRobot.from_profile(robot_spec)
    controller = resolve_controller(controller_spec, robot)
    # trials must not depend on their order or the number of workers: refuse a controller
    # whose episodes do not start afresh (a recurrent policy that keeps its memory)
    from .checker import check_loaded_controller
    check_loaded_controller(controller, robot, controller_spec)
    profile = robot.profile
    info = {
        "robot": {"name": profile.name, "profile_sha256": _files_sha(profile.sources),
                  "model_sha256": _model_sha(profile.mjcf_path())},
        "controller": {"spec": controller_spec,
                       "type": type(controller).__module__ + "." + type(controller).__qualname__,
                       "version": str(getattr(controller, "version", "") or ""),
                       "spec_sha256": _file_sha(controller_spec) if Path(str(controller_spec)).is_file() else None,
                       # the exported network a policy spec runs (its weights)
                       "policy_sha256": _file_sha(getattr(getattr(controller, "runner", None), "path", None))},
        "sawbench_version": __version__,
        "mujoco_version": _mujoco_version(),
    }
    loaded = _Loaded(robot, controller, info)
    while len(_CACHE) >= CACHED_PAIRS:   # bounds memory: the least recently used pair goes
        del _CACHE[next(iter(_CACHE))]
    _CACHE[key] = loaded
    return loaded


def cached_pairs() -> list[tuple[str, str]]:
    """The (robot, controller) pairs this process holds, least recently used first."""
    return list(_CACHE)


def _mujoco_version() -> str:
    import mujoco
    return mujoco.__version__


def apply_variation(loaded: _Loaded, variation) -> None:  # noqa: D401 (kept for callers)
    """Give the cached robot ``variation``, as if it had been built with it."""
    loaded.robot.set_variation(variation)


def _protocol(task: TrialTask):
    from ..protocols import protocol_from_data
    return protocol_from_data(task.protocol, f"protocol {task.trial.protocol}")


@dataclass
class TrialRun:
    """One trial under way: its task, provenance (``sim``), trace and the procedure's steps."""

    task: TrialTask
    sim: dict
    trace: Any
    steps: Any   # the procedure as a generator of an episode's steps (sawbench.sim.episode)


def start_trial(task: TrialTask, loaded: _Loaded, robot=None, controller=None, observer: Callable | None = None,
                apply_variation: Callable | None = None, policy_rows: int | None = None) -> TrialRun:
    """Set ``robot`` up for ``task`` (its variation) and the procedure's steps, not yet started.

    ``robot`` and ``controller`` default to the pair's own; the lock-step engine passes a
    slot's, how to give the slot its variation (``apply_variation(variation)``, default
    ``robot.set_variation``) and the rows of its batched policy calls (stored in the
    record as ``sim.policy_rows``; None: the controller is called per trial).
    """
    from .procedures import STEPS
    from .trace import TraceRecorder
    from .variation import Variation

    protocol = _protocol(task)
    robot = loaded.robot if robot is None else robot
    controller = loaded.controller if controller is None else controller
    variation = Variation.draw(protocol.sim, task.seed)
    (robot.set_variation if apply_variation is None else apply_variation)(variation)
    applied = variation.as_dict()
    if task.trial.test == TestName.PUSH:
        applied["push_onset_jitter_s"] = push_onset_jitter_s(task.seed, protocol.sim.push_onset_jitter_s)
    sim = {"seed": task.seed, "campaign_seed": task.campaign_seed, "variation": applied, **loaded.info,
           "robot_mass_kg": robot.mass_kg}
    if policy_rows is not None:
        sim["policy_rows"] = int(policy_rows)
    kwargs = {"work_definition": task.work_definition} if task.trial.test == TestName.VELOCITY else {}
    trace = TraceRecorder(robot)
    trace.meta.update(trial_id=task.trial_id, test=task.trial.test, controller=task.trial.controller,
                      robot=loaded.info["robot"]["name"], seed=task.seed)
    steps = STEPS[task.trial.test](robot, controller, protocol, task.trial, task.seed, variation=applied,
                                   observer=observer, trace=trace, **kwargs)
    return TrialRun(task, sim, trace, steps)


def finish_trial(run: TrialRun, outcome: dict | None = None, error: TrialError | None = None) -> dict:
    """The worker's result of a trial that ended with ``outcome`` or with ``error`` (see :func:`run_task`)."""
    task, sim, trace = run.task, run.sim, run.trace
    if error is not None:
        sim["error"] = {"kind": error.kind, "time_s": error.time_s}
        trace.meta.update(status="aborted", notes=str(error), error_kind=error.kind,
                          fall_time_s=error.time_s if error.kind == "fell" else None)
        return {"trial_id": task.trial_id, "status": "aborted", "outcome": {}, "sim": sim, "notes": str(error),
                **_trace_result(trace, task)}
    sim["details"] = _plain(outcome.pop("details", {}))
    trace.meta.update(status="done", fell=bool(outcome.get("fell", False)),
                      fall_reason=sim["details"].get("fall_reason"), fall_time_s=sim["details"].get("fall_time_s"))
    return {"trial_id": task.trial_id, "status": "done", "outcome": outcome, "sim": sim, "notes": "",
            **_trace_result(trace, task)}


def run_task(task: TrialTask, observer: Callable | None = None) -> dict:
    """Run one trial in this process; returns ``{trial_id, status, outcome, sim, notes, trace}``.

    A fall outside a push or a simulator blow-up gives status ``aborted`` with the reason
    in ``notes``; other errors (bad profile, unknown controller) propagate. ``trace`` is
    the trial's trace as Parquet bytes (None when ``task.traces`` is off), with
    ``trace_rows`` its number of rows. The controller is called once per tick for this
    trial alone (the one-trial engine, ``--batch 1``).
    """
    from .episode import drive

    run = start_trial(task, _load(task.robot, task.controller), observer=observer)
    try:
        outcome = drive(run.steps)
    except TrialError as exc:
        return finish_trial(run, error=exc)
    return finish_trial(run, outcome)


def _trace_result(trace, task: TrialTask) -> dict:
    """The trace part of a worker's result: Parquet bytes (compressed here, in the worker)."""
    if not task.traces:
        return {"trace": None, "trace_rows": 0}
    return {"trace": trace.to_parquet_bytes(), "trace_rows": trace.n}


def _plain(value):
    """JSON-friendly copy (numpy scalars and arrays to Python numbers and lists)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value
