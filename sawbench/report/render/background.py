"""Run one piece of the report in a forked process while the rest is computed here.

The figures need only the metric tables, while the verdict, the CSV tables and
``summary.json`` need no figure: on a machine with two cores or more the two halves run at
the same time. :func:`start` forks a child that calls the function and sends back its
result; :meth:`Background.result` waits for it. Where ``fork`` is not available (Windows),
with a single CPU, or when the child dies, cannot send its result or sends one that cannot be
read back here, the function is simply called in this process, so the result is always the
same as a plain call. Nor is a child forked while other non-daemon Python threads run (fork
copies only the calling thread; a progress bar's daemon refresh thread is fine, the child
writes through streams of its own) or from a daemon process (which may not have children).

:func:`collector_paused` is the other half of a report's speed on a big heap: it keeps the
cyclic garbage collector off while the report is built (forked processes inherit it).
"""
from __future__ import annotations

import gc
import multiprocessing
import os
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

#: Longest wait (s) for the child before it is stopped and the work is done here instead.
TIMEOUT_S = 600.0


class Background:
    """A call running in a forked child (or deferred, to run here) and its result."""

    def __init__(self, fn: Callable[[], Any], proc=None, conn=None):
        self._fn, self._proc, self._conn = fn, proc, conn

    @property
    def forked(self) -> bool:
        """Whether the call runs in a child process."""
        return self._proc is not None

    def result(self) -> Any:
        """The call's result (its exception is raised here, as from a plain call)."""
        if self._proc is None:
            return self._fn()
        status, value = "lost", None
        try:
            if self._conn.poll(TIMEOUT_S):
                status, value = self._conn.recv()
        except Exception:  # noqa: BLE001 -- nothing came, or what came cannot be read back: do the work here
            status = "lost"
        finally:
            self._conn.close()
            if self._proc.is_alive():
                self._proc.terminate()
            self._proc.join()
            self._proc = None
        if status == "ok":
            return value
        if status == "error":
            raise value
        return self._fn()  # the child died or hung: do the work here


    def cancel(self) -> None:
        """Stop the child (the report failed elsewhere and its figures are not wanted)."""
        if self._proc is not None:
            self._conn.close()
            self._proc.terminate()
            self._proc.join()
            self._proc = None


def _child(conn, fn: Callable[[], Any]) -> None:
    # fresh stream objects: a parent thread may have held the old ones' locks at the fork
    for name, fd in (("stdout", 1), ("stderr", 2)):
        try:
            setattr(sys, name, open(os.dup(fd), "w", closefd=True))  # noqa: SIM115 -- lives as long as the child
        except OSError:  # no such descriptor (a detached process): keep what there is
            pass
    try:
        out = ("ok", fn())
    except BaseException as exc:  # noqa: BLE001 -- sent to the parent and raised there
        out = ("error", exc)
    try:
        conn.send(out)
    except Exception:  # noqa: BLE001 -- an unpicklable result or exception: the parent redoes the work
        pass
    finally:
        conn.close()


@contextmanager
def collector_paused() -> Iterator[None]:
    """Within the block the cyclic garbage collector does not run (as it was, after).

    A report makes many objects and few reference cycles: the collections its allocations
    trigger would walk the records' objects over and over, about a tenth of a report's CPU
    time for 100 000 records. The cost: a drawn figure's cycles wait for the collector's next
    run, about 3 MiB a figure, so a report drawn in one process (``parallel=False`` or one CPU)
    holds some 60 MiB more at its end (peak memory with the default split: 573 → 590 MB).
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def start(fn: Callable[[], Any], enabled: bool = True) -> Background:
    """Start ``fn()`` in a forked child when ``enabled`` and it can help; else defer it.

    The child writes files as ``fn`` does; its return value must be picklable.
    """
    # fork copies only the calling thread: with other working threads (a server), work here; daemon
    # helper threads (a progress bar's refresh) are left behind, and the child writes through its own streams
    others = [t for t in threading.enumerate() if t is not threading.current_thread()]
    if not enabled or (os.cpu_count() or 1) < 2 or "fork" not in multiprocessing.get_all_start_methods() \
            or any(not t.daemon for t in others) or multiprocessing.current_process().daemon:
        return Background(fn)
    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(send, fn), daemon=True)
    try:
        proc.start()
    except OSError:
        recv.close()
        send.close()
        return Background(fn)
    send.close()
    return Background(fn, proc, recv)


__all__ = ["Background", "TIMEOUT_S", "collector_paused", "start"]
