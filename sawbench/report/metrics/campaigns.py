"""Campaigns in a report: one controller's runs in several campaigns kept apart, and one header
per campaign (protocols and their hashes, controllers, sources, dates, counts by status).
Imports only the metrics room's record frame.
"""
from __future__ import annotations

import pandas as pd

from sawbench.report.metrics.frame import EXCLUDED, NOT_RUN, PENDING, RUN, fill_source


def label_campaigns(records: pd.DataFrame, pool: bool = False) -> pd.DataFrame:
    """Keep results of one controller from different campaigns apart unless ``pool``.

    When the same controller, source and test appear in several campaigns (this month
    against last), the controller is reported as ``"name [campaign_id]"`` so the two runs
    are compared rather than silently merged.
    """
    if pool or records.empty:
        return records
    # pending rows have no source of their own yet: group them with their campaign's
    source = fill_source(records) if records["source"].isna().any() else records["source"]
    # only a controller measured on the same test with the same source in several campaigns is
    # split (push in one campaign and walks in another are the same run of that controller)
    by = ["controller", "source"] + (["test"] if "test" in records else [])
    per_test = records.assign(source=source).groupby(by)["campaign_id"]
    repeated = per_test.transform("nunique") > 1
    keys = records.loc[repeated, "controller"].unique()
    n = records["controller"].isin(keys).astype(int) + 1
    split = n > 1
    if not split.any():  # nothing to tell apart: the frame as it is (copying 100 000 rows costs)
        return records
    out = records.copy()
    out.loc[split, "controller"] = out.loc[split, "controller"].astype(str) + " [" + \
        out.loc[split, "campaign_id"].astype(str) + "]"
    return out


def status_counts(df: pd.DataFrame) -> dict:
    """Trials per status (planned, done, not_run, pending, excluded, aborted, invalid)."""
    s = df["status"].astype(str)
    return {"planned": len(df), "done": int((s == RUN).sum()), "not_run": int((s == NOT_RUN).sum()),
            "pending": int((s == PENDING).sum()), "excluded": int(s.isin(EXCLUDED).sum()),
            "aborted": int((s == "aborted").sum()), "invalid": int((s == "invalid").sum())}


def _date(v) -> str | None:
    if v is None or pd.isna(v):
        return None
    return pd.Timestamp(v).isoformat()


def campaign_headers(records: pd.DataFrame, campaigns: dict | None = None) -> list[dict]:
    """One header per campaign: protocols and hashes, controllers, sources, dates, counts."""
    campaigns = campaigns or {}
    heads = []
    # the columns read here only: splitting every column of 100 000 rows by campaign is the slow part
    cols = [c for c in ("campaign_id", "protocol", "protocol_hash", "recorded_at", "robot", "controller", "status",
                        "source") if c in records]
    for cid, df in records[cols].groupby("campaign_id", sort=True):
        meta = campaigns.get(cid)
        protos = {}
        if "protocol" in df:
            for name, h in df[["protocol", "protocol_hash"]].drop_duplicates().itertuples(index=False):
                if not pd.isna(name):
                    protos.setdefault(str(name), set()).add(None if pd.isna(h) else str(h))
        if meta is not None and getattr(meta, "protocol_hashes", None):
            for name, h in dict(meta.protocol_hashes).items():
                protos.setdefault(str(name), set()).add(str(h))
        # each distinct time parsed once (a campaign repeats few of them per trial, a bulk import one)
        recorded = pd.Series([], dtype="datetime64[ns, UTC]")
        if "recorded_at" in df:
            times = pd.Series(df["recorded_at"].dropna().unique(), dtype=object)
            recorded = pd.to_datetime(times, utc=True, errors="coerce")
        heads.append({
            "campaign_id": str(cid),
            "robot": (str(meta.robot) if meta is not None and getattr(meta, "robot", None)
                      else (str(df["robot"].dropna().iloc[0]) if "robot" in df and df["robot"].notna().any() else None)),
            "created_at": _date(getattr(meta, "created_at", None)) if meta is not None else None,
            "protocols": [{"name": n, "hash": ", ".join(sorted(h for h in hs if h)) or None}
                          for n, hs in sorted(protos.items())],
            "controllers": sorted(df["controller"].astype(str).unique()),
            "sources": sorted(df.loc[df["status"] != PENDING, "source"].dropna().astype(str).unique()),
            "first_recorded_at": _date(recorded.min()) if recorded.notna().any() else None,
            "last_recorded_at": _date(recorded.max()) if recorded.notna().any() else None,
            "counts": status_counts(df),
        })
    return heads
