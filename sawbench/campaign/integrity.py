"""Is a campaign folder still what ``plan`` wrote? The checks made every time one is loaded.

``campaign.yaml`` records the hash of each resolved protocol and (since it was added) the
sha256 of ``schedule.csv``. Every trial's settings are read from ``schedule.csv`` and
every record is screened against its protocol, so an edit to either would silently
change what was measured and how it is reported. :func:`~sawbench.campaign.folder.campaign_folder_problems` lists
what no longer matches; :func:`~sawbench.campaign.folder.load_campaign` refuses such a
folder (``CampaignError`` listing them), and the report, which reads it with
``check=False``, shows them as warnings.
"""
from __future__ import annotations

import hashlib
import json
import warnings
from pathlib import Path

from ..errors import SawbenchError, SawbenchWarning
from ..outputs import file_sha256

#: How many differing lines of schedule.csv a problem names.
SHOWN_LINES = 3


def resolved_hash(resolved: dict) -> str:
    """The hash ``plan`` gave a protocol, computed from its resolved definition as stored in
    campaign.yaml (the same canonical JSON as :func:`~sawbench.protocols.protocol_hash`)."""
    text = json.dumps(resolved, sort_keys=True, separators=(",", ":"))
    return "sha256:" + hashlib.sha256(text.encode()).hexdigest()[:16]


def protocol_problems(meta_file: Path, entries: list[dict]) -> list[str]:
    """Protocols whose definition in campaign.yaml no longer gives the hash stored beside it."""
    problems = []
    for entry in entries:
        got = resolved_hash(entry["resolved"]) if isinstance(entry.get("resolved"), dict) else None
        if got != entry.get("hash"):
            problems.append(f"{meta_file}: protocol {entry.get('name')!r} was changed after planning (its definition "
                            f"hashes to {got}, campaign.yaml states {entry.get('hash')}); records and reports would "
                            "be judged by a protocol that is not the one planned. Restore campaign.yaml from a copy")
    return problems


def _row_change(header: list[str], planned: list[str], now: list[str]) -> str:
    cells = max(len(planned), len(now))
    cols = [f"{header[k] if k < len(header) else k} is {now[k] if k < len(now) else ''!r}, planned "
            f"{planned[k] if k < len(planned) else ''!r}" for k in range(cells)
            if (planned[k] if k < len(planned) else None) != (now[k] if k < len(now) else None)]
    return "; ".join(cols[:3]) + ("; ..." if len(cols) > 3 else "")


def _differing_lines(planned: str, path: Path) -> list[str]:
    """What differs between the planned schedule text and schedule.csv, line by line (at most SHOWN_LINES)."""
    import csv
    import difflib
    import io

    with open(path, encoding="utf-8", newline="") as fh:
        actual = fh.read()
    want, got = list(csv.reader(io.StringIO(planned))), list(csv.reader(io.StringIO(actual)))
    header = want[0] if want else []
    out = []
    matcher = difflib.SequenceMatcher(None, [tuple(r) for r in want], [tuple(r) for r in got], autojunk=False)
    for op, i1, i2, j1, j2 in matcher.get_opcodes():
        if op == "equal":
            continue
        if op == "replace" and i2 - i1 == j2 - j1:
            out += [f"line {j1 + k + 1}: {_row_change(header, want[i1 + k], got[j1 + k])}" for k in range(i2 - i1)]
        else:
            out += [f"the planned line {i + 1} ({want[i][1] if len(want[i]) > 1 else ''}) is missing"
                    for i in range(i1, i2)]
            out += [f"line {j + 1} was added ({','.join(got[j])[:60]})" for j in range(j1, j2)]
    return out[:SHOWN_LINES] + ([f"{len(out) - SHOWN_LINES} more line(s) differ"] if len(out) > SHOWN_LINES else [])


def schedule_problem(campaign, expected_sha256: str | None) -> str | None:
    """Why ``schedule.csv`` is not the one planned (None when it is, or when campaign.yaml,
    written by an older sawbench, states no hash for it)."""
    path = campaign.path / "schedule.csv"
    if not expected_sha256 or file_sha256(path) == expected_sha256:
        return None
    detail = ""
    try:  # name the lines: plan the schedule again from campaign.yaml and compare
        from .schedule import MAX_PLANNABLE, build_schedule, schedule_text
        for simulation in (False, True):
            trials = build_schedule(list(campaign.protocols.values()), campaign.controllers, campaign.seed,
                                    max_trials=MAX_PLANNABLE, simulation=simulation)
            text = schedule_text(trials)
            if hashlib.sha256(text.encode()).hexdigest() == expected_sha256:
                lines = _differing_lines(text, path)
                detail = ": " + "; ".join(lines) if lines else ""
                break
    except (SawbenchError, OSError, UnicodeDecodeError, ValueError):
        detail = ""
    return (f"{path} was changed after planning (its sha256 is not the one campaign.yaml states){detail}. "
            "Every trial's settings are read from it, so the change would alter what the records mean; restore "
            "it from a copy (or plan a new campaign for other settings)")


def problems_of(campaign, meta: dict) -> list[str]:
    """The problems of a campaign loaded from ``meta`` (its campaign.yaml, parsed)."""
    problems = protocol_problems(campaign.path / "campaign.yaml", [e for e in meta["protocols"] if isinstance(e, dict)])
    stale = schedule_problem(campaign, meta.get("schedule_sha256"))
    return problems + ([stale] if stale else [])
