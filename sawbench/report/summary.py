"""``summary.json``: the versioned, documented output contract (docs/summary-json.md).

Scripts read this file, so its names only change with ``SCHEMA_VERSION``. Numbers are
written unrounded; NaN (undefined: no trials, std of one trial, no fit) is ``null``, and an
infinite value (an odds ratio with a zero cell, a ratio over zero) is the string ``"inf"`` or
``"-inf"``, the same value the CSV tables and the HTML show. The ``verdict`` rows carry a
``reason`` for every undefined number they hold.
"""
from __future__ import annotations

import json
import math
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from sawbench.report.metrics import registry, tolerance
from sawbench.report.stats import core as stats
from sawbench.report.verdict import claims
from sawbench.report.verdict import compare
from sawbench.report.verdict import rows as verdict

SCHEMA = "sawbench.summary"
SCHEMA_VERSION = 3
INF, NEG_INF = "inf", "-inf"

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
                    "n_a", "n_b", "value_a", "value_b", "difference", "statistic_name", "statistic", "p_value", "test"],
    "sim_vs_hardware": ["controller", "metric", "group", "hardware", "sim", "difference", "relative_difference",
                        "n_hardware", "n_sim", "p_value", "p_value_holm", "claim", "flagged"],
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
    "comparisons": f"push success of two sides per condition and pooled per direction, {stats.FISHER}; "
                   + compare.DESCRIPTIVE_NOTE,
    "verdict": "per metric, group and pair of sides: both values and trial counts, the effect (a - b, or a / b "
               "for impulse tolerance) with its interval at the level of the row's claim (ci_level), the named "
               "test, its Holm-adjusted p over the family of one kind (one row per concept: in_family), the "
               "claim (finding only when Holm p < 0.05; suggestive when only the raw p is; no_difference; "
               "cannot_tell; identical), the better side of a finding, and the smallest effect the design could "
               "detect with 80% power (detectable)",
    "sim_vs_hardware": "the verdict's hardware-against-simulation rows; difference = hardware - sim; flagged when "
                       "the row is a finding or |difference| / |hardware| >= 0.10",
}


#: The fields of a ``verdict`` row, in order (docs/summary-json.md); defined with the rows, in verdict.py.
VERDICT_FIELDS = verdict.VERDICT_FIELDS
#: The metrics a verdict row may name (docs/summary-json.md): the ids of the metric registry.
VERDICT_METRICS = registry.METRIC_IDS
#: Verdict fields that hold numbers: each is a number, "inf"/"-inf", or null with a ``reason``.
VERDICT_NUMBERS = verdict.VERDICT_NUMBERS
VERDICT_EFFECTS = ("difference", "ratio")


def jsonable(value):
    """Convert numpy/pandas scalars to JSON types: NaN/NA become None, +-inf the strings "inf"/"-inf"."""
    if value is None or value is pd.NA or value is pd.NaT:
        return None
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isinf(v):
            return INF if v > 0 else NEG_INF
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
    if table.columns.has_duplicates:  # a column label twice: take the rows as they come
        return [{c: jsonable(v) for c, v in zip(cols, row)} for row in table[cols].itertuples(index=False)]
    values = [_column_values(table[c]) for c in cols]
    return [dict(zip(cols, row)) for row in zip(*values)]


def _column_values(col: pd.Series) -> list:
    """One column as JSON values, the same as :func:`jsonable` on each value, converted per column.

    Plain NumPy float, integer and bool columns are converted at once (``tolist`` gives the
    same Python numbers as ``float``/``int``/``bool`` of each value); other columns value by value.
    """
    dtype = col.dtype
    if not isinstance(dtype, np.dtype):
        return [jsonable(v) for v in col.tolist()]
    arr = col.to_numpy()
    if dtype.kind == "f":
        out = arr.astype(float).tolist()
        bad = ~np.isfinite(arr)
        for i in np.flatnonzero(bad):
            v = arr[i]
            out[i] = None if np.isnan(v) else (INF if v > 0 else NEG_INF)
        return out
    if dtype.kind in "iu":
        return [int(v) for v in arr.tolist()]
    if dtype.kind == "b":
        return [bool(v) for v in arr.tolist()]
    # other kinds (times, objects) value by value as the Series gives them: NumPy's tolist turns
    # datetime64[ns] into integer nanoseconds
    return [jsonable(v) for v in col.tolist()]


def _undefined(value) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def verdict_rows(rows) -> list[dict]:
    """The verdict rows as ``summary.json`` writes them: contract fields in order, JSON values.

    ``rows`` is a list of dicts (or a DataFrame) with the fields of ``VERDICT_FIELDS``.
    Infinite numbers become "inf"/"-inf"; undefined ones null. Every row gets a ``reason``
    (null when all its numbers are defined); a row that leaves a number undefined without
    saying why gets a reason naming the undefined fields, so no null is ever silent.
    """
    if isinstance(rows, pd.DataFrame):
        rows = rows.to_dict("records")
    fields = VERDICT_FIELDS
    out = []
    for row in rows or []:
        row = dict(row)
        doc = {f: jsonable(row.get(f)) for f in fields}
        doc.update({k: jsonable(v) for k, v in row.items() if k not in doc})
        missing = [f for f in VERDICT_NUMBERS if doc[f] is None]
        if missing and not doc.get("reason"):
            doc["reason"] = "undefined: " + ", ".join(missing)
        out.append(doc)
    return out


def verdict_problems(rows: list[dict]) -> list[str]:
    """Where serialised verdict rows break the documented contract (empty when they keep it).

    Each problem names the row (index, metric, group) and the field.
    """
    fields = VERDICT_FIELDS
    problems = []
    for i, row in enumerate(rows):
        where = f"verdict[{i}] ({row.get('metric')}, {row.get('group')})"
        if list(row)[: len(fields)] != fields:
            problems.append(f"{where}: fields must start with {', '.join(fields)}")
        if row.get("metric") not in registry.METRIC_IDS:
            problems.append(f"{where}: metric {row.get('metric')!r} is not one of {', '.join(registry.METRIC_IDS)}")
        if row.get("effect") not in VERDICT_EFFECTS:
            problems.append(f"{where}: effect {row.get('effect')!r} is not 'difference' or 'ratio'")
        for f in ("group", "a", "b", "unit", "test", "statement"):
            if not isinstance(row.get(f), str):
                problems.append(f"{where}: {f} must be a string, got {row.get(f)!r}")
        for f in VERDICT_NUMBERS:
            v = row.get(f)
            if v is None:
                if not row.get("reason"):
                    problems.append(f"{where}: {f} is null without a reason")
            elif isinstance(v, str):
                if v not in (INF, NEG_INF):
                    problems.append(f"{where}: {f} is the string {v!r}; only 'inf' and '-inf' are allowed")
            elif isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                problems.append(f"{where}: {f} must be a finite number, 'inf', '-inf' or null, got {v!r}")
        better = row.get("better")
        if better is not None and better not in (row.get("a"), row.get("b")):
            problems.append(f"{where}: better {better!r} is neither a ({row.get('a')!r}) nor b ({row.get('b')!r})")
        if row.get("claim") not in claims.CLAIMS:
            problems.append(f"{where}: claim {row.get('claim')!r} is not one of {', '.join(claims.CLAIMS)}")
        if (better is not None) != (row.get("claim") == "finding"):
            problems.append(f"{where}: better is set exactly when the claim is a finding")
        level = row.get("ci_level")
        if not (isinstance(level, (int, float)) and 0.0 < level < 1.0):
            problems.append(f"{where}: ci_level must be a confidence level in (0, 1), got {level!r}")
        for f in ("n_a", "n_b"):
            if not isinstance(row.get(f), int) or isinstance(row.get(f), bool):
                problems.append(f"{where}: {f} must be an integer, got {row.get(f)!r}")
        if not isinstance(row.get("in_family"), bool):
            problems.append(f"{where}: in_family must be true or false")
        for f in ("p_value", "p_value_holm"):
            v = row.get(f)
            if isinstance(v, (int, float)) and not isinstance(v, bool) and not 0.0 <= v <= 1.0:
                problems.append(f"{where}: {f} = {v} is not a probability")
    return problems


def build_summary(tables: dict[str, pd.DataFrame], campaigns: list[dict], warnings: pd.DataFrame,
                  sawbench_version: str, generated_at: datetime | None = None, verdict=None,
                  verdict_empty_reason: str | None = None) -> dict:
    """Assemble the summary document from the metric tables, campaign headers and verdict rows.

    ``verdict_empty_reason``: why there is no verdict row (written only when there is none)."""
    rows = verdict_rows(verdict)
    doc = {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "sawbench_version": sawbench_version,
        "generated_at": (generated_at or datetime.now(timezone.utc)).isoformat(),
        "campaigns": jsonable(campaigns),
        "methods": METHODS,
        "verdict": rows,
        "verdict_empty_reason": None if rows else verdict_empty_reason,
    }
    for name in ("push", "impulse_tolerance", "rotation", "velocity", "energy", "comparisons", "sim_vs_hardware"):
        doc[name] = table_rows(name, tables.get(name, pd.DataFrame()))
    doc["warnings"] = table_rows("warnings", warnings)
    return doc


def write_summary(doc: dict, path: Path) -> Path:
    """Write ``doc`` as strict JSON (no NaN literals), readable: one top-level entry, table row or
    method per line.

    Each line is written by the JSON module's C encoder (``indent`` would switch it to its
    pure-Python encoder, several times slower on a large campaign); the values are the same.
    """
    path.write_text(summary_text(doc), encoding="utf-8")
    return path


def summary_text(doc: dict) -> str:
    """``doc`` as the text of ``summary.json``: top-level lists one element a line, top-level
    objects one member a line, everything else on the line of its key."""
    enc = json.JSONEncoder(allow_nan=False, separators=(", ", ": ")).encode
    entries = []
    for key, value in doc.items():
        head = f"  {enc(str(key))}: "
        if isinstance(value, list) and value:
            entries.append(head + "[\n" + ",\n".join("    " + enc(v) for v in value) + "\n  ]")
        elif isinstance(value, dict) and value:
            entries.append(head + "{\n" + ",\n".join(f"    {enc(str(k))}: {enc(v)}" for k, v in value.items())
                           + "\n  }")
        else:
            entries.append(head + enc(value))
    return "{\n" + ",\n".join(entries) + "\n}\n"
