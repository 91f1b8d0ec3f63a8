"""Mechanical work of the motors from sampled torque and velocity (paper Metric 5).

The paper defines the work of a walk as W = ∫ τ·ω dt. Per motor j the power is
p_j = τ_j·ω_j; between two samples it is taken as linear in time (the trapezoid rule on
the actual timestamps, so irregular sampling needs no resampling). Three definitions:

- ``positive_per_joint`` (default): Σ_j ∫ max(p_j, 0) dt. Energy a motor spends is not
  paid back by another motor braking, nor by the same motor braking later.
- ``net``: Σ_j ∫ p_j dt (can be negative).
- ``absolute``: Σ_j ∫ |p_j| dt.

Clipping the samples at zero and then applying the trapezoid rule would be wrong on
every interval where the power changes sign: the straight line between a positive and a
negative sample crosses zero inside the interval. Here each such interval is split at
its zero crossing and the clipped piecewise-linear power is integrated exactly, so the
three definitions are consistent: absolute = 2·positive − net, on any sampling.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal

import numpy as np

from ..errors import ValidationError

WorkDefinition = Literal["positive_per_joint", "net", "absolute"]
WORK_DEFINITIONS: tuple[str, ...] = ("positive_per_joint", "net", "absolute")

# Rows per block: bounds the temporaries to a few MB whatever the log's length.
_BLOCK_ROWS = 1 << 15


def _check_definition(definition: str) -> None:
    if definition not in WORK_DEFINITIONS:
        raise ValidationError(f"unknown work definition {definition!r}; expected one of {', '.join(WORK_DEFINITIONS)}")


def _as_matrix(name: str, values: np.ndarray, n: int) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] != n:
        raise ValidationError(f"{name}: expected shape ({n}, motors) to match time_s, got {np.shape(values)}")
    return arr


def _check_time(time_s: np.ndarray) -> np.ndarray:
    t = np.asarray(time_s, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValidationError(f"time_s: expected a 1-D array of at least 2 samples, got shape {np.shape(time_s)}")
    if not np.all(np.isfinite(t)):
        row = int(np.flatnonzero(~np.isfinite(t))[0])
        raise ValidationError(f"time_s: non-finite value at row {row}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        row = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise ValidationError(f"time_s: not strictly increasing at row {row} ({t[row - 1]:g} s then {t[row]:g} s)")
    return t


def _window_rows(t: np.ndarray, window_s: tuple[float, float] | None) -> tuple[float, float, int, int]:
    """(start, end, i0, i1): the window and the samples t[i0:i1] that lie inside it."""
    if window_s is None:
        return float(t[0]), float(t[-1]), 0, t.size
    start, end = float(window_s[0]), float(window_s[1])
    if not (math.isfinite(start) and math.isfinite(end)):
        raise ValidationError(f"window ({start}, {end}): expected finite numbers of seconds")
    if not end > start:
        raise ValidationError(f"empty window: end {end:g} s is not after start {start:g} s")
    if start < t[0] or end > t[-1]:
        raise ValidationError(
            f"window [{start:g}, {end:g}] s lies outside the log's time span [{t[0]:g}, {t[-1]:g}] s")
    return start, end, int(np.searchsorted(t, start, side="left")), int(np.searchsorted(t, end, side="right"))


def _block_work(dt: np.ndarray, p0: np.ndarray, p1: np.ndarray, definition: str) -> np.ndarray:
    """Exact integral per column of the linear power between p0 and p1 over dt."""
    half_dt = 0.5 * dt[:, None]
    if definition == "net":
        return np.sum(half_dt * (p0 + p1), axis=0)
    opposite = (p0 * p1) < 0
    # On a sign change the line crosses zero at a fraction |p0|/(|p0|+|p1|) of dt: each
    # side is a triangle, so the positive part is p+²/(|p0|+|p1|)·dt/2, likewise |p|.
    denom = np.where(opposite, np.abs(p0) + np.abs(p1), 1.0)
    if definition == "positive_per_joint":
        q0, q1 = np.maximum(p0, 0.0), np.maximum(p1, 0.0)
        area = np.where(opposite, (q0 * q0 + q1 * q1) / denom, q0 + q1)
    else:  # absolute
        area = np.where(opposite, (p0 * p0 + p1 * p1) / denom, np.abs(p0 + p1))
    return np.sum(half_dt * area, axis=0)


def _finite_rows(p: np.ndarray, lo: int, t: np.ndarray) -> np.ndarray:
    if not np.all(np.isfinite(p)):
        row, col = (int(x[0]) for x in np.nonzero(~np.isfinite(p)))
        raise ValidationError(f"power: non-finite value at row {lo + row}, motor column {col} "
                              f"(t = {t[lo + row]:g} s)")
    return p


def _integrate(t: np.ndarray, rows: Callable[[int, int], np.ndarray], m: int, definition: str,
               window_s: tuple[float, float] | None) -> np.ndarray:
    """Per-column work of the piecewise-linear power whose rows lo:hi are ``rows(lo, hi)``.

    Power is computed block by block (never the whole log at once) and only for the rows
    the window needs; window ends between samples are interpolated linearly.
    """
    _check_definition(definition)
    start, end, i0, i1 = _window_rows(t, window_s)
    sums: list[np.ndarray] = []

    def at(time: float) -> np.ndarray:
        # Linear interpolation of the power at a time strictly between two samples.
        k = int(np.searchsorted(t, time, side="right"))
        pair = _finite_rows(rows(k - 1, k + 1), k - 1, t)
        frac = (time - t[k - 1]) / (t[k] - t[k - 1])
        return pair[0] + frac * (pair[1] - pair[0])

    if i1 - i0 == 0:  # no sample inside: one straight piece from end to end
        sums.append(_block_work(np.array([end - start]), at(start)[None, :], at(end)[None, :], definition))
    else:
        if start < t[i0]:
            p_first = _finite_rows(rows(i0, i0 + 1), i0, t)
            sums.append(_block_work(np.array([t[i0] - start]), at(start)[None, :], p_first, definition))
        for lo in range(i0, i1 - 1, _BLOCK_ROWS):
            hi = min(lo + _BLOCK_ROWS, i1 - 1)
            p = _finite_rows(rows(lo, hi + 1), lo, t)
            sums.append(_block_work(np.diff(t[lo:hi + 1]), p[:-1], p[1:], definition))
        if t[i1 - 1] < end:
            p_last = _finite_rows(rows(i1 - 1, i1), i1 - 1, t)
            sums.append(_block_work(np.array([end - t[i1 - 1]]), p_last, at(end)[None, :], definition))
    if not sums:
        return np.zeros(m)
    stacked = np.vstack(sums)
    # fsum over the block sums keeps long logs from losing digits to round-off.
    return np.array([math.fsum(stacked[:, j]) for j in range(m)])


def work_from_power(time_s: np.ndarray, power_w: np.ndarray, definition: WorkDefinition = "positive_per_joint",
                    window_s: tuple[float, float] | None = None) -> np.ndarray:
    """Per-motor work in J from per-motor power samples ``power_w`` of shape (n, m).

    The power is linear between samples; ``window_s`` (start, end) in the log's time
    limits the integral (ends may fall between samples). See the module docstring for
    the definitions.
    """
    t = _check_time(time_s)
    p = _as_matrix("power_w", power_w, t.size)
    return _integrate(t, lambda lo, hi: p[lo:hi], p.shape[1], definition, window_s)


def per_joint_work(time_s: np.ndarray, torque_nm: np.ndarray, velocity_rad_s: np.ndarray,
                   definition: WorkDefinition = "positive_per_joint",
                   window_s: tuple[float, float] | None = None) -> np.ndarray:
    """Per-motor work in J of torque (n, m) N·m and velocity (n, m) rad/s sampled at ``time_s`` (n,).

    The power τ_j·ω_j is formed per sample, then integrated as in :func:`work_from_power`.
    """
    t = _check_time(time_s)
    tau = _as_matrix("torque_nm", torque_nm, t.size)
    omega = _as_matrix("velocity_rad_s", velocity_rad_s, t.size)
    if tau.shape != omega.shape:
        raise ValidationError(f"torque_nm has shape {tau.shape} but velocity_rad_s has shape {omega.shape}")
    return _integrate(t, lambda lo, hi: tau[lo:hi] * omega[lo:hi], tau.shape[1], definition, window_s)


def integrate_work(time_s: np.ndarray, torque_nm: np.ndarray, velocity_rad_s: np.ndarray,
                   definition: WorkDefinition = "positive_per_joint",
                   window_s: tuple[float, float] | None = None) -> float:
    """Total work in J over all motors (the sum of :func:`per_joint_work`)."""
    return math.fsum(per_joint_work(time_s, torque_nm, velocity_rad_s, definition, window_s))
