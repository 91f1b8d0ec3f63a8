"""The current records of campaigns as a pandas DataFrame (what reports read)."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..campaign import load_campaign
from .store import Store

#: Outcome columns of the frame (NaN where they do not apply).
OUTCOME_COLUMNS = ["fell", "steps_taken", "measured_force_n", "measured_duration_ms", "angle_error_deg",
                   "actual_rotation_deg", "drift_m", "distance_m", "lateral_offset_m", "positive_work_j",
                   "work_definition"]
RECORD_COLUMNS = ["source", "status", "version", "recorded_at", "operator", "notes", "robot"]


def load_records(campaign_dir: str | Path, robot_mass_kg: float | None = None) -> pd.DataFrame:
    """One row per planned trial: the schedule joined with the trial's current record.

    Trials without a record have status ``pending``. ``robot_mass_kg`` (if given) is
    added as a column, for the cost of transport; otherwise simulated records carry the
    mass of the robot they ran on, and hardware records leave it empty.
    """
    campaign = load_campaign(campaign_dir)
    sched = campaign.schedule_frame()
    with Store.open(campaign_dir) as store:
        payloads = store.current_payloads()
    cols = ["trial_id"] + RECORD_COLUMNS + OUTCOME_COLUMNS
    recs = pd.DataFrame([{c: p.get(c) for c in cols} for p in payloads], columns=cols)
    # simulated records know the mass of the (randomised) robot they ran on
    recs["sim_robot_mass_kg"] = [(p.get("sim") or {}).get("robot_mass_kg") for p in payloads]
    df = sched.merge(recs, on="trial_id", how="left", suffixes=("", "_record"))
    df["status"] = df["status"].fillna("pending")
    df.insert(0, "campaign_id", campaign.campaign_id)
    df["protocol_hash"] = df["protocol"].map(campaign.protocol_hashes)
    if "robot" in df:
        df["robot"] = df["robot"].fillna(campaign.robot) if campaign.robot else df["robot"]
    if robot_mass_kg is not None:
        df["robot_mass_kg"] = float(robot_mass_kg)
    else:
        df["robot_mass_kg"] = pd.to_numeric(df["sim_robot_mass_kg"], errors="coerce")
    df = df.drop(columns=["sim_robot_mass_kg"])
    for c in ("fell",):
        df[c] = df[c].astype("object")
    return df
