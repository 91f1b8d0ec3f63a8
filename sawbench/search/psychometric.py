"""The psychometric model of a push boundary and the grids the search works on.

Per controller, direction and push duration, the probability of standing through a push of
force F is a falling logistic curve with a fixed lapse rate lambda:

    P(success | F) = lambda + (1 - 2 lambda) * (1 - logistic((F - F50) / s))

so it runs from 1 - lambda for weak pushes to lambda for strong ones. F50 is where the
core curve (the logistic, without lapses) crosses 50 %, s its spread in newtons. The
lapse keeps one unexpected outcome (a fall at a weak push, a stand at a strong one) from
ruling out every boundary on the far side of it.

The force at which the core curve gives success probability p is F50 + s * logit(1 - p),
for example F90 = F50 - s * ln 9. Impulses are forces times the push duration.
"""
from __future__ import annotations

import math

import numpy as np

#: Points of the F50 grid (uniform prior over the search range).
F50_POINTS = 91
#: Points of the spread grid (log-uniform prior).
SPREAD_POINTS = 16
#: Smallest spread, as a fraction of the force step (a curve steeper than the step is a step).
SPREAD_MIN_STEPS = 0.25
#: Largest spread, as a fraction of the width of the search range.
SPREAD_MAX_WIDTH = 0.25


def success_probability(force_n, f50_n, spread_n, lapse: float):
    """P(success | F) of the model; broadcasts over numpy arrays."""
    z = (np.asarray(force_n, float) - f50_n) / spread_n
    # 1 - logistic(z) = logistic(-z), written so large |z| neither overflows nor loses precision.
    core = np.exp(-np.logaddexp(0.0, z))
    return lapse + (1.0 - 2.0 * lapse) * core


def quantile_offset(p: float) -> float:
    """z such that the core curve has success probability ``p`` at F50 + z * s."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"success probability {p} must lie strictly between 0 and 1")
    return math.log((1.0 - p) / p)


def stimulus_grid(force_range_n: tuple[float, float], step_n: float) -> np.ndarray:
    """Forces the search may choose: low, low + step, ..., and the high end itself."""
    lo, hi = force_range_n
    n = int(math.floor((hi - lo) / step_n + 1e-9))
    grid = lo + step_n * np.arange(n + 1)
    if hi - grid[-1] > 1e-6:
        grid = np.append(grid, hi)
    return np.round(grid, 9)


def f50_grid(force_range_n: tuple[float, float]) -> np.ndarray:
    """Candidate F50 values: evenly spaced over the search range, ends included."""
    lo, hi = force_range_n
    return np.linspace(lo, hi, F50_POINTS)


def spread_grid(force_range_n: tuple[float, float], step_n: float) -> np.ndarray:
    """Candidate spreads s (N): log-spaced from a quarter step to a quarter of the range width."""
    lo, hi = force_range_n
    smallest = SPREAD_MIN_STEPS * step_n
    largest = max(SPREAD_MAX_WIDTH * (hi - lo), 4.0 * smallest)
    return np.geomspace(smallest, largest, SPREAD_POINTS)
