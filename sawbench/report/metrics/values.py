"""Per-trial values of the verdict's metrics: one extraction that every comparison reads.

Each function takes a records table and returns one row per run trial: ``controller``,
``source``, ``group`` (what the metric is compared within: a rotation duration, a walk
condition; ``"all"`` when the records hold one) and ``value``, plus what the statement
needs (``speed_m_s``: the trial's mean speed, for walks). The metric registry
(:mod:`sawbench.report.metrics.registry`) names the function of each metric; the
verdict, the trade-off figure and the comparisons read the values through it, so a
quantity is extracted once and has one sign everywhere (a minus b).

Only trials with status ``done`` enter; a walk with no forward distance has no energy per metre.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from sawbench.report.metrics.continuous import energy_trials
from sawbench.report.metrics.frame import RUN, prepare
from sawbench.trials.trial import TestName

#: The columns of every per-trial values table.
VALUE_COLUMNS = ["controller", "source", "group", "value", "speed_m_s", "command_m_s"]


def _empty() -> pd.DataFrame:
    return pd.DataFrame(columns=VALUE_COLUMNS)


def _tests(records: pd.DataFrame) -> set[str]:
    return {str(t) for t in records["test"].dropna().unique()} if "test" in records else set()


def _frame(df: pd.DataFrame, group, value, speed=math.nan, command=math.nan) -> pd.DataFrame:
    out = pd.DataFrame({"controller": df["controller"].astype(str), "source": df["source"].astype(str),
                        "group": group, "value": value, "speed_m_s": speed, "command_m_s": command})
    return out[out["value"].notna()].reset_index(drop=True)


def _rotation(records: pd.DataFrame) -> pd.DataFrame:
    if TestName.ROTATION not in _tests(records):
        return pd.DataFrame()
    rot = prepare(records, TestName.ROTATION)
    return rot.loc[(rot["status"] == RUN) & rot["angle_error_deg"].notna(),
                   ["controller", "source", "omega_rad_s", "duration_s", "angle_error_deg", "drift_m"]]


def rotation_group(rot: pd.DataFrame) -> pd.Series:
    """The rotation condition of each row: "5 s", or "0.5 rad/s x 5 s" when the records hold several rates."""
    group = rot["duration_s"].map("{:g} s".format)
    if rot["omega_rad_s"].nunique() > 1:
        group = rot["omega_rad_s"].map("{:g} rad/s x ".format) + group
    return group


def rotation_abs_error(records: pd.DataFrame) -> pd.DataFrame:
    """|angular error| (deg) of each rotation trial, grouped by rotation condition."""
    rot = _rotation(records)
    if rot.empty:
        return _empty()
    return _frame(rot, rotation_group(rot), rot["angle_error_deg"].abs())


def rotation_drift(records: pd.DataFrame) -> pd.DataFrame:
    """Lateral drift (m) of each rotation trial, grouped by rotation condition."""
    rot = _rotation(records)
    if rot.empty:
        return _empty()
    return _frame(rot, rotation_group(rot), rot["drift_m"])


def walk_group(df: pd.DataFrame, with_definition: bool = False) -> pd.Series:
    """The walk condition of each row ("1 m/s x 10 s", "vx 0.5, vy 0.2 m/s x 10 s"); "all" when there is one."""
    vx, vy = df["velocity_x_m_s"].fillna(0.0), df["velocity_y_m_s"].fillna(0.0)
    lateral = vy != 0
    label = np.where(lateral, "vx " + vx.map("{:g}".format) + ", vy " + vy.map("{:g}".format) + " m/s",
                     np.hypot(vx, vy).map("{:g}".format) + " m/s")
    label = pd.Series(label, index=df.index) + " x " + df["duration_s"].map("{:g}".format) + " s"
    if with_definition:
        label = label + ", " + df["work_definition"].astype(str)
    return label if label.nunique() > 1 else pd.Series("all", index=df.index)


def velocity_abs_error(records: pd.DataFrame) -> pd.DataFrame:
    """|velocity error| (m/s) of each walk: |d / dt - v_commanded|, with the walk's speed d / dt."""
    if TestName.VELOCITY not in _tests(records):
        return _empty()
    vel = prepare(records, TestName.VELOCITY)
    vel = vel.loc[(vel["status"] == RUN) & vel["distance_m"].notna() & (vel["duration_s"] > 0),
                  ["controller", "source", "velocity_x_m_s", "velocity_y_m_s", "duration_s", "distance_m"]]
    if vel.empty:
        return _empty()
    speed = vel["distance_m"] / vel["duration_s"]
    command = np.hypot(vel["velocity_x_m_s"].fillna(0.0), vel["velocity_y_m_s"].fillna(0.0))
    return _frame(vel, walk_group(vel), (speed - command).abs(), speed, command)


def _energy(records: pd.DataFrame, column: str) -> pd.DataFrame:
    if not _tests(records) & {TestName.VELOCITY, TestName.ENERGY}:
        return _empty()
    en = energy_trials(records)
    if en.empty:
        return _empty()
    speed = en["distance_m"] / en["duration_s"]
    return _frame(en, walk_group(en, True), en[column], speed)


def energy_per_metre(records: pd.DataFrame) -> pd.DataFrame:
    """Positive work per metre (J/m) of each walk that measured energy, with the walk's speed."""
    return _energy(records, "energy_j_per_m")


def cost_of_transport(records: pd.DataFrame) -> pd.DataFrame:
    """Cost of transport W / (m g d) of each walk that measured energy, where the robot's mass is known."""
    return _energy(records, "cost_of_transport")


def push_trials(records: pd.DataFrame) -> pd.DataFrame:
    """The run push trials with a recorded outcome: controller, source, direction, force, duration,
    impulse and ``fell`` (object columns: the comparisons select sides by these labels)."""
    if TestName.PUSH not in _tests(records):
        return pd.DataFrame(columns=["controller", "source", "direction", "force_n", "duration_ms", "impulse_ns",
                                     "fell"])
    df = prepare(records, TestName.PUSH)
    run = df.loc[(df["status"] == RUN) & df["fell"].notna() & df["impulse_ns"].notna(),
                 ["controller", "source", "direction", "force_n", "duration_ms", "impulse_ns", "fell"]]
    return run.astype({"controller": object, "source": object, "direction": object, "fell": object})


__all__ = [
    "VALUE_COLUMNS",
    "cost_of_transport",
    "energy_per_metre",
    "push_trials",
    "rotation_abs_error",
    "rotation_drift",
    "rotation_group",
    "velocity_abs_error",
    "walk_group",
]
