"""A trial's versions as people read them (``sawbench history``): local times, outcome in words."""
from __future__ import annotations

from datetime import tzinfo

from ..trials.fields import fields_of
from ..trials.models import Record

#: Columns of :func:`history_rows`, in print order.
HISTORY_COLUMNS = ("version", "recorded", "status", "operator", "outcome", "reason", "notes")


def local_time(record: Record, tz: tzinfo | None = None) -> str:
    """When the record was stored, in ``tz`` (default: this computer's time zone), e.g.
    ``2026-12-16 07:52:24 CET``."""
    return record.recorded_at.astimezone(tz).strftime("%Y-%m-%d %H:%M:%S %Z").strip()


def _value_text(value) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (tuple, list)):
        return ":".join(_value_text(v) for v in value)
    return str(value)


def outcome_text(record: Record, sep: str = " ") -> str:
    """The outcome fields the record holds, as ``name=value`` (the names ``record --set``
    takes) joined by ``sep``: ``fell=yes steps_taken=2``."""
    parts = []
    for f in fields_of(record.test):
        value = getattr(record, f.name, None)
        if value is not None and value != "":
            parts.append(f"{f.name}={_value_text(value)}")
    return sep.join(parts)


def history_rows(records: list[Record], tz: tzinfo | None = None) -> list[dict[str, str]]:
    """One row of text per version (oldest first) with the :data:`HISTORY_COLUMNS`; the time
    in ``tz`` (default local), ``status`` with ``(sim)`` for a simulated record, the outcome
    one ``name=value`` a line."""
    return [{"version": f"v{r.version}", "recorded": local_time(r, tz),
             "status": r.status.replace("_", " ") + (" (sim)" if r.source == "sim" else ""),
             "operator": r.operator or "", "outcome": outcome_text(r, "\n"), "reason": r.reason or "", "notes": r.notes or ""} for r in records]
