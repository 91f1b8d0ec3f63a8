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
from ..trials.trial import TestName, Trial
from .navigation import Scope, run_queue


def trial_settings(campaign: Campaign, row: Trial) -> list[tuple[str, str]]:
    """(heading, value) pairs of a trial's settings, worded as on the printed sheet."""
    headers = sheet_layout(row.test, campaign.protocol_of(row), row.takes_energy)["setting_headers"]
    return list(zip(headers, setting_texts(row)))


def procedure_text(campaign: Campaign, row: Trial) -> str:
    """The procedure paragraph of the trial's printed sheet."""
    return sheet_layout(row.test, campaign.protocol_of(row), row.takes_energy)["procedure"]


def next_pending(campaign: Campaign, scope: Scope = Scope(),
                 orders: tuple[int, int] | None = None) -> tuple[Trial | None, int]:
    """The next trial to run in ``scope`` (None when none is left), and how many are left to run.

    Pending trials in run order, with re-runs of aborted trials after their condition
    (see :func:`sawbench.serve.navigation.run_queue`); ``orders``: only trials whose run-order
    number is in this range (a printed sheet's page).
    """
    with Store.open(campaign.path) as store:
        queue = run_queue(campaign, store.current_states(), scope)
    if orders is not None:
        queue = [t for t in queue if orders[0] <= t.order <= orders[1]]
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
    push = done[done["test"] == TestName.PUSH]
    for (controller, direction), g in push.groupby(["controller", "direction"], sort=True):
        n = len(g)
        stood = int((~g["fell"].astype(bool)).sum())
        push_rates.append({"controller": controller, "direction": direction, "n": n, "stood": stood,
                           "rate_pct": 100.0 * stood / n})
    means = []
    for test, measure in ((TestName.ROTATION, "angle_error_deg"), (TestName.ROTATION, "drift_m"),
                          (TestName.VELOCITY, "distance_m"), (TestName.ENERGY, "positive_work_j")):
        sub = done[done["test"] == test]
        for controller, g in sub.groupby("controller", sort=True):
            vals = [x for x in (_num(v) for v in g[measure]) if x is not None]
            if vals:
                means.append({"test": test.value, "controller": controller, "measure": measure, "n": len(vals),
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


#: How a record's status reads on the pages.
STATUS_TEXT = {"done": "done", "not_run": "not run", "aborted": "aborted", "invalid": "invalid",
               "pending": "to run again (offered again)"}


def status_text(record) -> str:
    """A record's status in words: "not run (stop rule)" for the stop rule's own not-run records."""
    if record.status == "not_run" and str(record.notes or "").startswith("stop rule "):
        return "not run (stop rule)"
    return STATUS_TEXT.get(record.status, record.status) + (" (simulated)" if record.source == "sim" else "")


def record_view(record) -> list[tuple[str, str]]:
    """A stored record as people read it: (label, text) pairs, the time local, the outcome under its form labels."""
    from ..trials.fields import fields_of
    when = record.recorded_at.astimezone().strftime("%Y-%m-%d %H:%M %Z").strip()  # this computer's time zone
    out = [("Version", str(record.version)), ("Status", status_text(record)), ("Recorded", when)]
    if record.operator:
        out.append(("Operator", record.operator))
    for f in fields_of(record.test):
        v = getattr(record, f.name, None)
        if f.name in OUTCOME_FIELDS[record.test] and v is not None and v != "":
            out.append((f.title, "yes" if v is True else "no" if v is False else f"{v:g}" if isinstance(v, float) else str(v)))
    if getattr(record, "positive_work_j", None) is not None and "positive_work_j" not in OUTCOME_FIELDS[record.test]:
        out.append(("Positive motor work (J)", f"{record.positive_work_j:.1f}"))
    for label, v in (("Notes", record.notes), ("Reason", record.reason)):
        if v:
            out.append((label, str(v)))
    return out


def sheet_files(campaign: Campaign) -> list[str]:
    """The names of the campaign's printable sheets (the app draws them, with its own address in their QR codes)."""
    from ..campaign.sheets import sheet_groups
    return sorted(sheet_groups(campaign))


def public_origin(url: str | None) -> str:
    """The scheme, host and port of the address to open ('' for none): what a sheet's QR code points at."""
    from urllib.parse import urlsplit
    if not url:
        return ""
    parts = urlsplit(url)
    return f"{parts.scheme}://{parts.netloc}"


def stop_rule_of(campaign: Campaign, row: Trial) -> str:
    """The stop rule text of a push trial's protocol ('' for other tests)."""
    from ..campaign.sheets import STOP_RULE_TEXT
    return STOP_RULE_TEXT.get(row.stop_rule, "") if row.test == TestName.PUSH else ""


def stop_rule_here(campaign: Campaign, row: Trial) -> str:
    """What the stop rule means for this trial, in one sentence ('' when it has none).

    Counts the repeats of the trial's condition planned after it: those are what a fall
    now would leave not run.
    """
    if row.test != TestName.PUSH or row.stop_rule == "none":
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


def energy_state(row: Trial, current) -> dict | None:
    """What a walk's page says about its energy measurement (None when its protocol measures none).

    ``measured``: whether the current record carries the energy; ``text``: "no motor log
    yet" until a log gave it, then the energy and the log it came from.
    """
    if not row.takes_energy:
        return None
    work = getattr(current, "positive_work_j", None) if current is not None else None
    if work is None:
        done = current is not None and current.status == "done"
        return {"measured": False, "text": "no motor log yet" + (": recorded without one; upload it to compute "
                                                                 "the energy (a correction)" if done else "")}
    log = getattr(current, "log_file", None) or "a motor log"
    return {"measured": True, "text": f"{work:.1f} J of positive work, from {log}"}


def id_html(trial_id: str):
    """A trial id as HTML that wraps only at its separators (:func:`sawbench.trials.trial.id_parts`), each part
    kept whole."""
    from markupsafe import Markup, escape

    from ..trials.trial import id_parts
    return Markup("<wbr>".join(f'<span class="nw">{escape(p)}</span>' for p in id_parts(trial_id)))


def energy_summary(campaign_dir: Path) -> tuple[int, str] | None:
    """(missing, words) about the planned energy measurements, for the overview (None: none is planned)."""
    from ..records.progress import energy_progress
    table = energy_progress(campaign_dir)
    if not len(table):
        return None
    planned, measured = int(table["planned"].sum()), int(table["measured"].sum())
    without = int(table["walked_without_log"].sum())
    words = f"{measured} of {planned} planned energy measurements taken"
    if planned - measured:
        words += f"; {planned - measured} missing" + (f", {without} of them walked without a motor log (add it from "
                                                      "the walk's page)" if without else "")
    return planned - measured, words + "."
