"""Where simulated trials run: in this process, a local process pool, or a Dask cluster.

All three are a :class:`concurrent.futures.Executor`, so the runner has one code path.
Trials are submitted as a module-level function (:func:`sawbench.sim.worker.execute_trial`)
with plain, picklable arguments; a Dask scheduler and its workers must be able to import
sawbench.
"""
from __future__ import annotations

import contextlib
import multiprocessing
import os
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Callable, Iterator

from ..errors import NotAvailable, SimulationError

#: Thread-pool variables pinned to 1 in worker processes: one trial per core is faster
#: than several trials fighting over the cores' BLAS / torch threads.
_THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")
#: How long to keep trying to reach a Dask scheduler.
DASK_CONNECT_TIMEOUT_S = 20.0


class InProcessExecutor(Executor):
    """Runs each task at submit time in the calling process (``workers=1``).

    Keeps tracebacks and debuggers simple and avoids pickling; results are the same as
    with a pool because trials do not depend on execution order.
    """

    def submit(self, fn: Callable, /, *args, **kwargs) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            if isinstance(exc, (KeyboardInterrupt, SystemExit)):
                raise
            future.set_exception(exc)
        return future


def _init_worker() -> None:
    for name in _THREAD_VARS:
        os.environ.setdefault(name, "1")


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A local pool of ``workers`` processes (started with ``spawn``, so no state is shared)."""
    if workers < 1:
        raise SimulationError(f"workers must be at least 1, got {workers}")
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_init_worker)


@contextlib.contextmanager
def dask_executor(address: str) -> Iterator[tuple[Executor, int]]:
    """Connect to the Dask scheduler at ``address`` (``tcp://HOST:PORT``).

    Yields the cluster's executor and its number of worker threads; the client is closed
    on exit (the cluster keeps running).
    """
    try:
        from dask.distributed import Client
    except ImportError:
        raise NotAvailable("running trials on a Dask cluster (--scheduler)", "dask") from None
    try:
        client = Client(address, timeout=f"{DASK_CONNECT_TIMEOUT_S}s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise SimulationError(f"cannot reach the Dask scheduler at {address}: {exc}; "
                              "is `dask scheduler` running there and the port open?") from None
    try:
        threads = sum(client.nthreads().values())
        if threads == 0:
            client.wait_for_workers(1, timeout=30)
            threads = sum(client.nthreads().values())
        yield client.get_executor(pure=False), max(threads, 1)
    finally:
        client.close()


@contextlib.contextmanager
def make_executor(workers: int = 1, scheduler: str | None = None) -> Iterator[tuple[Executor, int]]:
    """The executor for a run and how many tasks it runs at once.

    ``scheduler`` (a Dask address) wins over ``workers``; ``workers == 1`` runs in this
    process.
    """
    if scheduler:
        with dask_executor(scheduler) as pair:
            yield pair
        return
    if workers == 1:
        yield InProcessExecutor(), 1
        return
    pool = process_pool(workers)
    try:
        yield pool, workers
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    else:
        pool.shutdown(wait=True)
