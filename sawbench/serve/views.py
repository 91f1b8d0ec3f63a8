"""What the pages show, computed from the campaign and its store (no web framework here)."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ..campaign import Campaign
from ..campaign.sheets import setting_texts, sheet_layout
from ..records import Store, load_records
from ..records.progress import progress_table
from ..trials.fields import OUTCOME_FIELDS
from ..trials.trial import Trial
from .navigation import Scope, run_queue


def trial_settings(campaign: Campaign, row: Trial) -> list[tuple[str, str]]:
    """(heading, value) pairs of a trial's settings, worded as on the printed sheet."""
    headers = sheet_layout(row.test, campaign.protocol_of(row), row.takes_energy)["setting_headers"]
    return list(zip(headers, setting_texts(row)))


def procedure_text(campaign: Campaign, row: Trial) -> str:
    """The procedure paragraph of the trial's printed sheet."""
    return sheet_layout(row.test, campaign.protocol_of(row), row.takes_energy)["procedure"]


def next_pending(campaign: Campaign, scope: Scope = Scope()) -> tuple[Trial | None, int]:
    """The next trial to run in ``scope`` (None when none is left), and how many are left to run.

    Pending trials in run order, with re-runs of aborted trials after their condition
    (see :func:`sawbench.serve.navigation.run_queue`).
    """
    with Store.open(campaign.path) as store:
        queue = run_queue(campaign, store.current_states(), scope)
    return (queue[0] if queue else None), len(queue)


def _num(v) -> float | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def overview(campaign_dir: Path) -> dict[str, Any]:
    """Progress per test and controller, push success rates and running means of the other tests."""
    progress = progress_table(campaign_dir)
    columns = [c for c in progress.columns]
    progress_rows = [[row[c] for c in columns] for _, row in progress.iterrows()]
    df = load_records(campaign_dir)
    done = df[df["status"] == "done"]
    push_rates = []
    push = done[done["test"] == "push"]
    for (controller, direction), g in push.groupby(["controller", "direction"], sort=True):
        n = len(g)
        stood = int((~g["fell"].astype(bool)).sum())
        push_rates.append({"controller": controller, "direction": direction, "n": n, "stood": stood,
                           "rate_pct": 100.0 * stood / n})
    means = []
    for test, measure in (("rotation", "angle_error_deg"), ("rotation", "drift_m"),
                          ("velocity", "distance_m"), ("energy", "positive_work_j")):
        sub = done[done["test"] == test]
        for controller, g in sub.groupby("controller", sort=True):
            vals = [x for x in (_num(v) for v in g[measure]) if x is not None]
            if vals:
                means.append({"test": test, "controller": controller, "measure": measure, "n": len(vals),
                              "mean": sum(vals) / len(vals)})
    return {"progress_columns": [str(c).replace("_", " ") for c in columns], "progress_rows": progress_rows,
            "push_rates": push_rates, "means": means, "total": len(df),
            "pending": int((df["status"] == "pending").sum())}


def trial_rows(campaign_dir: Path) -> list[dict]:
    """Every planned trial with its current status and version, in schedule order."""
    df = load_records(campaign_dir).sort_values("order")
    out = []
    for r in df.itertuples(index=False):
        version = _num(r.version)
        out.append({"order": int(r.order), "trial_id": r.trial_id, "test": r.test, "controller": r.controller,
                    "status": r.status, "version": int(version) if version else 0,
                    "notes": r.notes if isinstance(r.notes, str) else ""})
    return out


def record_view(record) -> list[tuple[str, str]]:
    """The fields of a stored record worth showing to a person, as (name, text) pairs."""
    shown = ["version", "status", "recorded_at", "operator"] + OUTCOME_FIELDS[record.test] + [
        "notes", "reason", "source"]
    out = []
    for name in shown:
        v = getattr(record, name, None)
        if v is None or v == "":
            continue
        if isinstance(v, bool):
            v = "yes" if v else "no"
        elif hasattr(v, "isoformat"):
            v = v.isoformat(timespec="seconds")
        out.append((name, str(v)))
    return out


def sheet_files(campaign: Campaign) -> dict[str, Path]:
    """The printable sheets of the campaign, by file name (the only files the app serves)."""
    folder = campaign.path / "sheets"
    if not folder.is_dir():
        return {}
    return {p.name: p for p in sorted(folder.glob("*.html")) if p.is_file()}


def stop_rule_of(campaign: Campaign, row: Trial) -> str:
    """The stop rule text of a push trial's protocol ('' for other tests)."""
    from ..campaign.sheets import STOP_RULE_TEXT
    return STOP_RULE_TEXT.get(row.stop_rule, "") if row.test == "push" else ""


def stop_rule_here(campaign: Campaign, row: Trial) -> str:
    """What the stop rule means for this trial, in one sentence ('' when it has none).

    Counts the repeats of the trial's condition planned after it: those are what a fall
    now would leave not run.
    """
    if row.test != "push" or row.stop_rule == "none":
        return ""
    later = sum(1 for t in campaign.schedule if t.controller == row.controller and t.condition_id == row.condition_id
                and t.order > row.order)
    reps = f"the {later} remaining repeat{'s' if later != 1 else ''} of this impulse"
    if row.stop_rule == "escalation":
        what = f"{reps} and every stronger impulse in this direction are" if later else \
            "every stronger impulse in this direction is"
        return f"If it falls, {what} not run."
    if not later:
        return "Last repeat of this impulse: a fall skips nothing more."
    return f"If it falls, {reps} {'are' if later != 1 else 'is'} not run."
