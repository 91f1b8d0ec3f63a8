"""Claims under family-wise control: which rows are findings, at which level their interval is stated.

The rows of one kind (controller pairs; separately, hardware against simulation) that are
in the Holm family (:class:`sawbench.report.metrics.registry.Family`) and testable form
one family. Holm's step-down adjustment over it gives each row its adjusted p-value; a
row is a **finding** (``claim`` ``finding``, ``better`` set) only when that is below
``ALPHA``. A row significant only before the adjustment is **suggestive**, never a finding;
the rest are ``no_difference``, and rows that could not be tested ``cannot_tell`` (or
``identical`` when both sides gave the same outcomes). Rows outside the family are at most
suggestive.

Each row's interval is stated at the level its decision was made at: with p the row's
p-value and a its Holm-adjusted p-value before the cap at 1, the row's multiplier is
c = a / p and its level 1 - ``ALPHA`` / c (99.6 % for the first of 13 rows). Because each
analysis' interval inverts its own test, the interval excludes "no difference" exactly when
the Holm-adjusted p is below ``ALPHA``: the interval and the claim never disagree. Rows outside
the family are stated at 95 %. The smallest effect the design could detect with 80 %
power is given at the same level.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

ALPHA = 0.05
CLAIMS = ("finding", "suggestive", "no_difference", "cannot_tell", "identical")


def holm_levels(p_values: Sequence[float], alpha: float = ALPHA) -> tuple[np.ndarray, np.ndarray]:
    """Holm-adjusted p-values (capped at 1) and each row's interval level 1 - alpha / c.

    NaN p-values are not in the family and get NaN for both.
    """
    p = np.asarray(p_values, dtype=float)
    adjusted = np.full_like(p, np.nan)
    levels = np.full_like(p, np.nan)
    ok = np.flatnonzero(~np.isnan(p))
    m = ok.size
    order = ok[np.argsort(p[ok], kind="stable")]
    running = 0.0
    for rank, idx in enumerate(order):
        running = max(running, (m - rank) * p[idx])
        adjusted[idx] = min(1.0, running)
        multiplier = running / p[idx] if p[idx] > 0 else float(m - rank)
        levels[idx] = 1.0 - alpha / max(multiplier, 1.0)
    return adjusted, levels


def claim_of(testable: bool, identical: bool, in_family: bool, p: float, p_holm: float,
             alpha: float = ALPHA) -> str:
    """The claim a row makes (see the module docstring)."""
    if not testable or math.isnan(p):
        return "identical" if identical else "cannot_tell"
    if in_family and not math.isnan(p_holm) and p_holm < alpha:
        return "finding"
    if p < alpha:
        return "suggestive"
    return "identical" if identical else "no_difference"


__all__ = ["ALPHA", "CLAIMS", "claim_of", "holm_levels"]
