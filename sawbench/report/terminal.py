"""The verdict in the terminal: what ``sawbench report`` and ``sawbench demo`` print last.

One row per verdict row of ``summary.json``: metric and group, the two sides, the effect
with its 95 % interval, the Holm-adjusted p-value and the generated sentence. The table
keeps to 100 characters; the sentence wraps. A console narrower than that (an 80-column
terminal, or output to a file or pipe, which rich takes as 80 columns) gets one block of
lines per row instead, wrapped between words, so that no part of a sentence is cut off.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from rich import box
from rich.console import Console, Group
from rich.padding import Padding
from rich.table import Table
from rich.text import Text

from sawbench.report.summary import VERDICT_NUMBERS
from sawbench.report.verdict_format import (
    NO_VERDICT,
    effect_text,
    metric_label,
    number,
    p_text,
    reason_text,
    sides_text,
    sorted_rows,
)

#: Narrowest console that gets the table; a narrower one gets a block of lines per row.
TABLE_MIN_WIDTH = 100


def _statement(row: dict) -> str:
    statement = str(row.get("statement") or "")
    reason = reason_text(row)
    if reason and reason not in statement and any(math.isnan(number(row.get(f))) for f in VERDICT_NUMBERS):
        statement += f" ({reason})"  # why a number is undefined; other notes stay in the report
    return statement


def verdict_blocks(rows) -> Group:
    """The verdict rows as blocks of lines for a narrow console: what, then the numbers and
    the sentence indented under it. Rows with a better side are bold, as in the table."""
    parts: list = [Text("Verdict", style="italic"), Text("")]
    for row in sorted_rows(rows):
        style = "bold" if row.get("better") else ""
        group = str(row.get("group") or "")
        parts.append(Text(f"{metric_label(row.get('metric'))}" + (f", {group}" if group else "")
                          + f": {sides_text(row)}", style=style))
        body = Text(f"{effect_text(row)}; Holm p {p_text(row.get('p_value_holm'))}\n{_statement(row)}", style=style)
        parts.append(Padding(body, (0, 0, 1, 2)))
    return Group(*parts)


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
        statement = _statement(row)
        cells = (metric_label(row.get("metric")), str(row.get("group") or ""), f"{row.get('a')}\nvs {row.get('b')}",
                 effect_text(row, compact=True).replace(" (", "\n(", 1), p_text(row.get("p_value_holm")), statement)
        table.add_row(*map(Text, cells), style="bold" if better else None,  # text as text, never markup
                      end_section=True)
    return table


def print_verdict(rows, console: Console | None = None) -> None:
    """Print the verdict table (blocks of lines on a console narrower than ``TABLE_MIN_WIDTH``),
    or one line saying why there is no verdict."""
    console = console or Console()
    rows = list(rows or [])
    if rows and console.width >= TABLE_MIN_WIDTH:
        console.print(verdict_table(rows))
    elif rows:
        console.print(verdict_blocks(rows))
    else:
        console.print(Text(NO_VERDICT))


def print_verdict_from_summary(summary_path: Path, console: Console | None = None) -> None:
    """Print the verdict of a written ``summary.json``."""
    doc = json.loads(Path(summary_path).read_text(encoding="utf-8"))
    print_verdict(doc.get("verdict", []), console)
