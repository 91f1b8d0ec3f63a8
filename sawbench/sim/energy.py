"""The simulated energy of a walk: the motors' work summed physics step by physics step.

In simulation the torque of each physics step is known exactly, and so is the joint
velocity it produced: MuJoCo's integrators (semi-implicit Euler, ``implicitfast``) move a
joint by ``dt·ω_{k+1}`` in step ``k``, ``ω_{k+1}`` being the velocity after the step. The
work the drive torque ``τ_k`` does in that step is therefore ``τ_k·ω_{k+1}·dt``, and the
walk's work is the sum over the steps of the window (walk command to stand command):

- ``positive_per_joint``: Σ_j Σ_k max(0, τ_jk·ω_j,k+1)·dt (the paper's, the default);
- ``net``: Σ_j Σ_k τ_jk·ω_j,k+1·dt;
- ``absolute``: Σ_j Σ_k |τ_jk·ω_j,k+1|·dt.

This is what an independent loop adding up every step gives (to rounding: the sums are
``math.fsum``), where integrating the same samples as a hardware log (power linear between
samples, :mod:`sawbench.logs.work`) comes out a little low (0.6 % on a 2 ms biped).
The trial's trace keeps one row per physics step of the window with the step's torque and
the velocity after it, in float64, so :func:`trace_step_energy` of the trace file gives
the record's ``positive_work_j``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ValidationError
from ..logs.work import WORK_DEFINITIONS


@dataclass(frozen=True)
class StepEnergy:
    """The work over a window, summed per physics step."""

    work_j: float
    definition: str
    window_s: tuple[float, float]
    steps: int                   # physics steps in the window
    per_motor_j: tuple[float, ...]


def step_energy(time_s: np.ndarray, torque_nm: np.ndarray, velocity_rad_s: np.ndarray, dt: float,
                window_s: tuple[float, float], definition: str = "positive_per_joint") -> StepEnergy:
    """The work of the steps that end in ``(start, end]`` of ``window_s``.

    ``time_s`` (n,) are the ends of the steps (a trace's rows), ``torque_nm`` (n, m) each
    step's drive torque and ``velocity_rad_s`` (n, m) the velocity after it. Every step of
    the window must have its row (other rows, outside the window, may be sparse).
    """
    if definition not in WORK_DEFINITIONS:
        raise ValidationError(f"unknown work definition {definition!r}; expected one of {', '.join(WORK_DEFINITIONS)}")
    start, end = float(window_s[0]), float(window_s[1])
    first, last = int(round(start / dt)) + 1, int(round(end / dt))
    steps = np.rint(np.asarray(time_s, dtype=float) / dt).astype(np.int64)
    rows = np.flatnonzero((steps >= first) & (steps <= last))
    if len(rows) != last - first + 1 or not np.array_equal(steps[rows], np.arange(first, last + 1)):
        raise ValidationError(f"the window {start:g}-{end:g} s has {last - first + 1} physics steps but "
                              f"{len(rows)} rows of them: a per-step energy needs one row per step")
    power = np.asarray(torque_nm, dtype=float)[rows] * np.asarray(velocity_rad_s, dtype=float)[rows]
    if definition == "positive_per_joint":
        power = np.maximum(power, 0.0)
    elif definition == "absolute":
        power = np.abs(power)
    per_motor = tuple(math.fsum(power[:, j]) * dt for j in range(power.shape[1]))
    return StepEnergy(math.fsum(per_motor), definition, (start, end), len(rows), per_motor)


def trace_step_energy(trace, window_s: tuple[float, float] | None = None,
                      definition: str | None = None) -> StepEnergy:
    """:func:`step_energy` of a trace (a :class:`~sawbench.sim.trace.Trace` read from its file, or
    the :class:`~sawbench.sim.trace.TraceRecorder` of a trial); the window and the definition
    default to the trace's (``energy_window_s``, ``work_definition``)."""
    meta = trace.meta
    window = window_s if window_s is not None else meta.get("energy_window_s")
    if window is None:
        raise ValidationError("the trace has no energy window (the trial measured no energy); give window_s")
    return step_energy(trace.time_s, trace.matrix("torque_nm"), trace.matrix("velocity_rad_s"), trace.physics_dt_s,
                       (float(window[0]), float(window[1])), definition or meta.get("work_definition", "positive_per_joint"))
