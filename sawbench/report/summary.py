"""``summary.json``: the versioned, documented output contract (docs/summary-json.md).

Scripts read this file, so its names only change with ``SCHEMA_VERSION``. Numbers are
written unrounded; NaN (undefined: no trials, std of one trial, no fit) is ``null``.
"""
from __future__ import annotations

import json
import math
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from sawbench.report import stats, tolerance

SCHEMA = "sawbench.summary"
SCHEMA_VERSION = 1

#: The contract's row fields per table; extra columns of the metric tables follow them.
CONTRACT_FIELDS = {
    "push": ["controller", "source", "direction", "force_n", "duration_ms", "impulse_ns", "trials",
             "successes", "success_rate", "ci_low", "ci_high"],
    "impulse_tolerance": ["controller", "source", "direction", "duration_ms", "impulse_ns_50", "ci_low",
                          "ci_high", "impulse_ns_90", "status"],
    "rotation": ["controller", "source", "omega_rad_s", "duration_s", "trials", "angle_error_deg_mean_abs",
                 "angle_error_deg_std", "angle_error_deg_bias", "drift_m_mean", "drift_m_std"],
    "velocity": ["controller", "source", "commanded_m_s", "duration_s", "trials", "distance_m_mean",
                 "distance_m_std", "velocity_m_s_mean", "ratio_to_commanded"],
    "energy": ["controller", "source", "trials", "positive_work_j_mean", "energy_j_per_m_mean",
               "energy_j_per_m_std"],
    "comparisons": ["kind", "metric", "condition", "controller_a", "source_a", "controller_b", "source_b",
                    "statistic_name", "statistic", "p_value", "test"],
}

METHODS = {
    "success": "successes / trials run (status done); trials not run because of the stop rule, pending, "
               "aborted and invalid trials are excluded and counted separately. With a stop rule the number "
               "of trials depends on the outcomes (sequential sampling); intervals and tests treat it as "
               "fixed, so conditions truncated by the stop rule are less certain than they look",
    "success_interval": f"{stats.WILSON}, 95%",
    "impulse_tolerance": tolerance.METHOD,
    "std": "sample standard deviation (ddof=1); null with fewer than 2 trials",
    "rotation": "angular error = actual - commanded rotation (deg); mean and std of |error|, bias = mean "
                "signed error x sign(omega) (positive = turned too far); drift = furthest foot outside the start circle (m)",
    "velocity": "velocity = distance / commanded duration per trial, then mean; ratio = mean velocity / "
                "commanded speed",
    "energy": "J/m = positive work / distance per trial (distance > 0), then mean and std; cost of "
              "transport = W / (m g d) with g = 9.80665 m/s^2 where the robot mass is known",
    "comparisons": f"{stats.FISHER} on success per condition and pooled over shared conditions; "
                   f"{stats.WELCH} or {stats.MANN_WHITNEY} on per-trial values (named per row); "
                   "p_value_holm = Holm-adjusted over the rows of the same kind",
    "sim_vs_hardware": "difference = hardware - sim; flagged when p < 0.05 or |difference| / |hardware| "
                       ">= 0.10",
}


def jsonable(value):
    """Convert numpy/pandas scalars to JSON types; NaN/NA/inf become None."""
    if value is None or value is pd.NA or value is pd.NaT:
        return None
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, (pd.Timestamp, datetime)):
        return value.isoformat()
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, set, np.ndarray)):
        return [jsonable(v) for v in value]
    return value


def table_rows(name: str, table: pd.DataFrame) -> list[dict]:
    """Rows of one metric table as dicts, contract fields first, NaN as None."""
    first = [c for c in CONTRACT_FIELDS.get(name, []) if c in table.columns]
    cols = first + [c for c in table.columns if c not in first]
    return [{c: jsonable(v) for c, v in zip(cols, row)} for row in table[cols].itertuples(index=False)]


def build_summary(tables: dict[str, pd.DataFrame], campaigns: list[dict], warnings: pd.DataFrame,
                  sawbench_version: str, generated_at: datetime | None = None) -> dict:
    """Assemble the summary document from the metric tables and campaign headers."""
    doc = {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "sawbench_version": sawbench_version,
        "generated_at": (generated_at or datetime.now(timezone.utc)).isoformat(),
        "campaigns": jsonable(campaigns),
        "methods": METHODS,
    }
    for name in ("push", "impulse_tolerance", "rotation", "velocity", "energy", "comparisons", "sim_vs_hardware"):
        doc[name] = table_rows(name, tables.get(name, pd.DataFrame()))
    doc["warnings"] = table_rows("warnings", warnings)
    return doc


def write_summary(doc: dict, path: Path) -> Path:
    """Write ``doc`` as strict JSON (no NaN literals)."""
    path.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return path
