"""What a search has found: posterior summaries of the boundary.

The posterior lives on the (F50, s) grid. The impulse at success probability p is
J_p = (F50 + s * logit(1 - p)) * duration, a function of the grid point, so its posterior
is the grid's posterior mass carried to those values. Point estimates are posterior
medians, intervals equal-tailed 95 % credible intervals; both read off the posterior's
cumulative distribution, interpolated linearly between the grid values (each value's
mass centred on it).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Optional

import numpy as np

from .psychometric import quantile_offset

#: Probability inside a credible interval.
CREDIBLE = 0.95


def weighted_quantiles(values, weights, qs) -> np.ndarray:
    """Quantiles ``qs`` of the discrete distribution putting ``weights`` on ``values``.

    Equal values pool their weights; values of weight 0 are dropped. The cumulative distribution is taken as reaching the
    middle of each value's weight at that value and is interpolated linearly in between (clamped at the smallest and
    largest value).
    """
    v, where = np.unique(np.asarray(values, float).ravel(), return_inverse=True)  # equal values pool their weight
    w = np.bincount(where.ravel(), weights=np.asarray(weights, float).ravel(), minlength=len(v))
    keep = w > 0  # a value without weight is not part of the distribution
    v, w = v[keep], w[keep] / w[keep].sum()
    centres = np.cumsum(w) - 0.5 * w
    return np.interp(np.asarray(qs, float), centres, v)


@dataclass(frozen=True)
class TargetEstimate:
    """The impulse at one success probability, with its credible interval (N·s)."""

    probability: float
    impulse_ns: float
    low_ns: float
    high_ns: float


@dataclass(frozen=True)
class SearchEstimate:
    """The boundary a search has found, for one direction x duration.

    ``ci_low_ns``/``ci_high_ns`` bound J50 and ``ci90_low_ns``/``ci90_high_ns`` bound J90
    (95 % credible intervals). ``at_range_end`` is ``"low"`` or ``"high"`` when the J50
    interval reaches that end of the search range: the boundary may lie beyond it, and the
    interval is then bounded by the range, not by the data.
    """

    f50_n: float
    j50_ns: float
    ci_low_ns: float
    ci_high_ns: float
    j90_ns: float
    ci90_low_ns: float
    ci90_high_ns: float
    trials: int
    successes: int
    stopped: Optional[str]
    method: str
    duration_ms: float = float("nan")
    force_range_n: tuple[float, float] = (float("nan"), float("nan"))
    at_range_end: Optional[str] = None
    targets: tuple[TargetEstimate, ...] = field(default_factory=tuple)

    @property
    def ci_width_ns(self) -> float:
        """Width of the J50 credible interval (N·s)."""
        return self.ci_high_ns - self.ci_low_ns

    def to_dict(self) -> dict:
        """Plain JSON-ready values: every field, ``force_range_n`` as a list, ``targets`` as dicts."""
        out = asdict(self)
        out["force_range_n"] = list(self.force_range_n)
        out["targets"] = [asdict(t) for t in self.targets]
        return out


def target_estimate(posterior: np.ndarray, f50_n: np.ndarray, spread_n: np.ndarray,
                    duration_s: float, p: float) -> TargetEstimate:
    """Posterior median and credible interval of J_p from the posterior on the (F50, s) grid."""
    forces = f50_n[:, None] + quantile_offset(p) * spread_n[None, :]
    impulses = np.maximum(forces, 0.0) * duration_s  # an impulse is never negative
    tail = (1.0 - CREDIBLE) / 2.0
    low, mid, high = weighted_quantiles(impulses, posterior, [tail, 0.5, 1.0 - tail])
    return TargetEstimate(float(p), float(mid), float(low), float(high))


def range_end(low_ns: float, high_ns: float, f50_n: np.ndarray, duration_s: float) -> Optional[str]:
    """``"low"``/``"high"`` when a J50 interval reaches within one F50 grid step of that end."""
    step = (f50_n[-1] - f50_n[0]) / max(len(f50_n) - 1, 1)
    if high_ns >= (f50_n[-1] - step) * duration_s - 1e-12:
        return "high"
    if low_ns <= (f50_n[0] + step) * duration_s + 1e-12:
        return "low"
    return None
