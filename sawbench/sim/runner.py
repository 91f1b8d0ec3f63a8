"""Running a campaign's schedule in simulation and writing the records (``sawbench simulate``).

How a run is organised (each job in a module of its own):

- seeds (:mod:`sawbench.sim.seeding`): every trial's seed comes from (campaign seed,
  trial id), never from execution order, so one worker and many workers give the same
  records; the seed draws the trial's variation, stored in the record's ``sim`` section;
- chains (:mod:`sawbench.sim.chains`): trials the stop rule links run one after
  another, different chains in parallel; the slots of an adaptive push search are a chain
  whose next force its design chooses at submission (:mod:`sawbench.sim.search_chain`);
- targets (:mod:`sawbench.sim.targets`): the campaign folder, the robot and the
  controller spec of each campaign controller;
- the worker (:mod:`sawbench.sim.worker`): one trial in whatever process runs it,
  returning its outcome, provenance and trace;
- this module: the run loop. Only this process writes the campaign. Every finished
  trial's trace goes to ``traces/<trial_id>.parquet`` (atomically, before the record,
  which refers to it in ``sim.trace``), and its entry goes through the records API
  (:func:`sawbench.records.write_entries`), the door every hardware entry takes: the same
  screening, and the same stop-rule code (:func:`sawbench.campaign.stoprules.trials_to_skip`)
  storing the ``not_run`` records in the same transaction. An interrupted run loses at
  most the trials in flight; a new run skips every recorded trial.
- services (:mod:`sawbench.sim.services`): where trials run; with a batch over one
  (``batch``, default the robot profile's), workers advance that many trials together in
  lock step (:mod:`sawbench.sim.lockstep`), one policy call per control tick;
- progress is a callback (``progress(finished, total)``); the command line draws it
  as a bar (:mod:`sawbench.cli.simulate`).
"""
from __future__ import annotations

import dataclasses
import time
from concurrent.futures import Executor
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping

from pydantic import BaseModel, ConfigDict

from ..errors import CampaignError, SawbenchError, SimulationError, ValidationError
from ..trials.trial import Trial
from .chains import build_chains, chain_key
from .search_chain import SearchChain, is_search_chain
from .seeding import push_onset_jitter_s, trial_seed  # noqa: F401 (importable from here as before)
from .targets import (  # noqa: F401 (importable from here as before)
    DEFAULT_CONTROLLER,
    DEFAULT_ROBOT,
    campaign_for,
    controller_label,
    controller_specs,
    profile_batch,
    robot_name,
    task_for,
)
from .worker import (  # noqa: F401 (importable from here as before)
    _CACHE,
    TrialTask,
    _load,
    apply_variation,
    run_task,
)
from .dispatch import execute_trial

if TYPE_CHECKING:
    from ..records import Entry, WriteResult

#: ``progress(finished, total)``: called once before the first trial (0, total) and after
#: every trial that finished or that the stop rule skipped.
ProgressCallback = Callable[[int, int], None]


class SimulationSummary(BaseModel):
    """What a simulate run did."""

    model_config = ConfigDict(extra="forbid")

    campaign_dir: str
    robot: str
    controllers: dict[str, str]
    workers: int
    #: trials each worker advanced together (1: one at a time), and the rows of the policy calls
    batch: int = 1
    policy_rows: int = 1
    scheduler: str | None = None
    trials_planned: int
    trials_already_recorded: int
    trials_run: int
    done: int
    fell: int
    not_run: int
    #: of ``not_run``: slots of adaptive searches that stopped before their budget (converged or aborted)
    search_not_run: int = 0
    aborted: int
    errors: list[str] = []
    wall_time_s: float
    simulated_time_s: float
    physics_steps: int


def simulate_campaign(campaign_dir: str | Path, robot: str | None = None,
                      controller: "str | Mapping[str, str] | None" = None, workers: int = 1,
                      scheduler: str | None = None, progress: "ProgressCallback | bool | None" = None,
                      seed: int | None = None,
                      trial_ids: list[str] | None = None, operator: str | None = None,
                      executor: "tuple[Executor, int] | Any | None" = None, traces: bool = True,
                      batch: int | None = None, policy_rows: int | None = None) -> SimulationSummary:
    """Run the campaign's schedule in simulation and append ``source: sim`` records.

    ``robot`` is a profile name or YAML path (default: the campaign's robot, else
    ``default-biped``); ``controller`` maps the campaign's controller names to specs (see
    :func:`controller_specs`). ``workers`` > 1 uses local worker processes, ``scheduler``
    (``tcp://HOST:PORT``) a Dask cluster. ``seed`` overrides the campaign seed for the
    per-trial seeds. ``trial_ids`` limits the run to those trials. Recorded trials are
    skipped, so an interrupted run resumes where it stopped. ``executor`` reuses a pool
    the caller owns, e.g. one kept warm across several campaigns, instead of
    ``workers``/``scheduler``: an executor and how many tasks it runs at once, or a
    :class:`~sawbench.sim.services.LockstepPool`. ``traces`` (default on) writes every
    run trial's trace to ``traces/<trial_id>.parquet`` (see :mod:`sawbench.sim.trace`).
    ``progress`` is a :data:`ProgressCallback` (a bool is accepted and means no callback:
    drawing a bar is the caller's business).

    ``batch`` is how many trials a worker advances together in lock step (default: the
    robot profile's ``batch``; 1 runs one trial at a time, the one-trial engine).
    ``policy_rows`` (default :data:`sawbench.sim.batching.POLICY_ROWS` with a batch over
    one, else 1) is the rows of every batched policy call: a trial's record depends on it
    (it is stored as ``sim.policy_rows``) but not on ``batch`` or on the other trials.
    """
    return _CampaignRun(campaign_dir, robot, controller, seed, trial_ids, operator, traces, batch,
                        policy_rows).run(workers, scheduler, executor, progress)


class _CampaignRun:
    """The state of one :func:`simulate_campaign` call and its run loop."""

    def __init__(self, campaign_dir, robot, controller, seed, trial_ids, operator, traces, batch, policy_rows):
        from ..campaign import load_campaign
        from .batching import POLICY_ROWS

        self.started = time.perf_counter()
        self.campaign = campaign = load_campaign(campaign_dir)
        self.robot_spec = str(robot or campaign.robot or DEFAULT_ROBOT)
        self.specs = controller_specs(campaign, controller)
        self.campaign_seed = campaign.seed if seed is None else int(seed)
        self.records_robot = robot_name(self.robot_spec)
        self.operator, self.traces = operator, traces
        self.batch = int(batch) if batch is not None else profile_batch(self.robot_spec)
        if self.batch < 1:
            raise SimulationError(f"batch must be at least 1, got {self.batch}")
        self.policy_rows = int(policy_rows) if policy_rows is not None else (POLICY_ROWS if self.batch > 1 else 1)
        rows = [t for t in campaign.schedule if t.controller in self.specs]
        if trial_ids is not None:
            wanted = set(trial_ids)
            for tid in wanted:
                campaign.trial(tid)  # unknown ids raise with suggestions
            rows = [t for t in rows if t.trial_id in wanted]
        self.rows = rows
        self.summary: dict = dict(
            campaign_dir=str(campaign.path), robot=self.records_robot, controllers=self.specs, workers=1,
            batch=self.batch, policy_rows=1, scheduler=None, trials_planned=len(rows), trials_run=0, done=0,
            fell=0, not_run=0, search_not_run=0, aborted=0, errors=[], simulated_time_s=0.0, physics_steps=0)
        self.in_flight: set[str] = set()
        self.pending: set[str] = set()
        self.bar: "_Counter | None" = None

    # -- the run --------------------------------------------------------------------------

    def run(self, workers: int, scheduler: str | None, executor, progress) -> SimulationSummary:
        from ..records import Store

        self.summary["scheduler"] = scheduler
        with Store.open(self.campaign.path) as store:
            self.store = store
            current = store.current()
            self._refuse_hardware(current)
            queues = self._queues(current)
            todo = len(self.pending)
            warm = [(self.robot_spec, s) for s in dict.fromkeys(self.specs[t.controller] for t in self.rows
                                                                if t.trial_id in self.pending)]
            self.bar = _Counter(progress if callable(progress) else None, todo)
            with self._service(workers, scheduler, executor, warm) as service:
                self.bar.start()
                self._write([])  # a resumed run may have falls whose consequences are unrecorded
                for q in queues:
                    if isinstance(q, SearchChain):
                        self._close_search(q)  # a resumed search may have stopped already
                try:
                    self._loop(service, queues)
                except BaseException:
                    service.cancel()
                    raise
        self.summary["wall_time_s"] = time.perf_counter() - self.started
        return SimulationSummary(**self.summary)

    def _refuse_hardware(self, current: dict) -> None:
        hardware = sorted({rec.controller for rec in current.values() if rec.source == "hardware"} & set(self.specs))
        if hardware:
            # simulated records would take the ids of trials still to be run on the robot
            raise CampaignError(
                f"campaign {self.campaign.path} holds hardware records of controller(s) {', '.join(hardware)}; "
                "simulate into a campaign of its own (sawbench simulate PROTOCOL... --out DIR) and report "
                "both folders together")

    def _queues(self, current: dict) -> list:
        """One queue per chain of trials still to run (a search's design replayed from its records)."""
        campaign = self.campaign
        self.recorded = set(current)
        self.summary["trials_already_recorded"] = sum(1 for t in self.rows if t.trial_id in self.recorded)
        # every slot of each search (recorded ones included): a resumed search replays them
        search_slots = {chain_key(c[0]): c for c in build_chains(
            [t for t in campaign.schedule if t.controller in self.specs and t.is_search_slot])}
        chains = [[t for t in chain if t.trial_id not in self.recorded] for chain in build_chains(self.rows)]
        chains = [c for c in chains if c]
        self.pending = {t.trial_id for c in chains for t in c}
        return [SearchChain(campaign.protocol_of(c[0]), search_slots[chain_key(c[0])], current)
                if is_search_chain(c) else list(c) for c in chains]

    def _service(self, workers: int, scheduler: str | None, executor, warm):
        """The service the trials go to (:func:`sawbench.sim.services.open_service`)."""
        from .services import open_service

        self.summary["policy_rows"] = self.policy_rows
        return open_service(workers, scheduler, executor, self.batch, self.policy_rows, warm, execute_trial,
                            self.summary)

    def _loop(self, service, queues: list) -> None:
        busy: set[int] = set()
        chain_of: dict[str, int] = {}
        while True:
            for i, q in enumerate(queues):
                if len(self.in_flight) >= service.capacity:
                    break
                if i in busy:
                    continue
                row = self._next_row(q)
                if row is None:
                    continue
                service.submit(self._task(row))
                busy.add(i)
                chain_of[row.trial_id] = i
                self.in_flight.add(row.trial_id)
                self.rows_by_id[row.trial_id] = row
            if not self.in_flight:
                return
            for tid, outcome in service.wait():
                i = chain_of.pop(tid)
                busy.discard(i)
                self._finished(self.rows_by_id.pop(tid), outcome, queues[i])

    @property
    def rows_by_id(self) -> dict:
        if not hasattr(self, "_rows_by_id"):
            self._rows_by_id: dict = {}
        return self._rows_by_id

    def _task(self, trial: Trial) -> TrialTask:
        task = task_for(self.campaign, trial, self.robot_spec, self.specs[trial.controller], self.campaign_seed,
                        self.traces)
        return dataclasses.replace(task, policy_rows=self.policy_rows)

    def _next_row(self, q) -> Trial | None:
        if isinstance(q, SearchChain):
            return q.next_trial(self.pending)
        while q and q[0].trial_id not in self.pending:
            q.pop(0)
        return q.pop(0) if q else None

    def _finished(self, row: Trial, outcome, q) -> None:
        """Store a finished trial, apply the stop rule, let a search learn from it."""
        self.in_flight.discard(row.trial_id)
        self.pending.discard(row.trial_id)
        entry = _collect(outcome, row, self.summary, self.campaign.path)
        self.bar.advance()
        if isinstance(q, SearchChain):
            entry = dataclasses.replace(entry, sim={**(entry.sim or {}), "search": q.search_info(row)})
        result = self._write([entry])
        if isinstance(q, SearchChain):
            for rec in result.stored:
                if rec.trial_id == row.trial_id:
                    q.learn(row, rec)
            self._close_search(q)

    # -- writing --------------------------------------------------------------------------

    def _write(self, entries: list) -> "WriteResult":
        # the one write path: screened like every other source, the stop rule applied in the same
        # transaction; trials still running keep their own result
        # a simulated value that looks like a unit slip is kept, flagged in the notes: it was measured
        from ..records import Entry, write_entries

        kw = dict(source="sim", operator=self.operator, robot=self.records_robot, running=self.in_flight,
                  store=self.store)
        try:
            result = write_entries(self.campaign, entries, allow_suspicious=True, **kw)
        except ValidationError as exc:  # an impossible simulated value: keep the trial, marked invalid
            (e,) = entries
            self.summary["errors"].append(f"{e.trial_id}: {exc}")
            bad = Entry(e.trial_id, measured={"status": "invalid", "notes": f"refused by screening: {exc}"}, sim=e.sim)
            result = write_entries(self.campaign, [bad], **kw)
        for rec in result.stored:
            self.recorded.add(rec.trial_id)
        for rec in result.not_run:
            if rec.trial_id in self.pending:
                self.pending.discard(rec.trial_id)
                self.summary["not_run"] += 1
                self.bar.advance()
        return result

    def _close_search(self, search: SearchChain) -> None:
        # a stopped search: its unrun slots are recorded not_run, saying why
        from ..records import Entry, write_entries

        left = search.leftover(self.pending)
        if not left:
            return
        note = search.leftover_note()
        write_entries(self.campaign, [Entry(t.trial_id, measured={"status": "not_run", "notes": note}) for t in left],
                      source="sim", operator=self.operator, robot=self.records_robot, running=self.in_flight,
                      store=self.store)
        for t in left:
            self.recorded.add(t.trial_id)
            self.pending.discard(t.trial_id)
            self.summary["not_run"] += 1
            self.summary["search_not_run"] += 1
            self.bar.advance()


def _collect(outcome, trial: Trial, summary: dict, campaign_dir: Path) -> "Entry":
    """Turn one finished trial (its result, or the exception it raised) into the entry to record
    (and count it in the summary).

    A returned trace is written to the campaign first (atomically), and the entry's
    ``sim.trace`` refers to it.
    """
    from ..records import Entry
    from .trace import write_trace_bytes
    tid = trial.trial_id
    summary["trials_run"] += 1
    if isinstance(outcome, BaseException):
        if isinstance(outcome, SawbenchError):
            summary["errors"].append(f"{tid}: {outcome}")
        raise outcome
    result = outcome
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
    sim = dict(result["sim"])
    if result.get("trace") is not None:
        rel, sha = write_trace_bytes(campaign_dir, tid, result["trace"])
        sim["trace"] = {"file": rel, "sha256": sha, "rows": int(result.get("trace_rows", 0))}
    return Entry(tid, measured=outcome, sim=sim)


class _Counter:
    """Counts finished trials and tells the progress callback, if there is one."""

    def __init__(self, callback: "ProgressCallback | None", total: int):
        self.callback, self.total, self.finished = callback, total, 0

    def start(self) -> None:
        if self.callback is not None:
            self.callback(0, self.total)

    def advance(self) -> None:
        self.finished += 1
        if self.callback is not None:
            self.callback(self.finished, self.total)
