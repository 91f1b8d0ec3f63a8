"""Running a campaign's schedule in simulation and writing the records (``sawbench simulate``).

How a run is organised:

- Every trial gets its own seed from (campaign seed, trial id) by hashing
  (:func:`trial_seed`), never from execution order, so one worker and many workers give
  the same records. The seed draws the trial's variation (friction, mass, delay,
  initial-state noise, push-onset jitter), stored in the record's ``sim`` section.
- Trials are grouped in *chains* that the stop rule links: the repeats of a push
  condition (``first_failure``), or all conditions of one direction and duration in
  ascending impulse (``escalation``). A chain runs one trial at a time, and after each
  result the campaign's stop rule (:func:`sawbench.campaign.stoprules.trials_to_skip`)
  decides what is skipped, exactly as on hardware. Different chains run in parallel.
- Only this process writes the store, one record per finished trial, so an interrupted
  run loses at most the trials in flight; a new run skips every recorded trial.
- The worker function :func:`execute_trial` is importable at module level (a Dask
  scheduler must import it too) and takes one picklable :class:`TrialTask`.
"""
from __future__ import annotations

import contextlib

import hashlib
import time
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np
from pydantic import BaseModel, ConfigDict

from .. import __version__
from ..errors import CampaignError, LookupFailed, SawbenchError, ValidationError
from ..trials.trial import Trial
from .procedures import PROCEDURES, TrialError

#: Used when neither the command line nor the campaign names a robot or a controller.
DEFAULT_ROBOT = "default-biped"
DEFAULT_CONTROLLER = "default"


def trial_seed(campaign_seed: int, trial_id: str) -> int:
    """The trial's seed: a stable 32-bit hash of the campaign seed and the trial id."""
    digest = hashlib.sha256(f"sawbench-sim:{int(campaign_seed)}:{trial_id}".encode()).digest()
    return int.from_bytes(digest[:4], "little")


def push_onset_jitter_s(seed: int, jitter_max_s: float) -> float:
    """Seeded push-onset delay, uniform in [0, jitter_max_s] (its own stream of ``seed``)."""
    if jitter_max_s <= 0:
        return 0.0
    return float(np.random.default_rng([seed, 1]).uniform(0.0, jitter_max_s))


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


# ---------------------------------------------------------------------------------------
# Worker side
# ---------------------------------------------------------------------------------------

_CACHE: dict[tuple[str, str], Any] = {}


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


def _load(robot_spec: str, controller_spec: str) -> _Loaded:
    """Robot and controller of a (robot, controller) pair, built once per process.

    Building a robot compiles its MuJoCo model (about a second for Digit), so workers
    keep one and re-apply each trial's variation to it.
    """
    key = (robot_spec, controller_spec)
    if key in _CACHE:
        return _CACHE[key]
    from .registry import resolve_controller
    from .robot import SimRobot

    robot = SimRobot.from_profile(robot_spec)
    controller = resolve_controller(controller_spec, robot)
    # Energy is integrated from the per-step samples the procedures take, not from the
    # robot's own accumulators; without them an undelayed torque drive steps in one call.
    robot.track_work = False
    profile = robot.profile
    info = {
        "robot": {"name": profile.name, "profile_sha256": _file_sha(profile.source),
                  "model_sha256": _file_sha(profile.mjcf_path())},
        "controller": {"spec": controller_spec,
                       "type": type(controller).__module__ + "." + type(controller).__qualname__,
                       "version": str(getattr(controller, "version", "") or ""),
                       "spec_sha256": _file_sha(controller_spec) if Path(str(controller_spec)).is_file() else None},
        "sawbench_version": __version__,
        "mujoco_version": _mujoco_version(),
    }
    loaded = _Loaded(robot, controller, info)
    _CACHE.clear()  # one pair per process is enough and bounds memory
    _CACHE[key] = loaded
    return loaded


def _mujoco_version() -> str:
    import mujoco
    return mujoco.__version__


def apply_variation(loaded: _Loaded, variation) -> None:
    """Give the cached robot ``variation``, as if it had been built with it."""
    loaded.robot.set_variation(variation)


def _protocol(task: TrialTask):
    from ..protocols import protocol_from_data
    return protocol_from_data(task.protocol, f"protocol {task.trial.protocol}")


def run_task(task: TrialTask, observer: Callable | None = None) -> dict:
    """Run one trial in this process; returns ``{trial_id, status, outcome, sim, notes}``.

    A fall outside a push or a simulator blow-up gives status ``aborted`` with the reason
    in ``notes``; other errors (bad profile, unknown controller) propagate.
    """
    from .variation import Variation

    protocol = _protocol(task)
    loaded = _load(task.robot, task.controller)
    variation = Variation.draw(protocol.sim, task.seed)
    apply_variation(loaded, variation)
    applied = variation.as_dict()
    if task.trial.test == "push":
        applied["push_onset_jitter_s"] = push_onset_jitter_s(task.seed, protocol.sim.push_onset_jitter_s)
    sim = {"seed": task.seed, "campaign_seed": task.campaign_seed, "variation": applied, **loaded.info,
           "robot_mass_kg": loaded.robot.mass_kg}
    procedure = PROCEDURES[task.trial.test]
    kwargs = {"work_definition": task.work_definition} if task.trial.test == "velocity" else {}
    try:
        outcome = procedure(loaded.robot, loaded.controller, protocol, task.trial, task.seed,
                            variation=applied, observer=observer, **kwargs)
    except TrialError as exc:
        sim["error"] = {"kind": exc.kind, "time_s": exc.time_s}
        return {"trial_id": task.trial_id, "status": "aborted", "outcome": {}, "sim": sim, "notes": str(exc)}
    sim["details"] = _plain(outcome.pop("details", {}))
    return {"trial_id": task.trial_id, "status": "done", "outcome": outcome, "sim": sim, "notes": ""}


def execute_trial(task: TrialTask) -> dict:
    """Worker entry point (module level, so process pools and Dask can import it)."""
    return run_task(task)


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


# ---------------------------------------------------------------------------------------
# Planning the run
# ---------------------------------------------------------------------------------------

def chain_key(trial: Trial) -> tuple:
    """Trials with the same key must run one after another (the stop rule links them)."""
    if trial.test == "push":
        if trial.stop_rule == "first_failure":
            return ("push", trial.controller, trial.condition_id)
        if trial.stop_rule == "escalation":
            return ("push", trial.controller, trial.direction, trial.duration_ms)
    return ("trial", trial.trial_id)


def build_chains(trials: list[Trial]) -> list[list[Trial]]:
    """Trials grouped into chains, each in schedule order (ascending impulse for pushes);
    chains are ordered by their first trial."""
    groups: dict[tuple, list[Trial]] = {}
    for t in sorted(trials, key=lambda t: t.order):
        groups.setdefault(chain_key(t), []).append(t)
    return sorted(groups.values(), key=lambda g: g[0].order)


def controller_specs(campaign, controller: "str | Mapping[str, str] | None") -> dict[str, str]:
    """Map each of the campaign's controller names to a controller spec.

    ``controller`` is a mapping name -> spec, a single spec (used for the only controller
    of the campaign, or for the campaign controller of that name), ``"NAME=SPEC"`` strings
    separated by commas, or None (each name is used as its own spec).
    """
    names = list(campaign.controllers)
    if controller is None:
        return {n: (DEFAULT_CONTROLLER if n == DEFAULT_CONTROLLER else n) for n in names}
    if isinstance(controller, str):
        if "=" in controller:
            pairs = [p.split("=", 1) for p in controller.split(",") if p.strip()]
            controller = {k.strip(): v.strip() for k, v in pairs}
        elif len(names) == 1:
            return {names[0]: controller}
        elif controller in names:
            return {controller: controller}
        else:
            raise CampaignError(f"campaign {campaign.path} has controllers {', '.join(names)}; "
                                f"say which one {controller!r} is, e.g. --controller {names[0]}={controller}")
    unknown = [k for k in controller if k not in names]
    if unknown:
        raise LookupFailed("campaign controller", unknown[0], names)
    return dict(controller)


def task_for(campaign, trial: Trial, robot_spec: str, controller_spec: str, campaign_seed: int) -> TrialTask:
    """The task that runs ``trial`` of ``campaign`` (its seed from the trial id)."""
    protocol = campaign.protocol_of(trial)
    return TrialTask(trial_id=trial.trial_id, trial=trial, protocol=protocol.model_dump(mode="json"),
                     robot=str(robot_spec), controller=str(controller_spec),
                     seed=trial_seed(campaign_seed, trial.trial_id), campaign_seed=int(campaign_seed),
                     work_definition=_work_definition(campaign) if trial.test == "velocity" else None)


def _work_definition(campaign) -> str | None:
    from ..protocols import EnergyProtocol
    for p in campaign.protocols.values():
        if isinstance(p, EnergyProtocol):
            return p.work_definition
    return None


def _robot_name(robot_spec: str) -> str:
    try:
        from .profile import resolve_profile
        return resolve_profile(robot_spec).name
    except SawbenchError:
        raise
    except Exception:
        return Path(robot_spec).stem


# ---------------------------------------------------------------------------------------
# The run
# ---------------------------------------------------------------------------------------

class SimulationSummary(BaseModel):
    """What a simulate run did."""

    model_config = ConfigDict(extra="forbid")

    campaign_dir: str
    robot: str
    controllers: dict[str, str]
    workers: int
    scheduler: str | None = None
    trials_planned: int
    trials_already_recorded: int
    trials_run: int
    done: int
    fell: int
    not_run: int
    aborted: int
    errors: list[str] = []
    wall_time_s: float
    simulated_time_s: float
    physics_steps: int


def simulate_campaign(campaign_dir: str | Path, robot: str | None = None,
                      controller: "str | Mapping[str, str] | None" = None, workers: int = 1,
                      scheduler: str | None = None, progress: bool = True, seed: int | None = None,
                      trial_ids: list[str] | None = None, operator: str | None = None,
                      executor: "tuple[Executor, int] | None" = None) -> SimulationSummary:
    """Run the campaign's schedule in simulation and append ``source: sim`` records.

    ``robot`` is a profile name or YAML path (default: the campaign's robot, else
    ``default-biped``); ``controller`` maps the campaign's controller names to specs (see
    :func:`controller_specs`). ``workers`` > 1 uses a local process pool, ``scheduler``
    (``tcp://HOST:PORT``) a Dask cluster. ``seed`` overrides the campaign seed for the
    per-trial seeds. ``trial_ids`` limits the run to those trials. Recorded trials are
    skipped, so an interrupted run resumes where it stopped. ``executor`` (an executor and
    how many tasks it runs at once) reuses a pool the caller owns, e.g. one kept warm
    across several campaigns, instead of ``workers``/``scheduler``.
    """
    from ..campaign import load_campaign
    from ..records import Entry, Store, write_entries
    from .executors import make_executor

    started = time.perf_counter()
    campaign = load_campaign(campaign_dir)
    robot_spec = str(robot or campaign.robot or DEFAULT_ROBOT)
    specs = controller_specs(campaign, controller)
    campaign_seed = campaign.seed if seed is None else int(seed)
    robot_name = _robot_name(robot_spec)

    rows = [t for t in campaign.schedule if t.controller in specs]
    if trial_ids is not None:
        wanted = set(trial_ids)
        for tid in wanted:
            campaign.trial(tid)  # unknown ids raise with suggestions
        rows = [t for t in rows if t.trial_id in wanted]

    summary = dict(campaign_dir=str(campaign.path), robot=robot_name, controllers=specs, workers=workers,
                   scheduler=scheduler, trials_planned=len(rows), trials_run=0, done=0, fell=0,
                   not_run=0, aborted=0, errors=[], simulated_time_s=0.0, physics_steps=0)

    with Store.open(campaign.path) as store:
        current = store.current()
        hardware = sorted({rec.controller for rec in current.values() if rec.source == "hardware"} & set(specs))
        if hardware:
            # simulated records would take the ids of trials still to be run on the robot
            raise CampaignError(
                f"campaign {campaign.path} holds hardware records of controller(s) {', '.join(hardware)}; "
                "simulate into a campaign of its own (sawbench simulate PROTOCOL... --out DIR) and report "
                "both folders together")
        recorded = set(current)
        summary["trials_already_recorded"] = sum(1 for t in rows if t.trial_id in recorded)
        chains = [[t for t in chain if t.trial_id not in recorded] for chain in build_chains(rows)]
        chains = [c for c in chains if c]
        todo = sum(len(c) for c in chains)

        def make_task(trial: Trial) -> TrialTask:
            return task_for(campaign, trial, robot_spec, specs[trial.controller], campaign_seed)

        def write(entries: list[Entry], bar) -> None:
            # the one write path: screened like every other source, the stop rule applied in the same
            # transaction; trials still running keep their own result
            # a simulated value that looks like a unit slip is kept, flagged in the notes: it was measured
            try:
                result = write_entries(campaign, entries, source="sim", operator=operator, robot=robot_name,
                                       allow_suspicious=True, running=in_flight_ids, store=store)
            except ValidationError as exc:  # an impossible simulated value: keep the trial, marked invalid
                (e,) = entries
                summary["errors"].append(f"{e.trial_id}: {exc}")
                bad = Entry(e.trial_id, measured={"status": "invalid", "notes": f"refused by screening: {exc}"},
                            sim=e.sim)
                result = write_entries(campaign, [bad], source="sim", operator=operator, robot=robot_name,
                                       running=in_flight_ids, store=store)
            for rec in result.stored:
                recorded.add(rec.trial_id)
            for rec in result.not_run:
                if rec.trial_id in pending_ids:
                    pending_ids.discard(rec.trial_id)
                    summary["not_run"] += 1
                    bar.advance()

        pending_ids = {t.trial_id for c in chains for t in c}
        in_flight_ids: set[str] = set()
        pool = contextlib.nullcontext(executor) if executor is not None else make_executor(workers, scheduler)
        with pool as (executor, slots), _progress(progress, todo) as bar:
            summary["workers"] = slots
            write([], bar)  # a resumed run may have falls whose consequences are unrecorded
            queues = [list(c) for c in chains]
            running: dict[Future, tuple[int, Trial]] = {}

            def next_row(q: list[Trial]) -> Trial | None:
                while q and q[0].trial_id not in pending_ids:
                    q.pop(0)
                return q.pop(0) if q else None

            busy: set[int] = set()
            try:
                while True:
                    for i, q in enumerate(queues):
                        if len(running) >= slots:
                            break
                        if i in busy:
                            continue
                        row = next_row(q)
                        if row is None:
                            continue
                        fut = executor.submit(execute_trial, make_task(row))
                        running[fut] = (i, row)
                        busy.add(i)
                        in_flight_ids.add(row.trial_id)
                    if not running:
                        break
                    finished, _ = wait(list(running), return_when=FIRST_COMPLETED)
                    for fut in finished:
                        i, row = running.pop(fut)
                        busy.discard(i)
                        in_flight_ids.discard(row.trial_id)
                        pending_ids.discard(row.trial_id)
                        entry = _collect(fut, row, summary)
                        bar.advance()
                        write([entry], bar)
            except BaseException:
                for fut in running:
                    fut.cancel()
                raise
    summary["wall_time_s"] = time.perf_counter() - started
    return SimulationSummary(**summary)


def _collect(fut: Future, trial: Trial, summary: dict) -> "Entry":
    """Turn one finished future into the entry to record (and count it in the summary)."""
    from ..records import Entry
    tid = trial.trial_id
    summary["trials_run"] += 1
    try:
        result = fut.result()
    except SawbenchError as exc:
        summary["errors"].append(f"{tid}: {exc}")
        raise
    outcome = dict(result["outcome"])
    if result["status"] != "done":
        outcome = {"status": result["status"], "notes": result["notes"]}
        summary["aborted"] += 1
        summary["errors"].append(f"{tid}: {result['notes']}")
    else:
        summary["done"] += 1
        summary["fell"] += int(bool(outcome.get("fell")))
    details = result["sim"].get("details", {})
    summary["simulated_time_s"] += float(details.get("sim_time_s", 0.0))
    summary["physics_steps"] += int(details.get("physics_steps", 0))
    return Entry(tid, measured=outcome, sim=result["sim"])


class _NoBar:
    def advance(self) -> None:
        pass


class _RichBar:
    def __init__(self, progress, task):
        self._p, self._t = progress, task

    def advance(self) -> None:
        self._p.advance(self._t)


class _progress:
    """Context manager yielding an object with ``advance()``: a rich bar or nothing."""

    def __init__(self, enabled: bool, total: int):
        self.enabled, self.total = enabled, total
        self._p = None

    def __enter__(self):
        if not self.enabled:
            return _NoBar()
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )
        self._p = Progress(TextColumn("simulating"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                           TimeRemainingColumn(), console=Console(stderr=True))
        self._p.__enter__()
        return _RichBar(self._p, self._p.add_task("trials", total=self.total))

    def __exit__(self, *exc):
        if self._p is not None:
            self._p.__exit__(*exc)
        return False


# ---------------------------------------------------------------------------------------
# Planning from protocols (the command's first argument may be protocol files)
# ---------------------------------------------------------------------------------------

def controller_label(spec: str) -> str:
    """A campaign controller name for a spec: ``pkg.mod:make`` -> ``make``, ``a/b-c.yaml`` -> ``b_c``."""
    import re
    text = str(spec)
    base = text.rsplit(":", 1)[-1] if ":" in text and not Path(text).exists() else Path(text).stem
    label = re.sub(r"[^A-Za-z0-9_.]", "_", base).strip("_.") or "controller"
    return label if label[0].isalnum() else "c" + label


def campaign_for(targets: list[str | Path], out_dir: str | Path | None, robot: str | None,
                 controller: str | None, seed: int = 0) -> Path:
    """The campaign folder to simulate: ``targets`` is one campaign folder, or protocol files.

    For protocols, the campaign is planned into ``out_dir`` with one controller named
    after the spec; if ``out_dir`` already holds a campaign of the same protocols it is
    reused (resume), otherwise planning refuses to overwrite it.
    """
    from ..campaign import load_campaign, plan_campaign
    from ..protocols import load_protocol, protocol_hash

    paths = [Path(t) for t in targets]
    if len(paths) == 1 and paths[0].is_dir():
        if out_dir is not None and Path(out_dir).resolve() != paths[0].resolve():
            raise CampaignError(f"--out is for planning from protocols; {paths[0]} is already a campaign folder")
        return paths[0]
    for p in paths:
        if p.is_dir():
            raise CampaignError(f"{p} is a folder: give one campaign folder, or protocol files")
    if out_dir is None:
        raise CampaignError("planning from protocols needs --out DIR for the campaign folder")
    out = Path(out_dir)
    if controller and "=" in controller:  # NAME=SPEC[,NAME=SPEC]: the campaign's names are given
        labels = [p.split("=", 1)[0].strip() for p in controller.split(",") if p.strip()]
    else:
        labels = [controller_label(controller or DEFAULT_CONTROLLER)]
    if (out / "campaign.yaml").exists():
        existing = load_campaign(out)
        wanted = sorted(protocol_hash(load_protocol(p)) for p in paths)
        if sorted(existing.protocol_hashes.values()) == wanted and set(labels) <= set(existing.controllers):
            return out
        raise CampaignError(f"{out} holds a different campaign (other protocols or controllers); "
                            "choose another --out or give the campaign folder itself")
    plan_campaign(paths, labels, out, seed=seed, robot=robot or DEFAULT_ROBOT)
    return out
