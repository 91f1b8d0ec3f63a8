"""Metrics 2-5: rotation accuracy, velocity accuracy and energy efficiency.

All spreads are sample standard deviations (ddof=1); with one trial the std is NaN
(null in JSON), never 0. Only trials with status ``done`` count.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from sawbench.report.metrics.frame import RUN, prepare, status_counts
from sawbench.trials.trial import TestName

G = 9.80665  # standard gravity, m/s^2, for the cost of transport

ROTATION_KEYS = ["controller", "source", "omega_rad_s", "duration_s"]
ROTATION_COLUMNS = ROTATION_KEYS + [
    "trials", "commanded_rotation_deg", "angle_error_deg_mean_abs", "angle_error_deg_std",
    "angle_error_deg_bias", "drift_m_mean", "drift_m_std", "planned", "pending", "excluded",
]
WALK_KEYS = ["controller", "source", "velocity_x_m_s", "velocity_y_m_s", "duration_s"]
VELOCITY_COLUMNS = ["controller", "source", "commanded_m_s", "duration_s", "trials",
                    "distance_m_mean", "distance_m_std", "velocity_m_s_mean", "velocity_m_s_std",
                    "ratio_to_commanded", "commanded_distance_m", "velocity_x_m_s", "velocity_y_m_s",
                    "planned", "pending", "excluded"]
ENERGY_COLUMNS = ["controller", "source", "trials", "positive_work_j_mean", "positive_work_j_std",
                  "energy_j_per_m_mean", "energy_j_per_m_std", "robot_mass_kg",
                  "cost_of_transport_mean", "cost_of_transport_std", "commanded_m_s", "duration_s",
                  "velocity_x_m_s", "velocity_y_m_s", "work_definition", "distance_m_mean"]


def _std(s: pd.Series) -> float:
    return float(s.std(ddof=1)) if s.count() >= 2 else np.nan


def _agg(run: pd.DataFrame, keys: list[str], spec: dict[str, tuple[str, str]]) -> pd.DataFrame:
    """Group ``run`` by keys and aggregate columns: name -> (column, 'mean'|'std'|'count')."""
    if run.empty:
        return pd.DataFrame(columns=keys + list(spec))
    g = run.groupby(keys, sort=True, dropna=False)
    out = {}
    for name, (col, how) in spec.items():
        if how == "std":
            # pandas' std is already ddof=1 and NaN for a single value.
            out[name] = g[col].std(ddof=1)
        elif how == "mean":
            out[name] = g[col].mean()
        else:
            out[name] = g[col].count()
    return pd.DataFrame(out).reset_index()


def rotation_accuracy(records: pd.DataFrame) -> pd.DataFrame:
    """Metrics 2 and 3 per controller x source x yaw rate x duration.

    ``angle_error_deg_mean_abs`` / ``_std``: mean and sample std of |actual - commanded|;
    ``angle_error_deg_bias``: mean signed error in the direction of the command
    (error x sign(omega), so positive = turned too far for either turning direction);
    ``drift_m_mean`` / ``_std``: furthest-foot distance outside the start circle.
    """
    df = prepare(records, TestName.ROTATION)
    if df.empty:
        return pd.DataFrame(columns=ROTATION_COLUMNS)
    counts = status_counts(df, ROTATION_KEYS).drop(columns=["run", "not_run"])
    run = df[(df["status"] == RUN) & df["angle_error_deg"].notna()].copy()
    run["abs_err"] = run["angle_error_deg"].abs()
    run["overshoot_deg"] = run["angle_error_deg"] * np.sign(run["omega_rad_s"])
    m = _agg(run, ROTATION_KEYS, {
        "trials": ("abs_err", "count"), "angle_error_deg_mean_abs": ("abs_err", "mean"),
        "angle_error_deg_std": ("abs_err", "std"), "angle_error_deg_bias": ("overshoot_deg", "mean"),
        "drift_m_mean": ("drift_m", "mean"), "drift_m_std": ("drift_m", "std"),
    })
    out = counts.merge(m, on=ROTATION_KEYS, how="left")
    out["trials"] = out["trials"].fillna(0).astype(int)
    out["commanded_rotation_deg"] = np.degrees(out["omega_rad_s"] * out["duration_s"])
    return out[ROTATION_COLUMNS].sort_values(ROTATION_KEYS, ignore_index=True)


def _walk_frame(df: pd.DataFrame) -> pd.DataFrame:
    df = df.copy()
    df["commanded_m_s"] = np.hypot(df["velocity_x_m_s"].fillna(0.0), df["velocity_y_m_s"].fillna(0.0))
    return df


def velocity_accuracy(records: pd.DataFrame) -> pd.DataFrame:
    """Metric 4 per controller x source x commanded velocity x duration.

    ``velocity_m_s_mean`` is the mean over trials of d/dt (equal to mean distance / dt
    since dt is fixed per condition); ``ratio_to_commanded`` = velocity / |v_commanded|.
    Distances are signed along the commanded direction.
    """
    df = _walk_frame(prepare(records, TestName.VELOCITY))
    if df.empty:
        return pd.DataFrame(columns=VELOCITY_COLUMNS)
    counts = status_counts(df, WALK_KEYS).drop(columns=["run", "not_run"])
    run = df[(df["status"] == RUN) & df["distance_m"].notna()].copy()
    run["velocity_m_s"] = run["distance_m"] / run["duration_s"]
    m = _agg(run, WALK_KEYS, {
        "trials": ("distance_m", "count"), "distance_m_mean": ("distance_m", "mean"),
        "distance_m_std": ("distance_m", "std"), "velocity_m_s_mean": ("velocity_m_s", "mean"),
        "velocity_m_s_std": ("velocity_m_s", "std"),
    })
    out = counts.merge(m, on=WALK_KEYS, how="left")
    out["trials"] = out["trials"].fillna(0).astype(int)
    out["commanded_m_s"] = np.hypot(out["velocity_x_m_s"].fillna(0.0), out["velocity_y_m_s"].fillna(0.0))
    out["commanded_distance_m"] = out["commanded_m_s"] * out["duration_s"]
    with np.errstate(invalid="ignore", divide="ignore"):
        out["ratio_to_commanded"] = np.where(out["commanded_m_s"] > 0,
                                             out["velocity_m_s_mean"] / out["commanded_m_s"], np.nan)
    return out[VELOCITY_COLUMNS].sort_values(["controller", "source", "commanded_m_s", "duration_s"],
                                             ignore_index=True)


def energy_trials(records: pd.DataFrame) -> pd.DataFrame:
    """Per run walk trial with positive work and a positive distance: J/m and cost of transport.

    Walks come from energy trials and from velocity trials that measured energy. A trial
    that walked no distance forward (d <= 0) has no energy per metre and is left out.
    """
    df = _walk_frame(prepare(records, TestName.ENERGY))
    run = df[(df["status"] == RUN) & df["positive_work_j"].notna() & (df["distance_m"] > 0)].copy()
    run["energy_j_per_m"] = run["positive_work_j"] / run["distance_m"]
    run["cost_of_transport"] = run["positive_work_j"] / (run["robot_mass_kg"] * G * run["distance_m"])
    run["work_definition"] = run["work_definition"].fillna("positive_per_joint")
    return run


def energy_efficiency(records: pd.DataFrame) -> pd.DataFrame:
    """Metric 5 per controller x source x walk condition x work definition.

    J/m is computed per trial (W / d) and then averaged; the cost of transport
    W / (m g d) only where the robot's mass is known (``robot_mass_kg``).
    """
    run = energy_trials(records)
    if run.empty:
        return pd.DataFrame(columns=ENERGY_COLUMNS)
    keys = WALK_KEYS + ["work_definition"]
    run["robot_mass_kg"] = run["robot_mass_kg"]
    m = _agg(run, keys, {
        "trials": ("energy_j_per_m", "count"), "positive_work_j_mean": ("positive_work_j", "mean"),
        "positive_work_j_std": ("positive_work_j", "std"), "energy_j_per_m_mean": ("energy_j_per_m", "mean"),
        "energy_j_per_m_std": ("energy_j_per_m", "std"), "robot_mass_kg": ("robot_mass_kg", "mean"),
        "cost_of_transport_mean": ("cost_of_transport", "mean"),
        "cost_of_transport_std": ("cost_of_transport", "std"), "distance_m_mean": ("distance_m", "mean"),
    })
    m["trials"] = m["trials"].astype(int)
    m["commanded_m_s"] = np.hypot(m["velocity_x_m_s"].fillna(0.0), m["velocity_y_m_s"].fillna(0.0))
    return m[ENERGY_COLUMNS].sort_values(["controller", "source", "commanded_m_s", "duration_s"],
                                         ignore_index=True)
