"""Exported networks called once for many lock-step trials: one row per trial, memory per row.

Each class here is the batched form of a single-trial network of
:mod:`sawbench.sim.adapters.roadrunner` or :mod:`sawbench.sim.adapters.network`, made by
that network's ``batched(rows)``. A batched network always takes ``rows`` observations
(one per row; rows without a trial are zeros) and returns ``rows`` outputs; a recurrent
one keeps a memory per row, which :meth:`reset_row` clears when a trial starts in that
row. The number of rows is fixed so that a row's output does not depend on how many
trials share the call: :func:`sawbench.sim.batching.check_batched` verifies, when a
worker loads the policy, that a row's output depends on that row alone (bit for bit) and
matches the single-trial network's.
"""
from __future__ import annotations

from typing import Any, Optional

import numpy as np


def _sigmoid(x):
    """The logistic function, elementwise."""
    return 1.0 / (1.0 + np.exp(-x))



class TorchLSTMBatch:
    """A roadrunner LSTM (:class:`~sawbench.sim.adapters.roadrunner.TorchLSTM`) over ``rows`` trials."""

    def __init__(self, net, rows: int):
        self.net, self.rows, self.torch = net, int(rows), net.torch
        layers, hidden = net.lstm.num_layers, net.lstm.hidden_size
        self.h = self.torch.zeros(layers, self.rows, hidden)
        self.c = self.torch.zeros(layers, self.rows, hidden)

    def reset_row(self, row: int) -> None:
        """Clear the memory of ``row`` (a trial starts there)."""
        self.h[:, row] = 0.0
        self.c[:, row] = 0.0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        torch = self.torch
        with torch.no_grad():
            inp = torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32)).view(1, self.rows, -1)
            y, (self.h, self.c) = self.net.lstm(inp, (self.h, self.c))
            return self.net.head(y[0]).numpy().astype(np.float64)


class NumpyLSTMBatch:
    """A roadrunner LSTM in numpy (:class:`~sawbench.sim.adapters.roadrunner.NumpyLSTM`) over
    ``rows`` trials. Every product is one (1 x k) by (k x m) product per row (numpy's stacked
    matmul), the same whatever the other rows hold."""

    def __init__(self, net, rows: int):
        self.net, self.rows = net, int(rows)
        f32 = np.float32
        self.w = [(w_ih.T.copy(), w_hh.T.copy(), b) for w_ih, w_hh, b in net.layers]
        self.head_w = net.head_w.T.copy()
        self.h = [np.zeros((self.rows, 1, net.hidden), f32) for _ in net.layers]
        self.c = [np.zeros((self.rows, 1, net.hidden), f32) for _ in net.layers]

    def reset_row(self, row: int) -> None:
        """Clear the memory of ``row``."""
        for h, c in zip(self.h, self.c):
            h[row] = 0.0
            c[row] = 0.0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        inp = np.asarray(x, dtype=np.float32)[:, None, :]
        n = self.net.hidden
        for k, (w_ih, w_hh, b) in enumerate(self.w):
            gates = inp @ w_ih + self.h[k] @ w_hh + b
            i, f = _sigmoid(gates[..., :n]), _sigmoid(gates[..., n:2 * n])
            g, o = np.tanh(gates[..., 2 * n:3 * n]), _sigmoid(gates[..., 3 * n:])
            self.c[k] = f * self.c[k] + i * g
            self.h[k] = o * np.tanh(self.c[k])
            inp = self.h[k]
        return (inp @ self.head_w + self.net.head_b)[:, 0, :].astype(np.float64)


class RunnerBatch:
    """An exported policy (:class:`~sawbench.sim.adapters.network.NetworkRunner`) over ``rows`` trials.

    ``states``: the memory tensors passed in and out (declared ``hidden_state``), each with
    its batch axis; ``buffers``: memory the module keeps in its own buffers (a
    ``reset_memory()`` module), as (name, batch axis), resized to ``rows`` on a fresh copy
    of the module. Neither: a network without memory.
    """

    def __init__(self, runner, rows: int, module: Any = None, state_axes: Optional[list[int]] = None,
                 buffers: Optional[list[tuple[str, int]]] = None):
        self.runner, self.rows = runner, int(rows)
        self.module = module if module is not None else getattr(runner, "module", None)
        self.state_axes = list(state_axes or [])
        self.buffers = list(buffers or [])
        self.states: list = []
        if self.state_axes:
            for shape, axis in zip(runner.shapes, self.state_axes):
                size = list(shape)
                size[axis] = self.rows
                self.states.append(self._zeros(size))
        for name, axis in self.buffers:
            size = list(self._buffer(name).shape)
            size[axis] = self.rows
            self._set_buffer(name, runner.torch.zeros(*size))

    def _zeros(self, size):
        if self.runner.format == "torchscript":
            return self.runner.torch.zeros(*size)
        return np.zeros(size, np.float32)

    def _buffer(self, name: str):
        owner, _, leaf = name.rpartition(".")
        module = self.module
        for part in owner.split(".") if owner else []:
            module = getattr(module, part)
        return getattr(module, leaf)

    def _set_buffer(self, name: str, value) -> None:
        owner, _, leaf = name.rpartition(".")
        module = self.module
        for part in owner.split(".") if owner else []:
            module = getattr(module, part)
        setattr(module, leaf, value)

    def reset_row(self, row: int) -> None:
        """Clear the memory of ``row``."""
        for state, axis in zip(self.states, self.state_axes):
            index = [slice(None)] * len(state.shape)
            index[axis] = row
            state[tuple(index)] = 0
        if self.buffers:
            with self.runner.torch.no_grad():
                for name, axis in self.buffers:
                    buf = self._buffer(name)
                    index = [slice(None)] * buf.dim()
                    index[axis] = row
                    buf[tuple(index)] = 0.0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        r = self.runner
        inp = np.ascontiguousarray(x, dtype=np.float32)
        k = len(self.states)
        if r.format == "torchscript":
            torch = r.torch
            with torch.no_grad():
                y = self.module(torch.from_numpy(inp), *self.states)
            if k:
                self.states = list(y[1:])
            if isinstance(y, (tuple, list)):
                y = y[0]
            out = y.numpy()
        else:
            feed = {r.input_name: inp, **{h.input: s for h, s in zip(r.hidden, self.states)}}
            res = r.session.run(r.output_names, feed)
            if k:
                self.states = [np.asarray(o, np.float32) for o in res[1:]]
            out = np.asarray(res[0])
        return out.reshape(self.rows, -1).astype(np.float64)
