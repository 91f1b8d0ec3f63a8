"""The current records of campaigns as a pandas DataFrame (what reports read)."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..campaign import Campaign, load_campaign
from ..store import Store

from ..trials.fields import OUTCOME_COLUMNS

RECORD_COLUMNS = ["source", "status", "version", "recorded_at", "operator", "notes", "robot"]


#: Record fields read from the store besides the outcomes (where the trial's motor log copy is).
LOG_COLUMNS = ["log_file", "window_s"]
#: Frame column -> record field path, for values nested in the record.
NESTED_COLUMNS = {"sim_robot_mass_kg": "sim.robot_mass_kg"}


def load_records(campaign_dir: str | Path, robot_mass_kg: float | None = None, *,
                 campaign: Campaign | None = None) -> pd.DataFrame:
    """One row per planned trial: the schedule joined with the trial's current record.

    Trials without a record have status ``pending``. ``robot_mass_kg`` is the robot's
    mass (for the cost of transport) where no record carries one: simulated records
    carry the mass of the (randomised) robot they ran on and keep it; hardware records
    carry none and take ``robot_mass_kg`` when given, else stay empty. ``campaign`` is
    the folder's already loaded :class:`~sawbench.campaign.Campaign` (saves reading it twice).
    """
    campaign = campaign if campaign is not None else load_campaign(campaign_dir)
    sched = campaign.schedule_frame()
    cols = ["trial_id"] + RECORD_COLUMNS + list(dict.fromkeys(OUTCOME_COLUMNS + LOG_COLUMNS))
    with Store.open(campaign_dir) as store:
        rows = store.current_fields(cols + list(NESTED_COLUMNS.values()))
    recs = pd.DataFrame.from_records(rows, columns=cols + list(NESTED_COLUMNS), coerce_float=False)
    # SQLite hands JSON booleans back as 1/0
    recs["fell"] = recs["fell"].map({1: True, 0: False, True: True, False: False}).astype("object")
    df = sched.merge(recs, on="trial_id", how="left", suffixes=("", "_record"))
    df["status"] = df["status"].fillna("pending")
    df.insert(0, "campaign_id", campaign.campaign_id)
    df["protocol_hash"] = df["protocol"].map(campaign.protocol_hashes)
    if "robot" in df:
        df["robot"] = df["robot"].fillna(campaign.robot) if campaign.robot else df["robot"]
    recorded = pd.to_numeric(df.pop("sim_robot_mass_kg"), errors="coerce")
    df["robot_mass_kg"] = recorded if robot_mass_kg is None else recorded.fillna(float(robot_mass_kg))
    df["fell"] = df["fell"].astype("object")
    return df
