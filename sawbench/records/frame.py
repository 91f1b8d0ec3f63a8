"""The current records of campaigns as a pandas DataFrame (what reports read)."""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ..campaign import Campaign, load_campaign
from ..store import FRAME_FIELDS, Store

#: Frame column of a record field nested in the record (the others keep their names).
NESTED_NAMES = {"sim.robot_mass_kg": "sim_robot_mass_kg"}

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd


def load_records(campaign_dir: str | Path, robot_mass_kg: float | None = None, *,
                 campaign: Campaign | None = None) -> pd.DataFrame:
    """One row per planned trial: the schedule joined with the trial's current record.

    Trials without a record have status ``pending``. ``robot_mass_kg`` is the robot's
    mass (for the cost of transport) where no record carries one: simulated records
    carry the mass of the (randomised) robot they ran on and keep it; hardware records
    carry none and take ``robot_mass_kg`` when given, else stay empty. ``campaign`` is
    the folder's already loaded :class:`~sawbench.campaign.Campaign` (saves reading it twice).
    """
    import pandas as pd  # here, not at import: commands that never read records start faster

    campaign = campaign if campaign is not None else load_campaign(campaign_dir)
    sched = campaign.schedule_frame()
    with Store.open(campaign_dir, read_only=True, campaign_id=campaign.campaign_id) as store:
        rows = store.current_rows()
    names = [NESTED_NAMES.get(f, f) for f in FRAME_FIELDS]
    recs = pd.DataFrame(rows, columns=names).drop(columns=["test"])
    recs["fell"] = recs["fell"].astype("object")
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
