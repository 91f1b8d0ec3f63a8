"""The verdict in the terminal: what ``sawbench report`` and ``sawbench demo`` print last.

One row per verdict row of ``summary.json``: metric and group, the two sides, the effect
with its 95 % interval, the Holm-adjusted p-value and the generated sentence. The table
keeps to 100 characters; the sentence wraps.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from rich import box
from rich.console import Console
from rich.table import Table

from sawbench.report.summary import VERDICT_NUMBERS
from sawbench.report.verdict_format import (
    NO_VERDICT,
    effect_text,
    metric_label,
    number,
    p_text,
    reason_text,
    sorted_rows,
)


def verdict_table(rows) -> Table:
    """A rich table of verdict rows (dicts as in ``summary.json``'s ``verdict`` list)."""
    table = Table(title="Verdict", box=box.SIMPLE_HEAD, title_justify="left", expand=False, pad_edge=False)
    table.add_column("metric", overflow="fold", max_width=12)
    table.add_column("group", overflow="fold", max_width=6)
    table.add_column("a vs b", overflow="fold", max_width=20)
    table.add_column("effect (95 % CI)", overflow="fold", max_width=16)
    table.add_column("Holm p", justify="right", no_wrap=True)
    table.add_column("statement", overflow="fold", ratio=1, min_width=24)
    for row in sorted_rows(rows):
        better = row.get("better")
        statement = str(row.get("statement") or "")
        reason = reason_text(row)
        if reason and reason not in statement and any(math.isnan(number(row.get(f))) for f in VERDICT_NUMBERS):
            statement += f" ({reason})"  # why a number is undefined; other notes stay in the report
        table.add_row(metric_label(row.get("metric")), str(row.get("group") or ""),
                      f"{row.get('a')}\nvs {row.get('b')}", effect_text(row, compact=True).replace(" (", "\n(", 1),
                      p_text(row.get("p_value_holm")), statement, style="bold" if better else None,
                      end_section=True)
    return table


def print_verdict(rows, console: Console | None = None) -> None:
    """Print the verdict table, or one line saying why there is no verdict."""
    console = console or Console()
    rows = list(rows or [])
    if rows:
        console.print(verdict_table(rows))
    else:
        console.print(NO_VERDICT)


def print_verdict_from_summary(summary_path: Path, console: Console | None = None) -> None:
    """Print the verdict of a written ``summary.json``."""
    doc = json.loads(Path(summary_path).read_text(encoding="utf-8"))
    print_verdict(doc.get("verdict", []), console)
