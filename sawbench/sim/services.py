"""Where a simulate run's trials go and how their results come back: one interface, three kinds.

The run loop (:mod:`sawbench.sim.runner`) submits one trial at a time per stop-rule chain
and waits for results; a *service* takes the trials and gives back results as trials end:

- :class:`FutureService`: any :class:`concurrent.futures.Executor` (this process, a local
  pool, a Dask cluster), one task per trial (:func:`sawbench.sim.dispatch.execute_trial`);
- :class:`EngineService`: a lock-step engine in this process (:mod:`sawbench.sim.lockstep`);
- :class:`LockstepPool`: worker processes that each run a lock-step engine; trials stream
  to them and results stream back, so a worker fills the slot a finished trial freed with
  the next trial it was sent while the run loop stores the result.

``submit(task)``; ``wait()`` blocks until at least one trial ended and returns
``[(trial_id, result or exception)]``; ``capacity`` is how many trials the run loop keeps
submitted; ``cancel()`` drops what is still queued.
"""
from __future__ import annotations

import contextlib
import multiprocessing
import pickle
import queue
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from typing import Callable, Iterable, Iterator, Union

from ..errors import SimulationError
from .dispatch import execute_trial
from .worker import TrialTask

Outcome = Union[dict, BaseException]


@contextlib.contextmanager
def open_service(workers: int, scheduler: str | None, executor, batch: int, policy_rows: int,
                 warm: Iterable[tuple[str, str]] = (), function: Callable[[TrialTask], dict] = execute_trial,
                 summary: dict | None = None) -> Iterator:
    """The service for a run (see the module docstring); ``summary["workers"]`` is set to its width.

    ``executor``: a caller's :class:`LockstepPool`, or (executor, tasks at once); else
    ``scheduler`` (a Dask address) or ``workers`` local processes, each a lock-step engine of
    ``batch`` trials when ``batch`` or ``policy_rows`` is over one; ``workers == 1`` runs in
    this process. ``function`` runs one trial for the executor kinds.
    """
    from .executors import InProcessExecutor, make_executor
    from .lockstep import LockstepEngine

    summary = {} if summary is None else summary
    lockstep = batch > 1 or policy_rows > 1
    if isinstance(executor, LockstepPool):
        summary["workers"] = len(executor.procs)
        yield executor
    elif executor is not None:
        summary["workers"] = executor[1]
        yield FutureService(*executor, function)
    elif scheduler or (workers > 1 and not lockstep):
        with make_executor(workers, scheduler, warm) as (pool, slots):
            summary["workers"] = slots
            yield FutureService(pool, slots, function)
    elif workers > 1:
        summary["workers"] = workers
        with LockstepPool(workers, batch, policy_rows, warm) as pool:
            yield pool
    else:
        summary["workers"] = 1
        yield EngineService(LockstepEngine(batch, policy_rows)) if lockstep else FutureService(InProcessExecutor(), 1, function)


class FutureService:
    """One executor task per trial: ``function(task)`` (default :func:`~sawbench.sim.dispatch.execute_trial`)."""

    def __init__(self, executor: Executor, slots: int, function: Callable[[TrialTask], dict] = execute_trial):
        self.executor, self.capacity, self.function = executor, max(1, int(slots)), function
        self._running: dict[Future, str] = {}

    def submit(self, task: TrialTask) -> None:
        self._running[self.executor.submit(self.function, task)] = task.trial_id

    def wait(self) -> list[tuple[str, Outcome]]:
        finished, _ = wait(list(self._running), return_when=FIRST_COMPLETED)
        out = []
        for fut in finished:
            tid = self._running.pop(fut)
            exc = fut.exception()
            out.append((tid, exc if exc is not None else fut.result()))
        return out

    def cancel(self) -> None:
        for fut in self._running:
            fut.cancel()


def _split(result: dict) -> tuple[str, Outcome]:
    error = result.get("error")
    return result["trial_id"], (error if error is not None else result)


class EngineService:
    """A lock-step engine in this process: ``wait`` advances it until a trial ends."""

    def __init__(self, engine):
        self.engine = engine
        self.capacity = engine.batch

    def submit(self, task: TrialTask) -> None:
        self.engine.add(task)

    def wait(self) -> list[tuple[str, Outcome]]:
        while True:
            done = self.engine.advance()
            if done:
                return [_split(r) for r in done]

    def cancel(self) -> None:
        pass


def _sendable(result: dict) -> dict:
    """``result`` with an error that cannot cross processes replaced by one that can."""
    error = result.get("error")
    if error is None:
        return result
    try:
        pickle.loads(pickle.dumps(error))
    except Exception:  # noqa: BLE001
        result = dict(result, error=SimulationError(f"{type(error).__name__}: {error}"))
    return result


def _worker_main(inbox, outbox, batch: int, policy_rows: int, warm: tuple) -> None:
    """A lock-step worker: takes trials from ``inbox`` (None ends it), puts results in ``outbox``."""
    from .executors import _init_worker
    from .lockstep import LockstepEngine

    _init_worker(warm)
    engine = LockstepEngine(batch, policy_rows)
    try:
        while True:
            block = not engine.busy
            while True:
                try:
                    task = inbox.get(block=block)
                except queue.Empty:
                    break
                if task is None:
                    return
                engine.add(task)
                block = False
            for result in engine.advance():
                outbox.put(_sendable(result))
    except BaseException as exc:  # noqa: BLE001 (the run loop must hear of it, not wait forever)
        outbox.put({"trial_id": None, "error": SimulationError(f"a simulation worker failed: {type(exc).__name__}: {exc}")})
        raise


class LockstepPool:
    """``workers`` processes, each a lock-step engine of ``batch`` trials (see the module docstring).

    Each worker is sent at most ``batch`` trials plus a quarter more, queued, so that it
    refills a slot without waiting for the run loop. ``warm``: (robot, controller) pairs
    the workers hold before their first trial (built once here and inherited when workers
    are forked, see :func:`sawbench.sim.executors.start_method`).
    """

    def __init__(self, workers: int, batch: int, policy_rows: int, warm: Iterable[tuple[str, str]] = ()):
        from .executors import start_method, warm_up

        if workers < 1:
            raise SimulationError(f"workers must be at least 1, got {workers}")
        method, warm = start_method(), tuple((str(r), str(c)) for r, c in warm)
        if method == "fork":
            warm_up(warm)
        ctx = multiprocessing.get_context(method)
        self.per_worker = batch + max(1, batch // 4)
        self.capacity = workers * self.per_worker
        self.outbox = ctx.Queue()
        self.inboxes = [ctx.Queue() for _ in range(workers)]
        self.procs = [ctx.Process(target=_worker_main, daemon=True,
                                  args=(inbox, self.outbox, batch, policy_rows, () if method == "fork" else warm))
                      for inbox in self.inboxes]
        for proc in self.procs:
            proc.start()
        self.assigned = [0] * workers
        self.where: dict[str, int] = {}

    def __enter__(self) -> "LockstepPool":
        return self

    def __exit__(self, *exc) -> None:
        self.close(wait=exc[0] is None)

    def submit(self, task: TrialTask) -> None:
        i = min(range(len(self.assigned)), key=self.assigned.__getitem__)
        self.inboxes[i].put(task)
        self.assigned[i] += 1
        self.where[task.trial_id] = i

    def wait(self) -> list[tuple[str, Outcome]]:
        results = [self._get(block=True)]
        while True:
            try:
                results.append(self._get(block=False))
            except queue.Empty:
                break
        out = []
        for result in results:
            if result["trial_id"] is None:
                raise result["error"]
            self.assigned[self.where.pop(result["trial_id"])] -= 1
            out.append(_split(result))
        return out

    def _get(self, block: bool) -> dict:
        if not block:
            return self.outbox.get(block=False)
        while True:
            try:
                return self.outbox.get(timeout=0.5)
            except queue.Empty:
                dead = [p for p in self.procs if not p.is_alive()]
                if dead:
                    raise SimulationError(f"a simulation worker ended unexpectedly (exit code {dead[0].exitcode})")

    def cancel(self) -> None:
        for proc in self.procs:
            if proc.is_alive():
                proc.terminate()

    def close(self, wait: bool = True) -> None:
        """Stop the workers (at once unless ``wait``)."""
        if wait:
            for inbox in self.inboxes:
                inbox.put(None)
            for proc in self.procs:
                proc.join(timeout=30)
        for proc in self.procs:
            if proc.is_alive():
                proc.terminate()
            proc.join(timeout=5)
        for q in [self.outbox, *self.inboxes]:
            q.close()
            q.cancel_join_thread()

