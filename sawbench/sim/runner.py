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
- progress is a callback (``progress(finished, total)``); the command line draws it
  as a bar (:mod:`sawbench.cli.simulate`).
"""
from __future__ import annotations

import contextlib
import dataclasses
import time
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Mapping

from pydantic import BaseModel, ConfigDict

from ..errors import CampaignError, SawbenchError, ValidationError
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
    robot_name,
    task_for,
)
from .worker import (  # noqa: F401 (importable from here as before)
    _CACHE,
    TrialTask,
    _load,
    apply_variation,
    execute_trial,
    run_task,
)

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
                      executor: "tuple[Executor, int] | None" = None, traces: bool = True) -> SimulationSummary:
    """Run the campaign's schedule in simulation and append ``source: sim`` records.

    ``robot`` is a profile name or YAML path (default: the campaign's robot, else
    ``default-biped``); ``controller`` maps the campaign's controller names to specs (see
    :func:`controller_specs`). ``workers`` > 1 uses a local process pool, ``scheduler``
    (``tcp://HOST:PORT``) a Dask cluster. ``seed`` overrides the campaign seed for the
    per-trial seeds. ``trial_ids`` limits the run to those trials. Recorded trials are
    skipped, so an interrupted run resumes where it stopped. ``executor`` (an executor and
    how many tasks it runs at once) reuses a pool the caller owns, e.g. one kept warm
    across several campaigns, instead of ``workers``/``scheduler``. ``traces`` (default on)
    writes every run trial's trace to ``traces/<trial_id>.parquet`` (see
    :mod:`sawbench.sim.trace`). ``progress`` is a :data:`ProgressCallback` (a bool is
    accepted and means no callback: drawing a bar is the caller's business).
    """
    from ..campaign import load_campaign
    from ..records import Entry, Store, write_entries
    from .executors import make_executor

    started = time.perf_counter()
    campaign = load_campaign(campaign_dir)
    robot_spec = str(robot or campaign.robot or DEFAULT_ROBOT)
    specs = controller_specs(campaign, controller)
    campaign_seed = campaign.seed if seed is None else int(seed)
    records_robot = robot_name(robot_spec)

    rows = [t for t in campaign.schedule if t.controller in specs]
    if trial_ids is not None:
        wanted = set(trial_ids)
        for tid in wanted:
            campaign.trial(tid)  # unknown ids raise with suggestions
        rows = [t for t in rows if t.trial_id in wanted]

    summary = dict(campaign_dir=str(campaign.path), robot=records_robot, controllers=specs, workers=workers,
                   scheduler=scheduler, trials_planned=len(rows), trials_run=0, done=0, fell=0,
                   not_run=0, search_not_run=0, aborted=0, errors=[], simulated_time_s=0.0, physics_steps=0)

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
        # every slot of each search (recorded ones included): a resumed search replays them
        search_slots = {chain_key(c[0]): c for c in build_chains(
            [t for t in campaign.schedule if t.controller in specs and t.is_search_slot])}
        chains = [[t for t in chain if t.trial_id not in recorded] for chain in build_chains(rows)]
        chains = [c for c in chains if c]
        todo = sum(len(c) for c in chains)

        def make_task(trial: Trial) -> TrialTask:
            return task_for(campaign, trial, robot_spec, specs[trial.controller], campaign_seed, traces)

        def write(entries: list[Entry]) -> "WriteResult":
            # the one write path: screened like every other source, the stop rule applied in the same
            # transaction; trials still running keep their own result
            # a simulated value that looks like a unit slip is kept, flagged in the notes: it was measured
            try:
                result = write_entries(campaign, entries, source="sim", operator=operator, robot=records_robot,
                                       allow_suspicious=True, running=in_flight_ids, store=store)
            except ValidationError as exc:  # an impossible simulated value: keep the trial, marked invalid
                (e,) = entries
                summary["errors"].append(f"{e.trial_id}: {exc}")
                bad = Entry(e.trial_id, measured={"status": "invalid", "notes": f"refused by screening: {exc}"},
                            sim=e.sim)
                result = write_entries(campaign, [bad], source="sim", operator=operator, robot=records_robot,
                                       running=in_flight_ids, store=store)
            for rec in result.stored:
                recorded.add(rec.trial_id)
            for rec in result.not_run:
                if rec.trial_id in pending_ids:
                    pending_ids.discard(rec.trial_id)
                    summary["not_run"] += 1
                    bar.advance()
            return result

        def close_search(search: SearchChain) -> None:
            # a stopped search: its unrun slots are recorded not_run, saying why
            left = search.leftover(pending_ids)
            if not left:
                return
            note = search.leftover_note()
            write_entries(campaign, [Entry(t.trial_id, measured={"status": "not_run", "notes": note}) for t in left],
                          source="sim", operator=operator, robot=records_robot, running=in_flight_ids, store=store)
            for t in left:
                recorded.add(t.trial_id)
                pending_ids.discard(t.trial_id)
                summary["not_run"] += 1
                summary["search_not_run"] += 1
                bar.advance()

        pending_ids = {t.trial_id for c in chains for t in c}
        in_flight_ids: set[str] = set()
        warm = [(robot_spec, s) for s in dict.fromkeys(specs[t.controller] for c in chains for t in c)]
        pool = contextlib.nullcontext(executor) if executor is not None else make_executor(workers, scheduler, warm)
        bar = _Counter(progress if callable(progress) else None, todo)
        with pool as (executor, slots):
            summary["workers"] = slots
            bar.start()
            write([])  # a resumed run may have falls whose consequences are unrecorded
            queues: list = [list(c) for c in chains]
            for i, c in enumerate(chains):
                if is_search_chain(c):  # the design replayed from the chain's recorded slots
                    queues[i] = SearchChain(campaign.protocol_of(c[0]), search_slots[chain_key(c[0])], current)
                    close_search(queues[i])  # a resumed search may have stopped already
            running: dict[Future, tuple[int, Trial]] = {}

            def next_row(q) -> Trial | None:
                if isinstance(q, SearchChain):
                    return q.next_trial(pending_ids)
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
                        entry = _collect(fut, row, summary, campaign.path)
                        bar.advance()
                        q = queues[i]
                        if isinstance(q, SearchChain):
                            entry = dataclasses.replace(entry, sim={**(entry.sim or {}), "search": q.search_info(row)})
                        result = write([entry])
                        if isinstance(q, SearchChain):
                            for rec in result.stored:
                                if rec.trial_id == row.trial_id:
                                    q.learn(row, rec)
                            close_search(q)
            except BaseException:
                for fut in running:
                    fut.cancel()
                raise
    summary["wall_time_s"] = time.perf_counter() - started
    return SimulationSummary(**summary)


def _collect(fut: Future, trial: Trial, summary: dict, campaign_dir: Path) -> "Entry":
    """Turn one finished future into the entry to record (and count it in the summary).

    A returned trace is written to the campaign first (atomically), and the entry's
    ``sim.trace`` refers to it.
    """
    from ..records import Entry
    from .trace import write_trace_bytes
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
