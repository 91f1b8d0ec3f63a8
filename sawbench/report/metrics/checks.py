"""The report's warnings: incomplete conditions, stop-rule truncation, unusable trials
and suspicious values. Each warning is one row (category, test, controller, source,
condition, message); the report groups them by category.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from sawbench.report.metrics.frame import (BASE_COLUMNS, EXCLUDED, NOT_RUN, OPTIONAL_COLUMNS, PENDING, RUN, TEST_COLUMNS,
                                   prepare)
from sawbench.trials.trial import WALK_TESTS, TestName

#: Thresholds for "suspicious" values (documented in docs/report.md).
MAX_ABS_ANGLE_ERROR_DEG = 90.0  # a quarter turn off: likely a sign or unit slip
VELOCITY_RATIO_RANGE = (0.5, 1.5)  # walked distance vs commanded distance
MEASURED_TOLERANCE = 0.10  # measured push force/duration vs nominal

WARNING_COLUMNS = ["category", "test", "controller", "source", "condition", "message"]


def _condition(row) -> str:
    t = row["test"]
    if t == TestName.PUSH and pd.isna(row["force_n"]):  # slots of an adaptive search not run yet
        return f"{row['direction']}, search, {row['duration_ms']:g} ms"
    if t == TestName.PUSH:
        return f"{row['direction']}, {row['force_n']:g} N, {row['duration_ms']:g} ms"
    if t == TestName.ROTATION:
        return f"{row['omega_rad_s']:g} rad/s x {row['duration_s']:g} s"
    return f"vx {np.nan_to_num(row['velocity_x_m_s']):g}, vy {np.nan_to_num(row['velocity_y_m_s']):g} m/s x {row['duration_s']:g} s"


_KEYS = {
    TestName.PUSH: ["direction", "force_n", "duration_ms"],
    TestName.ROTATION: ["omega_rad_s", "duration_s"],
    TestName.VELOCITY: ["velocity_x_m_s", "velocity_y_m_s", "duration_s"],
    TestName.ENERGY: ["velocity_x_m_s", "velocity_y_m_s", "duration_s"],
}


def _status_warnings(df: pd.DataFrame) -> list[dict]:
    rows = []
    # only the columns read here: filtering the full frame per test copies every column
    cols = ["test", "status", "controller", "source", "search_step"]  # (prepare gives every frame search_step)
    df = df[list(dict.fromkeys(cols + [k for keys in _KEYS.values() for k in keys]))]
    for test, keys in _KEYS.items():
        sub = df[df["test"] == test]
        if test == TestName.PUSH:
            # a search that stopped leaves its unneeded slots not_run: nothing is missing
            sub = sub[~(sub["search_step"].notna() & sub["status"].eq(NOT_RUN))]
        if sub.empty:
            continue
        flags = pd.DataFrame({
            "pending": sub["status"].eq(PENDING), "not_run": sub["status"].eq(NOT_RUN),
            "excluded": sub["status"].isin(EXCLUDED), "planned": True})
        grp_keys = ["controller", "source"] + keys
        for k in grp_keys:
            flags[k] = sub[k]
        counts = flags.groupby(grp_keys, dropna=False).sum().reset_index()
        for r in counts[(counts["pending"] > 0) | (counts["not_run"] > 0) | (counts["excluded"] > 0)].itertuples(index=False):
            r = r._asdict()
            base = dict(test=test.value, controller=r["controller"], source=r["source"],
                        condition=_condition({"test": test, **r}))
            if r["pending"]:
                rows.append({**base, "category": "incomplete condition",
                             "message": f"{r['pending']} of {r['planned']} planned trials have no record yet"})
            if r["not_run"]:
                rows.append({**base, "category": "stop-rule truncation",
                             "message": f"{r['not_run']} of {r['planned']} trials not run (stop rule); "
                                        "excluded from the success rate"})
            if r["excluded"]:
                rows.append({**base, "category": "aborted or invalid",
                             "message": f"{r['excluded']} trials aborted or invalid; excluded"})
    return rows


def _value_warnings(df: pd.DataFrame) -> list[dict]:
    rows = []
    # only the columns read here, and rows copied only where a check fires: a copy of the full
    # frame per check is the slow part
    cols = ["trial_id", "test", "status", "controller", "source", "direction", "force_n", "duration_ms",
            "omega_rad_s", "duration_s", "fell", "measured_force_n", "measured_duration_ms", "angle_error_deg",
            "drift_m", "velocity_x_m_s", "velocity_y_m_s", "distance_m", "positive_work_j"]
    run = df.loc[(df["status"] == RUN).to_numpy(), cols]

    def add(mask, test, category, text):
        mask = np.asarray(mask, dtype=bool)
        if not mask.any():
            return
        for _, r in run[mask].iterrows():
            rows.append(dict(category=category, test=test, controller=r["controller"], source=r["source"],
                             condition=_condition(r), message=f"trial {r['trial_id']}: " + text(r)))

    push = run["test"] == TestName.PUSH
    add(push & run["fell"].isna(), TestName.PUSH.value, "suspicious value", lambda r: "done but no fell value; excluded")
    for col, nominal, unit in (("measured_force_n", "force_n", "N"), ("measured_duration_ms", "duration_ms", "ms")):
        dev = (run[col] - run[nominal]).abs() / run[nominal]
        add(push & (dev > MEASURED_TOLERANCE), TestName.PUSH.value, "suspicious value",
            lambda r, c=col, n=nominal, u=unit: f"{c} {r[c]:g} {u} differs from nominal {r[n]:g} {u} by more than "
                                                 f"{MEASURED_TOLERANCE:.0%}")
    rot = run["test"] == TestName.ROTATION
    add(rot & (run["angle_error_deg"].abs() > MAX_ABS_ANGLE_ERROR_DEG), TestName.ROTATION.value, "suspicious value",
        lambda r: f"|angular error| {abs(r['angle_error_deg']):g} deg exceeds {MAX_ABS_ANGLE_ERROR_DEG:g} deg")
    add(rot & (run["drift_m"] < 0), TestName.ROTATION.value, "suspicious value",
        lambda r: f"negative drift {r['drift_m']:g} m")
    walk = run["test"].isin(WALK_TESTS)
    commanded = np.hypot(run["velocity_x_m_s"].fillna(0), run["velocity_y_m_s"].fillna(0)) * run["duration_s"]
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = run["distance_m"] / commanded
    lo, hi = VELOCITY_RATIO_RANGE
    add(walk & (commanded > 0) & ((ratio < lo) | (ratio > hi)), TestName.VELOCITY.value, "suspicious value",
        lambda r: f"distance {r['distance_m']:g} m is outside {lo:g}-{hi:g} x the commanded distance")
    add(walk & (run["positive_work_j"] <= 0), TestName.ENERGY.value, "suspicious value",
        lambda r: f"positive work {r['positive_work_j']:g} J is not positive")
    add(walk & run["positive_work_j"].notna() & (run["distance_m"] <= 0), TestName.ENERGY.value, "suspicious value",
        lambda r: f"distance {r['distance_m']:g} m is not positive; no energy per metre")
    return rows


def _consistency_warnings(df: pd.DataFrame) -> list[dict]:
    rows = []
    if "protocol" in df and df["protocol"].notna().any():
        hashes = df.dropna(subset=["protocol", "protocol_hash"]).groupby("protocol")["protocol_hash"].unique()
        for name, hs in hashes.items():
            if len(hs) > 1:
                rows.append(dict(category="protocol mismatch", test="", controller="", source="", condition=name,
                                 message=f"protocol {name!r} appears with {len(hs)} different hashes "
                                         f"({', '.join(sorted(map(str, hs)))}); results may not be comparable"))
    walk = df[(df["status"] == RUN) & df["positive_work_j"].notna()]
    if not walk.empty:
        defs = walk["work_definition"].fillna("positive_per_joint").groupby(walk["controller"]).unique()
        for ctrl, ds in defs.items():
            if len(ds) > 1:
                rows.append(dict(category="mixed work definitions", test=TestName.ENERGY.value, controller=ctrl,
                                 source="", condition="", message=f"work definitions {', '.join(sorted(ds))} are reported separately"))
        if walk["robot_mass_kg"].isna().any():
            rows.append(dict(category="missing robot mass", test=TestName.ENERGY.value, controller="", source="",
                             condition="", message="robot mass unknown for some walks: no cost of transport for them"))
    return rows


def report_warnings(records: pd.DataFrame) -> pd.DataFrame:
    """All warnings for a records table (see the module docstring)."""
    # the columns the checks read only (preparing a copy of every column of every row is the slow part)
    read = BASE_COLUMNS + OPTIONAL_COLUMNS + tuple(c for cols in TEST_COLUMNS.values() for c in cols)
    df = prepare(records[[c for c in dict.fromkeys(read) if c in records.columns]])
    rows = _status_warnings(df) + _value_warnings(df) + _consistency_warnings(df)
    return pd.DataFrame(rows, columns=WARNING_COLUMNS)
