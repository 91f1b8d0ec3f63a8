"""Where simulated trials run: in this process, a local process pool, or a Dask cluster.

All three are a :class:`concurrent.futures.Executor`, so the runner has one code path.
Trials are submitted as a module-level function (:func:`sawbench.sim.dispatch.execute_trial`)
with plain, picklable arguments; a Dask scheduler and its workers must be able to import
sawbench.
"""
from __future__ import annotations

import contextlib
import multiprocessing
import os
import sys
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Callable, Iterable, Iterator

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


def start_method() -> str:
    """How pool workers start: ``fork`` on Linux, else ``spawn``.

    A forked worker is a copy of the process that runs the campaign, with its imports
    (numpy, MuJoCo, sawbench; torch when it is loaded) and any robot it already built, so
    it is ready in milliseconds; a spawned one imports everything again and compiles its
    robot (seconds per worker). Trials do not depend on what a worker ran before (each
    resets its robot and controller), so the two give the same records.
    ``SAWBENCH_START_METHOD`` (``fork``, ``forkserver`` or ``spawn``) overrides the choice.
    """
    chosen = os.environ.get("SAWBENCH_START_METHOD")
    methods = multiprocessing.get_all_start_methods()
    if chosen:
        if chosen not in methods:
            raise SimulationError(f"SAWBENCH_START_METHOD={chosen!r}: this platform has {', '.join(methods)}")
        return chosen
    return "fork" if sys.platform.startswith("linux") and "fork" in methods else "spawn"


def _init_worker(warm: tuple = ()) -> None:
    for name in _THREAD_VARS:
        os.environ.setdefault(name, "1")
    # A forked worker inherits torch already imported (the variables above come too late
    # for it): one intra-op thread, as in a spawned worker.
    torch = sys.modules.get("torch")
    if torch is not None and torch.get_num_threads() > 1:
        torch.set_num_threads(1)
    warm_up(warm)


def warm_up(pairs: Iterable[tuple[str, str]]) -> None:
    """Build the (robot, controller) ``pairs`` in this process now (:func:`sawbench.sim.worker._load`).

    A pair that cannot be built is left alone here: the first trial that needs it builds
    it again and reports the error with its own message.
    """
    from .worker import _load
    pairs = list(pairs)
    for robot_spec, controller_spec in pairs:
        try:
            _load(robot_spec, controller_spec)
        except Exception:  # noqa: BLE001 (reported by the trial, see above)
            pass
    if pairs:
        _release_asset_cache()


def _release_asset_cache() -> None:
    """Empty MuJoCo's cache of decoded mesh files once the robots are built (for Digit about
    100 MB that every forked worker would otherwise carry; a later build reads the files again)."""
    import mujoco

    if hasattr(mujoco, "mj_clearCache"):
        mujoco.mj_clearCache(mujoco.mj_getCache())


def _ready() -> int:
    return os.getpid()


def process_pool(workers: int, warm: Iterable[tuple[str, str]] = ()) -> ProcessPoolExecutor:
    """A local pool of ``workers`` processes, all started now (see :func:`start_method`).

    ``warm`` are (robot, controller) specs every worker should hold before its first
    trial: a forking pool builds them once in this process and the workers start as
    copies of it, ready in milliseconds; a spawning pool builds them in each worker as
    it starts. The workers are started before the pool is returned, before the caller
    starts any thread of its own (a progress display, say), so a forked worker never
    inherits a lock another thread held.
    """
    if workers < 1:
        raise SimulationError(f"workers must be at least 1, got {workers}")
    method, warm = start_method(), tuple((str(r), str(c)) for r, c in warm)
    if method == "fork":
        warm_up(warm)
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context(method),
                               initializer=_init_worker, initargs=(() if method == "fork" else warm,))
    pool.submit(_ready)   # starts every worker (a forking pool starts them all at the first task)
    return pool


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
def make_executor(workers: int = 1, scheduler: str | None = None,
                  warm: Iterable[tuple[str, str]] = ()) -> Iterator[tuple[Executor, int]]:
    """The executor for a run and how many tasks it runs at once.

    ``scheduler`` (a Dask address) wins over ``workers``; ``workers == 1`` runs in this
    process. ``warm``: (robot, controller) specs a local pool's workers build before
    their first trial (see :func:`process_pool`).
    """
    if scheduler:
        with dask_executor(scheduler) as pair:
            yield pair
        return
    if workers == 1:
        yield InProcessExecutor(), 1
        return
    pool = process_pool(workers, warm)
    try:
        yield pool, workers
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    else:
        pool.shutdown(wait=True)
