"""Impulse tolerance: the impulse (N*s) a controller withstands with 50 % and 90 % success.

Method (named ``METHOD`` in ``summary.json``): a binomial logistic regression of success
on impulse, logit P(success) = b0 + b1 * J, fitted by maximum likelihood (Newton-Raphson
on the grouped binomial likelihood). The impulse at success probability p is
J_p = (logit(p) - b0) / b1, and its 95 % confidence interval is Fieller's interval for
that ratio, computed from the inverse observed information. Fieller's interval can be
unbounded when the slope is not clearly away from zero; then no interval is given.

Where the data cannot support a fit the row says so in ``status`` instead of
extrapolating: ``no_trials``, ``no_failures`` / ``no_successes`` (with the tested range),
``too_few_levels`` (fewer than three distinct impulses), ``separated`` (some impulse
splits all successes from all failures, so no finite maximum-likelihood estimate exists;
the bracketing impulses are given), ``slope_not_negative`` (success does not fall with
impulse), ``above_tested_range`` / ``below_tested_range`` (the fitted J50 lies beyond the
tested impulses: the bound is ``bracket_low_ns`` / ``bracket_high_ns``, and no J50 is
given). A fitted J90 outside the tested impulses is not given either (``note`` says where
it lies); ``extrapolated_50`` / ``extrapolated_90`` mark the fits that were withheld so.
No impulse tolerance is ever a number outside the impulses tested. The verdict takes each
side's status from this table (:func:`sawbench.report.verdict.pushmodel.side_of`), so the
two agree on every side.

Conditions found by adaptive search in simulation (a protocol's ``search:`` section) take,
per direction and duration, the search's posterior instead (``method`` says so, and
``search_stopped`` why the search ended): :mod:`sawbench.report.metrics.search_tolerance`. Without
the protocols (``searches``) their rows are logistic fits like any other.

A weak fit can put J_p below zero: then J_p is not given (NaN, with ``note``). A Fieller
lower bound below zero is clipped to 0 (the interval intersected with the impulses that
exist, which keeps its coverage) and ``note`` says so.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np
import pandas as pd

from sawbench.report.metrics.frame import RUN, prepare
from sawbench.report.stats.core import CONFIDENCE
from sawbench.report.stats.logistic import fieller_interval, fit_logistic, impulse_at
from sawbench.trials.trial import TestName

METHOD = "logistic regression (maximum likelihood, Newton-Raphson); Fieller 95% interval"
MIN_LEVELS = 3
TOLERANCE_COLUMNS = [
    "controller", "source", "direction", "duration_ms", "impulse_ns_50", "ci_low", "ci_high",
    "impulse_ns_90", "ci90_low", "ci90_high", "status", "levels", "trials", "successes",
    "impulse_min_ns", "impulse_max_ns", "bracket_low_ns", "bracket_high_ns",
    "extrapolated_50", "extrapolated_90", "intercept", "slope_per_ns", "method", "note", "search_stopped",
]


def _level_groups(run: pd.DataFrame, keys: list[str]) -> dict:
    """Trials and successes per impulse (columns impulse_ns, trials, successes) of every group of ``keys``.

    One group-by for all groups, sorted by key and impulse. With three keys: ``{(controller, source, direction): levels}``; with a fourth (the duration):
    ``{(controller, source, direction): {duration: levels}}``.
    """
    g = run.groupby(keys + ["level"], sort=True)["ok"].agg(["size", "sum"])
    if g.empty:
        return {}
    idx = g.index
    codes = [idx.get_level_values(i) for i in range(len(keys))]
    impulse = idx.get_level_values(len(keys)).to_numpy(float)
    size, succ = g["size"].to_numpy(), g["sum"].to_numpy()
    new = np.zeros(len(g), bool)
    new[0] = True
    for c in codes:
        arr = c.to_numpy(object)
        new[1:] |= arr[1:] != arr[:-1]
    starts = np.append(np.flatnonzero(new), len(g))
    out: dict = {}
    for lo, hi in zip(starts[:-1], starts[1:]):
        levels = pd.DataFrame({"impulse_ns": impulse[lo:hi], "trials": size[lo:hi], "successes": succ[lo:hi]})
        key = tuple(c[lo] for c in codes)
        if len(keys) == 3:
            out[key] = levels
        else:
            out.setdefault(key[:3], {})[key[3]] = levels
    return out


def tolerance_from_levels(levels: pd.DataFrame, confidence: float = CONFIDENCE) -> dict:
    """Impulse tolerance from grouped data (columns impulse_ns, trials, successes)."""
    return tolerance_from_arrays(levels["impulse_ns"].to_numpy(float), levels["trials"].to_numpy(float),
                                 levels["successes"].to_numpy(float), confidence)


def tolerance_from_arrays(x: np.ndarray, n: np.ndarray, k: np.ndarray, confidence: float = CONFIDENCE) -> dict:
    """:func:`tolerance_from_levels` of impulses ``x`` (one per level), trials ``n`` and successes ``k``."""
    nan = math.nan
    row = dict(impulse_ns_50=nan, ci_low=nan, ci_high=nan, impulse_ns_90=nan, ci90_low=nan,
               ci90_high=nan, levels=len(x), trials=int(n.sum()), successes=int(k.sum()), impulse_min_ns=nan,
               impulse_max_ns=nan, bracket_low_ns=nan, bracket_high_ns=nan, extrapolated_50=False,
               extrapolated_90=False, intercept=nan, slope_per_ns=nan, method=METHOD, note="")
    if row["trials"] == 0:
        return {**row, "status": "no_trials"}
    row["impulse_min_ns"], row["impulse_max_ns"] = float(x.min()), float(x.max())
    if row["successes"] == row["trials"]:
        # Withstood everything tested: the tolerance is at least the largest impulse.
        return {**row, "status": "no_failures", "bracket_low_ns": float(x.max())}
    if row["successes"] == 0:
        return {**row, "status": "no_successes", "bracket_high_ns": float(x.min())}
    if len(x) < MIN_LEVELS:
        return {**row, "status": "too_few_levels"}
    succ_x, fail_x = x[k > 0], x[k < n]
    if succ_x.max() <= fail_x.min():
        return {**row, "status": "separated", "bracket_low_ns": float(succ_x.max()),
                "bracket_high_ns": float(fail_x.min())}
    if fail_x.max() <= succ_x.min():
        return {**row, "status": "slope_not_negative"}
    try:
        b0, b1, cov = fit_logistic(x, n, k)
    except (ArithmeticError, np.linalg.LinAlgError):
        return {**row, "status": "fit_failed"}
    row["intercept"], row["slope_per_ns"] = b0, b1
    if b1 >= 0:
        return {**row, "status": "slope_not_negative"}
    notes = []
    rng = f"{x.min():g}-{x.max():g} N·s"
    for p, key, lo_key, hi_key, ex_key in ((0.5, "impulse_ns_50", "ci_low", "ci_high", "extrapolated_50"),
                                           (0.9, "impulse_ns_90", "ci90_low", "ci90_high", "extrapolated_90")):
        label = f"J{round(p * 100)}"
        jp = impulse_at(p, b0, b1)
        if jp <= 0:
            notes.append(f"fitted {label} is {jp:.3g} N·s, below zero: not an impulse, not given")
            row[ex_key] = True
            continue
        if jp < x.min() or jp > x.max():
            # never a point beyond the tested impulses: the status (J50) or the note (J90) says where it lies
            notes.append(f"fitted {label} lies {'above' if jp > x.max() else 'below'} the tested impulses ({rng}): "
                         "not given")
            row[ex_key] = True
            continue
        lo, hi = fieller_interval(p, b0, b1, cov, confidence)
        if lo < 0:
            notes.append(f"{label} interval lower bound {lo:.3g} N·s clipped to 0")
            lo = 0.0
        row[key], row[lo_key], row[hi_key] = jp, lo, hi
    row["note"] = "; ".join(notes)
    if math.isnan(row["impulse_ns_50"]):
        if impulse_at(0.5, b0, b1) > x.max():
            return {**row, "status": "above_tested_range", "bracket_low_ns": float(x.max())}
        return {**row, "status": "below_tested_range", "bracket_high_ns": float(x.min())}
    return {**row, "status": "ok"}


def impulse_tolerance(records: pd.DataFrame, confidence: float = CONFIDENCE,
                      searches: "Mapping[str, object] | None" = None) -> pd.DataFrame:
    """Impulse tolerance per controller x source x direction, pooled and per duration.

    Pooled rows (over all durations) have ``duration_ms`` NaN (null in JSON). Only run
    trials enter the fit. See the module docstring for the method and status values.
    ``searches``: protocols with a ``search:`` section by protocol hash
    (:func:`sawbench.report.metrics.search_tolerance.search_protocols`); the per-duration rows of
    their searched conditions give the search's posterior.
    """
    df = prepare(records, TestName.PUSH)
    table = _logistic_tolerance(df, confidence)
    if searches:
        from sawbench.report.metrics.search_tolerance import apply_search_estimates
        table = apply_search_estimates(table, df, searches)
    return table


def _logistic_tolerance(df: pd.DataFrame, confidence: float) -> pd.DataFrame:
    run = df.loc[(df["status"] == RUN) & df["fell"].notna() & df["impulse_ns"].notna(),
                 ["controller", "source", "direction", "duration_ms", "impulse_ns", "fell"]]
    # the trials and successes per impulse of every fit, counted in two group-bys (pooled over
    # durations, and per duration) instead of one per fit
    run = run.assign(ok=(~run["fell"].astype(bool)).astype(int), level=run["impulse_ns"].round(9))
    side = ["controller", "source", "direction"]
    pooled = _level_groups(run, side)
    by_duration = _level_groups(run, side + ["duration_ms"])
    rows = []
    for key, levels in pooled.items():
        rows.append({"controller": key[0], "source": key[1], "direction": key[2], "duration_ms": math.nan,
                     **tolerance_from_levels(levels, confidence)})
        for dur, sub in by_duration.get(key, {}).items():
            rows.append({"controller": key[0], "source": key[1], "direction": key[2],
                         "duration_ms": float(dur), **tolerance_from_levels(sub, confidence)})
    if not rows:
        return pd.DataFrame(columns=TOLERANCE_COLUMNS)
    out = pd.DataFrame(rows)
    out["search_stopped"] = None
    return out[TOLERANCE_COLUMNS]


def fitted_curve(row: pd.Series | dict, num: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Points of the fitted success curve over the tested impulse range (empty if no fit)."""
    if row.get("status") != "ok":
        return np.array([]), np.array([])
    xs = np.linspace(row["impulse_min_ns"], row["impulse_max_ns"], num)
    return xs, 1.0 / (1.0 + np.exp(-(row["intercept"] + row["slope_per_ns"] * xs)))
