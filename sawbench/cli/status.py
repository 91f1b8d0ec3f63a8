"""``sawbench status``: progress of a campaign, one table per test."""
from __future__ import annotations

import io
import textwrap
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich import box
from rich.console import Console, Group
from rich.table import Table
from rich.text import Text

from ..trials.trial import TestName


if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

NBSP = "\u00a0"
#: Column headers of the status tables (short enough for 80 columns with any count).
HEADERS = {"controller": "controller", "done": "done", "pending": "pending", "not_run": "not run",
           "aborted": "aborted", "invalid": "invalid", "total": "total", "falls": "falls"}


def status_blocks(progress: pd.DataFrame, width: int) -> list[Group]:
    """What ``status`` prints for a :func:`~sawbench.records.progress.progress_table`: per test
    (in campaign order) a title line and a table with a row per controller (the falls column
    for push only). A table wider than ``width`` columns becomes one line per controller
    ("a: done 1, pending 475, ..."), which wraps: nothing is cut off or dropped."""
    blocks = []
    for test, rows in progress.groupby("test", sort=False):
        columns = [c for c in progress.columns if c != "test" and (c != "falls" or test == TestName.PUSH)]
        title = Text(f"{test}: {int(rows['done'].sum())} of {int(rows['total'].sum())} done", style="bold")
        t = Table(box=box.SIMPLE_HEAD, show_edge=False, pad_edge=False, padding=(0, 1))
        for c in columns:
            t.add_column(HEADERS.get(c, str(c).replace("_", " ")), justify="left" if c == "controller" else "right",
                         no_wrap=True)
        for _, row in rows.iterrows():
            t.add_row(*[Text(str(row[c])) for c in columns])  # names as text, never markup
        if _table_width(t) <= width:
            blocks.append(Group(title, t))
            continue
        lines = []
        for _, row in rows.iterrows():
            # wrapped here, between counts only (a no-break space holds "not run 0" together)
            items = [f"{HEADERS.get(c, c)} {row[c]}".replace(" ", NBSP) for c in columns[1:]]
            text = f"{row['controller']}: " + ", ".join(items)
            lines += [Text(line.replace(NBSP, " "), overflow="fold")
                      for line in textwrap.wrap(text, width=max(width, 20), subsequent_indent="  ")]
        blocks.append(Group(title, *lines))
    return blocks


def _table_width(table: Table) -> int:
    """Columns the table needs to print without wrapping or cutting anything."""
    wide = Console(width=10_000, file=io.StringIO())
    return wide.measure(table).maximum


def register(app: typer.Typer) -> None:
    """Add the ``status`` command."""

    @app.command()
    def status(campaign_dir: Path = typer.Argument(..., help="Campaign folder.")):
        """Progress per test and controller: done, pending, not run (stop rule), aborted, invalid.

        Example: `sawbench status out/c`
        """
        from ..records.frame import load_records
        from ..records.progress import energy_progress, progress_table

        frame = load_records(campaign_dir)
        progress = progress_table(campaign_dir)
        console = Console()
        console.print(Text(f"campaign {campaign_dir}", overflow="fold"))
        for block in status_blocks(progress, console.width):
            console.print()
            console.print(block)
        lines = energy_lines(energy_progress(campaign_dir, frame), frame, campaign_dir)
        if lines:
            console.print()
            console.print(Group(Text(lines[0], style="bold"), *[Text(x, overflow="fold") for x in lines[1:]]))


#: Walk ids listed by ``status`` when their motor log is missing (the rest are counted).
MAX_LISTED_WALKS = 5


def energy_lines(energy: pd.DataFrame, frame: pd.DataFrame, campaign_dir: Path) -> list[str]:
    """What ``status`` says about the planned energy measurements (none when the campaign measures no energy):
    how many are taken, per controller the walks with and without a motor log, and which walks lack one."""
    if not len(energy):
        return []
    planned, measured = int(energy["planned"].sum()), int(energy["measured"].sum())
    lines = [f"energy: {measured} of {planned} planned measurements taken, {planned - measured} missing"]
    for r in energy.itertuples(index=False):
        parts = [f"{r.measured} with a motor log", f"{r.walked_without_log} walked without a log"]
        parts += [f"{r.to_walk} to walk"] + ([f"{r.not_walked} aborted or invalid"] if r.not_walked else [])
        lines.append(f"  {r.controller}: " + ", ".join(parts))
    from ..records.progress import walks_without_log
    lacking = walks_without_log(frame)
    if lacking:
        ids = lacking[:MAX_LISTED_WALKS] + (["..."] if len(lacking) > MAX_LISTED_WALKS else [])
        lines.append(f"  without a log: {', '.join(ids)}; add one with `sawbench record {campaign_dir} "
                     "--trial ID --log FILE --reason \"motor log\"`")
    return lines
