"""Running an exported network (TorchScript or ONNX) one observation at a time, memory included.

:class:`NetworkRunner` calls the network of a policy spec
(:mod:`sawbench.sim.adapters.policy_spec`) on one observation vector and clears its memory
on :meth:`NetworkRunner.reset`, which the controller calls at the start of every trial.

Recurrent networks (an LSTM or GRU policy) keep a memory between calls; every trial must
start with it cleared, or a trial's outcome depends on the trials run before it in the
same process. The optional ``recurrent`` section says how (see :class:`RecurrentSpec`)::

    recurrent:
      reset: auto            # auto | method | hidden_state | reload | none
      method: reset_memory   # TorchScript method that clears the memory (reset: method)
      hidden_state:          # memory the network takes and returns (ONNX by name;
        - {input: h_in, output: h_out, shape: [1, 1, 64]}   # TorchScript: after the observation)

With ``auto`` (the default): a TorchScript module's ``reset_memory()`` (``method``) when it
has one; else the declared ``hidden_state``, zeros at every reset and fed back at every
call; else, for TorchScript, a fresh instance of the module loaded at every reset (3-8 ms
for a small MLP, once per trial). ONNX Runtime keeps nothing between runs, so without declared
state it needs nothing; inputs of an ONNX model that the spec does not account for are an
error. ``none`` states that the network has no memory.
"""
from __future__ import annotations

from pathlib import Path
from typing import Literal, Optional

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ...errors import NotAvailable, ValidationError


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class HiddenState(Strict):
    """One memory tensor the network takes as an input and returns as an output."""

    input: str = Field(description="ONNX input name (TorchScript: a label; inputs follow the observation in order).")
    output: str = Field(description="ONNX output name (TorchScript: a label; outputs follow the action in order).")
    shape: Optional[list[int]] = Field(None, description="Tensor shape (default for ONNX: the model's static shape).")


class RecurrentSpec(Strict):
    """How the network's memory is cleared at the start of every trial (see the module docstring)."""

    reset: Literal["auto", "method", "hidden_state", "reload", "none"] = "auto"
    method: str = Field("reset_memory", description="TorchScript method that clears the memory.")
    hidden_state: list[HiddenState] = Field(default_factory=list)

    @model_validator(mode="after")
    def _state(self):
        if self.reset == "hidden_state" and not self.hidden_state:
            raise ValueError("reset: hidden_state needs the hidden_state list")
        return self


def _axis_choices(shapes: list[list[int]]) -> list[list[int]]:
    """Candidate batch axes of memory tensors: PyTorch's (layers, batch, hidden) first, then
    the first axis of size 1, the same rule for every tensor."""
    def pick(shape, rule):
        if rule == 0 and len(shape) == 3 and shape[1] == 1:
            return 1
        ones = [i for i, n in enumerate(shape) if n == 1]
        return ones[0] if ones else None
    out = []
    for rule in (0, 1):
        axes = [pick(shape, rule) for shape in shapes]
        if None not in axes and axes not in out:
            out.append(axes)
    return out


class NetworkRunner:
    """Calls an exported network on one observation vector, and clears its memory on :meth:`reset`."""

    def __init__(self, path: Path, fmt: str, recurrent: Optional[RecurrentSpec] = None):
        if fmt == "auto":
            fmt = "onnx" if path.suffix == ".onnx" else "torchscript"
        self.path = path
        self.format = fmt
        self.recurrent = recurrent or RecurrentSpec()
        self.hidden = self.recurrent.hidden_state
        if fmt == "torchscript":
            try:
                import torch
            except ImportError:
                raise NotAvailable("running TorchScript policies", "torch") from None
            self.torch = torch
            from .roadrunner import _single_thread

            _single_thread(torch)
            self._bytes = path.read_bytes()
            self.module = self._load_module()
            self.output_names = None
        else:
            try:
                import onnxruntime
            except ImportError:
                raise NotAvailable("running ONNX policies", "onnx") from None
            opts = onnxruntime.SessionOptions()
            opts.intra_op_num_threads = 1
            self.session = onnxruntime.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
            self._onnx_io()
        self.reset_mode = self._reset_mode()
        self.states: list = []
        self.reset()

    def _load_module(self):
        import io

        try:
            module = self.torch.jit.load(io.BytesIO(self._bytes), map_location="cpu")
        except Exception as exc:
            raise ValidationError(f"{self.path}: not a TorchScript module: {exc}") from None
        module.eval()
        return module

    def _onnx_io(self) -> None:
        inputs = {i.name: i for i in self.session.get_inputs()}
        outputs = [o.name for o in self.session.get_outputs()]
        declared_in = [h.input for h in self.hidden]
        declared_out = [h.output for h in self.hidden]
        unknown = [n for n in declared_in if n not in inputs] + [n for n in declared_out if n not in outputs]
        if unknown:
            raise ValidationError(f"{self.path}: recurrent.hidden_state names {unknown}, not inputs/outputs of "
                                  f"the model (inputs {list(inputs)}, outputs {outputs})")
        rest = [n for n in inputs if n not in declared_in]
        if len(rest) != 1:
            raise ValidationError(f"{self.path}: the ONNX model has inputs {list(inputs)}; one is the observation "
                                  f"and the others must be declared under recurrent.hidden_state "
                                  f"(undeclared: {rest[1:] if rest else []})")
        self.input_name = rest[0]
        self.action_output = next(n for n in outputs if n not in declared_out)
        self.output_names = [self.action_output] + declared_out
        self.shapes = []
        for h in self.hidden:
            shape = h.shape or list(inputs[h.input].shape)
            if not all(isinstance(d, int) and d > 0 for d in shape):
                raise ValidationError(f"{self.path}: input {h.input!r} has shape {shape}; give "
                                      "recurrent.hidden_state[].shape")
            self.shapes.append(shape)

    def _reset_mode(self) -> str:
        mode = self.recurrent.reset
        has_method = self.format == "torchscript" and hasattr(self.module, self.recurrent.method)
        if mode == "auto":
            mode = ("method" if has_method else "hidden_state" if self.hidden
                    else "reload" if self.format == "torchscript" else "none")
        if mode == "reload" and self.format == "onnx":
            mode = "none"   # ONNX Runtime keeps nothing from one run to the next
        if mode == "method" and not has_method:
            raise ValidationError(f"{self.path}: recurrent.reset is method but the "
                                  f"{'ONNX model' if self.format == 'onnx' else 'module'} has no "
                                  f"{self.recurrent.method}() method")
        if self.hidden and self.format == "torchscript":
            missing = [h.input for h in self.hidden if not h.shape]
            if missing:
                raise ValidationError(f"{self.path}: recurrent.hidden_state {missing}: "
                                      "TorchScript states need a shape")
            self.shapes = [h.shape for h in self.hidden]
        return mode

    def describe_reset(self) -> str:
        """How this network's memory is cleared at every reset, in words."""
        states = ", ".join(h.input for h in self.hidden)
        text = {"method": f"calls {self.recurrent.method}()", "reload": "loads a fresh instance",
                "hidden_state": f"zeroes its hidden state ({states})",
                "none": "nothing to clear (no memory)"}[self.reset_mode]
        if self.hidden and self.reset_mode != "hidden_state":
            text += f"; zeroes its hidden state ({states})"
        return text

    def reset(self) -> None:
        """Clear the network's memory (see the module docstring)."""
        if self.reset_mode == "method":
            with self.torch.no_grad():
                getattr(self.module, self.recurrent.method)()
        elif self.reset_mode == "reload":
            if self.format == "torchscript":
                self.module = self._load_module()
        if self.hidden:
            if self.format == "torchscript":
                self.states = [self.torch.zeros(*shape) for shape in self.shapes]
            else:
                self.states = [np.zeros(shape, np.float32) for shape in self.shapes]

    def batch_candidates(self, rows: int, input_size: int) -> list:
        """Ways to call this network for ``rows`` lock-step trials at once, the likeliest first.

        Declared hidden states get a batch axis (the second of a 3-D state, as in PyTorch's
        (layers, batch, hidden), else the first axis of size 1); memory a TorchScript module
        keeps in buffers (the buffers a call changes) is resized on a fresh copy of the
        module; a network without memory takes the rows as they are. Each way is checked
        before use (:func:`sawbench.sim.batching.check_batched`).
        """
        from .batched import RunnerBatch

        if self.hidden:
            return [lambda axes=axes: RunnerBatch(self, rows, state_axes=axes)
                    for axes in _axis_choices([list(shape) for shape in self.shapes])]
        if self.format != "torchscript":
            return [lambda: RunnerBatch(self, rows)]
        fresh = self._load_module()
        memory = self._memory_buffers(fresh, input_size)
        if not memory:
            return [lambda: RunnerBatch(self, rows, module=fresh)]
        names = [name for name, _ in memory]
        return [lambda axes=axes: RunnerBatch(self, rows, module=self._load_module(), buffers=list(zip(names, axes)))
                for axes in _axis_choices([list(shape) for _, shape in memory])]

    def _memory_buffers(self, module, size: int) -> list[tuple[str, tuple]]:
        """(name, shape) of the buffers of ``module`` that a call on ``size`` inputs changes (its memory)."""
        torch = self.torch
        before = {name: buf.clone() for name, buf in module.named_buffers()}
        if not before:
            return []
        with torch.no_grad():
            module(torch.from_numpy(np.random.default_rng(0).normal(0, 0.5, (1, size)).astype(np.float32)))
        return [(name, tuple(buf.shape)) for name, buf in module.named_buffers()
                if not torch.equal(buf, before[name])]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = obs.astype(np.float32)[None, :]
        k = len(self.hidden)
        if self.format == "torchscript":
            with self.torch.no_grad():
                y = self.module(self.torch.from_numpy(x), *self.states)
            if k:
                if not isinstance(y, (tuple, list)) or len(y) != k + 1:
                    raise ValidationError(f"{self.path}: with {k} hidden state(s) the module must return "
                                          f"(action, {', '.join(h.output for h in self.hidden)})")
                self.states = list(y[1:])
            if isinstance(y, (tuple, list)):
                y = y[0]
            return y.numpy().reshape(-1).astype(np.float64)
        feed = {self.input_name: x, **{h.input: s for h, s in zip(self.hidden, self.states)}}
        out = self.session.run(self.output_names, feed)
        if k:
            self.states = [np.asarray(o, np.float32) for o in out[1:]]
        return np.asarray(out[0]).reshape(-1).astype(np.float64)
