"""Links from the report to the traces of simulated trials that fell or were aborted.

A simulated trial's trace is ``traces/<trial_id>.parquet`` in its campaign folder (see
``docs/simulate.md``), ``sawbench trace`` draws it to ``traces/<trial_id>.png`` and
``sawbench simulate --video`` renders ``videos/<trial_id>.mp4`` (or ``.gif``). The report
lists the simulated falls and aborted trials with a link to each trace (and to its plot
and video where they exist), as paths relative to the report's folder.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

#: Most trials listed; the rest are counted.
MAX_LINKS = 60


def trace_links(records: pd.DataFrame, campaign_dirs: dict[str, Path], out_dir: Path) -> dict:
    """``{"rows": [...], "more": n, "traced": n}`` for the report's list of simulated falls.

    Each row has ``trial_id``, ``controller``, ``what`` ("fell" or "aborted"), ``trace``
    (relative link), ``plot`` and ``video`` (relative links or None). Trials whose campaign
    folder is unknown, or that have no trace file, are left out.
    """
    empty = {"rows": [], "more": 0, "traced": 0}
    if records.empty or "source" not in records or not campaign_dirs:
        return empty
    # one listing of each campaign's traces folder, not a file check (nor a row dict) per trial
    listed = {str(cid): _trace_files(Path(folder) / "traces") for cid, folder in campaign_dirs.items()}
    if not any(listed.values()):
        return empty
    # only the columns read here (a copy of every column of the simulated rows costs more than the rest)
    used = [c for c in ("campaign_id", "trial_id", "controller", "fell", "status") if c in records]
    sim = records.loc[records["source"].astype(str).eq("sim"), used]
    fell = sim["fell"].fillna(False).astype(bool) if "fell" in sim else pd.Series(False, index=sim.index)
    aborted = sim["status"].astype(str).eq("aborted")
    ids = sim["trial_id"].astype(str).to_numpy(object)
    cids = sim["campaign_id"].astype(str).to_numpy(object) if "campaign_id" in sim else [None] * len(sim)
    has = np.array([f"{t}.parquet" in listed.get(c, ()) for t, c in zip(ids, cids)], dtype=bool)
    sim, fell, aborted = sim[has], fell[has], aborted[has]
    keep = [c for c in ("campaign_id", "trial_id", "controller") if c in sim]
    rows, traced = [], 0
    for row, did_fall, was_aborted in zip(sim[keep].to_dict("records"), fell, aborted):
        folder = campaign_dirs.get(str(row.get("campaign_id")))
        if folder is None:
            continue
        path = Path(folder) / "traces" / f"{row['trial_id']}.parquet"
        if not path.is_file():
            continue
        traced += 1
        if not (did_fall or was_aborted):
            continue
        png = path.with_suffix(".png")
        videos = [Path(folder) / "videos" / f"{row['trial_id']}{ext}" for ext in (".mp4", ".gif")]
        video = next((v for v in videos if v.is_file()), None)
        rows.append({"trial_id": str(row["trial_id"]), "controller": str(row.get("controller", "")),
                     "what": "aborted" if was_aborted else "fell", "trace": _rel(path, out_dir),
                     "plot": _rel(png, out_dir) if png.is_file() else None,
                     "video": _rel(video, out_dir) if video is not None else None})
    rows.sort(key=lambda r: r["trial_id"])
    return {"rows": rows[:MAX_LINKS], "more": max(0, len(rows) - MAX_LINKS), "traced": traced}


def _rel(path: Path, out_dir: Path) -> str:
    """``path`` relative to the report folder, with forward slashes (a link)."""
    return Path(os.path.relpath(Path(path).resolve(), Path(out_dir).resolve())).as_posix()


def _trace_files(folder: Path) -> set[str]:
    """Names of the files in a campaign's ``traces`` folder (empty when there is none)."""
    try:
        with os.scandir(folder) as entries:
            return {e.name for e in entries if e.is_file()}
    except OSError:
        return set()
