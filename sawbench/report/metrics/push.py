"""Metric 1: standing fall percentage, as success rate per push condition.

A trial succeeds when the robot did not fall. Only trials that were run (status
``done``) count; trials the stop rule skipped (``not_run``) are excluded from the rate
and reported in their own column, as are pending and aborted/invalid trials. A push of an
adaptive search counts at the force it was run with; its slots that never ran (no force) are
not in this table.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from sawbench.report.metrics.frame import RUN, prepare, status_counts
from sawbench.report.stats.core import CONFIDENCE, wilson_interval
from sawbench.trials.trial import TestName, impulse_ns

PUSH_KEYS = ["controller", "source", "direction", "force_n", "duration_ms"]
PUSH_COLUMNS = PUSH_KEYS + [
    "impulse_ns", "trials", "successes", "success_rate", "ci_low", "ci_high",
    "planned", "not_run", "pending", "excluded",
]


def push_success(records: pd.DataFrame, confidence: float = CONFIDENCE) -> pd.DataFrame:
    """Success rate with a Wilson interval per controller x source x direction x force x duration.

    Columns: the keys, ``impulse_ns`` (F*dt), ``trials`` (run), ``successes``,
    ``success_rate`` (NaN when nothing was run), ``ci_low``/``ci_high``, and the
    ``planned``, ``not_run`` (stop rule), ``pending`` and ``excluded`` counts.
    A done trial without a ``fell`` value cannot be scored and counts as excluded.
    """
    df = prepare(records, TestName.PUSH)[PUSH_KEYS + ["status", "fell", "search_step"]]  # (filters copy fewer columns)
    # slots of an adaptive search that never ran have no force: no condition to count them in
    unplaced = df["search_step"].notna() & df["force_n"].isna()
    if unplaced.any():  # (a copy of every push row only when there is something to drop)
        df = df[~unplaced]
    if df.empty:
        return pd.DataFrame(columns=PUSH_COLUMNS)
    unscored = (df["status"] == RUN) & df["fell"].isna()
    df.loc[unscored, "status"] = "invalid"
    counts = status_counts(df, PUSH_KEYS)
    run = df[df["status"] == RUN]
    succ = (~run["fell"].astype(bool)).astype(int).groupby(
        [run[k] for k in PUSH_KEYS], dropna=False).sum().rename("successes").reset_index()
    out = counts.merge(succ, on=PUSH_KEYS, how="left")
    out["successes"] = out["successes"].fillna(0).astype(int)
    out["trials"] = out.pop("run").astype(int)
    out["impulse_ns"] = impulse_ns(out["force_n"], out["duration_ms"])
    with np.errstate(invalid="ignore", divide="ignore"):
        out["success_rate"] = np.where(out["trials"] > 0, out["successes"] / out["trials"], np.nan)
    out["ci_low"], out["ci_high"] = wilson_interval(out["successes"], out["trials"], confidence)
    return out[PUSH_COLUMNS].sort_values(PUSH_KEYS, ignore_index=True)


def pooled_push(push: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """Sum ``push_success`` rows over everything but ``keys`` (e.g. per direction)."""
    if push.empty:
        return pd.DataFrame(columns=keys + ["trials", "successes", "success_rate", "ci_low", "ci_high"])
    g = push.groupby(keys, sort=True)[["trials", "successes", "not_run", "pending", "excluded"]].sum()
    g = g.reset_index()
    with np.errstate(invalid="ignore", divide="ignore"):
        g["success_rate"] = np.where(g["trials"] > 0, g["successes"] / g["trials"], np.nan)
    g["ci_low"], g["ci_high"] = wilson_interval(g["successes"], g["trials"])
    return g
