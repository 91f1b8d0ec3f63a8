"""One policy call for many lock-step trials, and the check that keeps their trials their own.

The lock-step engine (:mod:`sawbench.sim.lockstep`) answers a controller tick of many
trials with one call of the policy's network on a fixed number of rows
(:data:`POLICY_ROWS`): each trial's observation in its row, unused rows zero, each row
with its own memory. Its trials must stay independent of what runs beside them, so a
worker checks the batched network when it loads it (:func:`check_batched`): a row's
output, from a cleared memory, matches the single-trial network's call (to float32
rounding, 1e-4 relative) and does not change by a single bit when the row moves, when
the other rows hold other observations, or when it is alone. A network that fails the
check is called one trial at a time instead (:func:`policy_batch` says why).

A controller can be batched when it offers, besides ``act``:

- ``network``: its single-trial network (``reset()``, ``__call__(vector)``) and
  ``input_size``, the length of the network's input;
- ``batch_candidates(rows)``: callables that each build a batched network (``rows``,
  ``reset_row(row)``, ``__call__(array of rows)``), the likeliest first;
- ``begin_act(obs, command)`` -> the network's input and ``end_act(output, command)`` ->
  the targets, so that ``act(obs, command) == end_act(network(begin_act(obs, command)),
  command)``;
- ``with_network(network)``: a copy that keeps its own per-trial state and uses
  ``network`` (a :class:`RowHandle`) in place of its own.

The shipped adapters do (:mod:`sawbench.sim.adapters.roadrunner`,
:mod:`sawbench.sim.adapters.policy_spec`).
"""
from __future__ import annotations

import copy
from typing import Any, Callable, Optional

import numpy as np

#: Rows of every batched policy call: a trial's record depends on this number (it is
#: stored in the record's ``sim.policy_rows``), never on how many trials share the call.
POLICY_ROWS = 16
#: Calls of the check, and its tolerance against the single-trial network.
CHECK_CALLS = 5
CHECK_RTOL, CHECK_ATOL = 1e-4, 1e-5


class RowHandle:
    """One row of a batched network, in place of the network of one trial's controller."""

    def __init__(self, batch, row: int):
        self.batch, self.row = batch, int(row)

    def reset(self) -> None:
        """Clear this row's memory (the controller resets its network at every trial start)."""
        self.batch.reset_row(self.row)

    def __call__(self, x):
        raise RuntimeError("a lock-step trial's network is called for the whole batch")


class NetworkController:
    """What a controller that runs a network needs for batching, given the attribute that holds the
    network (``_network_attr``): ``act`` is ``end_act(network(begin_act(...)))``, ``network`` and
    ``with_network`` (a shallow copy that keeps its own per-trial state, calling another network)."""

    _network_attr = "net"

    @property
    def network(self):
        """The network of one trial."""
        return getattr(self, self._network_attr)

    def act(self, obs, command):
        """The targets for ``obs`` and ``command``: the network between :meth:`begin_act` and :meth:`end_act`."""
        return self.end_act(self.network(self.begin_act(obs, command)), command)

    def with_network(self, network):
        """A copy with its own per-trial state (its reset assigns it afresh), calling ``network``."""
        twin = copy.copy(self)
        setattr(twin, self._network_attr, network)
        return twin


def check_batched(single, batch, input_size: int, calls: int = CHECK_CALLS, seed: int = 0) -> Optional[str]:
    """None when ``batch`` is a faithful batched form of ``single``, else what is wrong.

    ``single`` is called one row at a time from a cleared memory (``reset()``) and is
    left cleared. The rows of ``batch`` are cleared before each run.
    """
    rows = batch.rows
    rng = np.random.default_rng(seed)
    x = rng.normal(0.0, 0.5, (calls, rows, input_size))
    tracked = sorted({0, rows // 2, rows - 1})
    reference = {}
    for r in tracked:
        single.reset()
        reference[r] = np.array([np.asarray(single(x[k, r]), dtype=float).reshape(-1) for k in range(calls)])
    single.reset()

    def run(inputs: np.ndarray) -> np.ndarray:
        for r in range(rows):
            batch.reset_row(r)
        return np.array([batch(inputs[k]) for k in range(calls)])

    out = run(x)
    if out.shape != (calls, rows, reference[0].shape[1]):
        return f"a call for {rows} rows returns shape {out.shape[1:]}, expected ({rows}, {reference[0].shape[1]})"
    for r in tracked:
        if not np.allclose(out[:, r], reference[r], rtol=CHECK_RTOL, atol=CHECK_ATOL):
            worst = float(np.max(np.abs(out[:, r] - reference[r])))
            return (f"row {r} of a batched call differs from the single-trial call by up to {worst:.3g} "
                    "(its memory is not kept per row)")
    perm = rng.permutation(rows)
    moved = run(x[:, perm])
    if not np.array_equal(moved, out[:, perm]):
        return "a row's output changes when the rows are reordered"
    alone = np.zeros_like(x)
    alone[:, tracked[0]] = x[:, tracked[0]]
    if not np.array_equal(run(alone)[:, tracked[0]], out[:, tracked[0]]):
        return "a row's output changes with what the other rows hold"
    for r in range(rows):
        batch.reset_row(r)
    return None


def policy_batch(controller, rows: int) -> tuple[Optional[Callable[[], Any]], str]:
    """(a maker of checked batched networks of ``controller``, "") or (None, why not).

    The first of the controller's ``batch_candidates(rows)`` that passes
    :func:`check_batched` is kept; its maker builds further batches the same way.
    """
    candidates = getattr(controller, "batch_candidates", None)
    if candidates is None or not hasattr(controller, "with_network"):
        return None, f"{type(controller).__name__} has no network to batch"
    why = "no way to batch its network"
    for make in candidates(rows):
        try:
            batch = make()
            problem = check_batched(controller.network, batch, controller.input_size)
        except Exception as exc:  # noqa: BLE001 (a network that cannot take rows: called one by one)
            problem = f"{type(exc).__name__}: {exc}"
        if problem is None:
            first = [batch]

            def maker(make=make, first=first):
                return first.pop() if first else make()
            return maker, ""
        why = problem
    return None, why


def fork_controller(controller, rebuild: Callable[[], Any]):
    """An independent copy of ``controller`` for another lock-step slot (``rebuild()`` when it
    cannot be copied)."""
    try:
        return copy.deepcopy(controller)
    except Exception:  # noqa: BLE001 (an object that cannot be copied, e.g. an ONNX session)
        return rebuild()
