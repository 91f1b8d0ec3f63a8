"""The verdict in the terminal: what ``sawbench report`` and ``sawbench demo`` print last.

First the headline, as report.html shows it: the findings (claims that hold after Holm's
adjustment), then the suggestive rows (significant only before it, never findings), then
one line each for the rows without a detectable difference and those that could not be
told. Then every row: a table on a console of at least ``TABLE_MIN_WIDTH`` columns (metric
and group, the sides with their trial counts, the effect with its interval and level, the
p-values, the sentence), or, on a narrower console (an 80-column terminal, or output to a
file or pipe, which rich takes as 80 columns), one block of lines per row, wrapped between
words so that no part of a sentence is cut off. Rich markup in stored text (a controller
named "[b]") is printed as it is.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from rich import box
from rich.console import Console, Group
from rich.markup import escape
from rich.padding import Padding
from rich.table import Table
from rich.text import Text

from sawbench.report.render.verdict_text import (
    NO_VERDICT,
    effect_text,
    headline,
    metric_label,
    n_text,
    number,
    p_text,
    reason_text,
    sides_text,
    sorted_rows,
)
from sawbench.report.verdict.rows import VERDICT_NUMBERS

#: Narrowest console that gets the table; a narrower one gets a block of lines per row.
TABLE_MIN_WIDTH = 100


def _statement(row: dict) -> str:
    text = str(row.get("statement") or "")
    reason = reason_text(row)
    if reason and reason not in text and any(math.isnan(number(row.get(f))) for f in VERDICT_NUMBERS):
        text += f" ({reason})"  # why a number is undefined; other notes stay in the report
    return text


def headline_group(rows) -> Group:
    """The findings first, then the suggestive rows, then what was not found or not told."""
    hl = headline(rows)
    parts: list = [Text("Findings (hold after Holm's adjustment)", style="bold")]
    if hl["findings"]:
        for i, f in enumerate(hl["findings"], 1):
            parts.append(Padding(Text(f"{i}. {f['head']} ({f['detail']}; {f['n']})", style="bold"), (0, 0, 0, 2)))
        if hl["more"]:
            parts.append(Padding(Text(f"and {hl['more']} more in the rows below"), (0, 0, 0, 2)))
    else:
        parts.append(Padding(Text(f"none: no comparison holds after Holm's adjustment for the {hl['total']} made"),
                             (0, 0, 0, 2)))
    if hl["suggestive"]:
        parts.append(Text("Suggestive only (significant before Holm's adjustment, not after):", style="italic"))
        for f in hl["suggestive"]:
            parts.append(Padding(Text(f"- {f['head']} ({f['detail']})"), (0, 0, 0, 2)))
    for line in (hl["no_difference"], hl["untold"]):
        if line:
            parts.append(Text(line))
    parts.append(Text(""))
    return Group(*parts)


def verdict_blocks(rows) -> Group:
    """The verdict rows as blocks of lines for a narrow console: what, then the numbers and
    the sentence indented under it. Findings are bold, as in the table."""
    parts: list = [Text("Every comparison", style="italic"), Text("")]
    for row in sorted_rows(rows):
        style = "bold" if row.get("claim") == "finding" else ""
        group = str(row.get("group") or "")
        parts.append(Text(f"{metric_label(row.get('metric'))}" + (f", {group}" if group else "")
                          + f": {sides_text(row)} ({n_text(row)})", style=style))
        body = Text(f"{effect_text(row)}; p {p_text(row.get('p_value'))}, Holm p {p_text(row.get('p_value_holm'))}"
                    f"\n{_statement(row)}", style=style)
        parts.append(Padding(body, (0, 0, 1, 2)))
    return Group(*parts)


def verdict_table(rows) -> Table:
    """A rich table of verdict rows (dicts as in ``summary.json``'s ``verdict`` list)."""
    table = Table(title="Every comparison", box=box.SIMPLE_HEAD, title_justify="left", expand=False, pad_edge=False)
    table.add_column("metric", overflow="fold", max_width=12)
    table.add_column("group", overflow="fold", max_width=6)
    table.add_column("a vs b (n)", overflow="fold", max_width=20)
    table.add_column("effect (CI)", overflow="fold", max_width=16)
    table.add_column("Holm p", justify="right", no_wrap=True)
    table.add_column("statement", overflow="fold", ratio=1, min_width=24)
    def cell(text: str) -> str:
        return escape(text)  # stored text is printed as it is, never read as markup

    for row in sorted_rows(rows):
        table.add_row(cell(metric_label(row.get("metric"))), cell(str(row.get("group") or "")),
                      cell(f"{row.get('a')}\nvs {row.get('b')}\n({n_text(row)})"),
                      cell(effect_text(row, compact=True).replace(" (", "\n(", 1)),
                      cell(p_text(row.get("p_value_holm"))), cell(_statement(row)),
                      style="bold" if row.get("claim") == "finding" else None, end_section=True)
    return table


def print_verdict(rows, console: Console | None = None, empty_reason: str | None = None) -> None:
    """Print the headline, then every row (a table, or blocks of lines on a console narrower than
    ``TABLE_MIN_WIDTH``); or one line saying why there is no verdict (``empty_reason`` when known)."""
    console = console or Console()
    rows = list(rows or [])
    if not rows:
        console.print(Text(empty_reason or NO_VERDICT))
        return
    console.print(Text("Verdict", style="bold underline"))
    console.print(headline_group(rows))
    console.print(verdict_table(rows) if console.width >= TABLE_MIN_WIDTH else verdict_blocks(rows))


def print_verdict_from_summary(summary_path: Path, console: Console | None = None) -> None:
    """Print the verdict of a written ``summary.json``."""
    doc = json.loads(Path(summary_path).read_text(encoding="utf-8"))
    print_verdict(doc.get("verdict", []), console, doc.get("verdict_empty_reason"))
