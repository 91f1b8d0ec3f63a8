"""The printed trial sheets' columns and pages, laid out in millimetres so that the paper is known in advance.

- **Columns.** A sheet's columns are the trial's order and id (and its controller on a run-order
  sheet), its settings, a writing box for every outcome field that declares one in the field
  registry (``outcome(sheet=...)`` in :mod:`sawbench.trials.models`; a yes/no field gets two tick
  boxes), a *Motor log file* box where the walk measures energy, a *Not run* tick where a stop
  rule can skip trials, and the notes, which take the width left. Writing boxes are at least
  :data:`BOX_MM` wide and every row :data:`ROW_MM` high; a sheet whose columns would not fit
  :data:`PAGE_WIDTH_MM` is refused when it is planned, naming the columns (a new field's box
  cannot break the layout silently).
- **Pages.** The trials are cut into pages of at most :data:`PAGE_HEIGHT_MM` (A4 and US Letter
  with the browsers' default margins). A test's block (its title, procedure, stop rule, table)
  starts on the page the previous one ends on when its heading and a few rows still fit; a last
  page that would be less than a third full takes rows from the page before. Heights are
  reckoned generously, and a test in Chromium checks the printed page count and that nothing
  overflows.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..errors import ValidationError
from ..trials.fields import sheet_fields
from ..trials.trial import WALK_TESTS, TestName, Trial

#: The width and height of a page block (A4's 210 mm and US Letter's 279.4 mm less 10 mm and half-inch margins).
PAGE_WIDTH_MM, PAGE_HEIGHT_MM = 190.0, 254.0
#: Height of one trial's row, and the least width of a box to write a number in.
ROW_MM, BOX_MM = 8.2, 20.0
#: Running header (title, campaign, QR code) and footer of every page.
HEADER_MM, FOOTER_MM = 22.0, 7.0
#: A block's table header (two lines of column names) with the space after the table, and the line that
#: continues a block on a new page.
TABLE_HEAD_MM, CONTINUED_MM = 11.0, 6.0
#: A block starts on the page the previous one ends on if its heading and this many rows fit.
MIN_ROWS_TO_START = 3
#: Width of a character of the procedure text (8.5 pt DejaVu Sans, with room to spare), and its line height.
TEXT_CHAR_MM, TEXT_LINE_MM = 1.75, 3.9


@dataclass(frozen=True)
class Column:
    """One column of a sheet's table."""

    header: str
    kind: str          # "order" | "ctrl" | "id" | "setting" | "box" | "yesno" | "log" | "tick" | "notes"
    width_mm: float
    css: str = ""      # the class of its cells


_SETTINGS = {TestName.PUSH: [("Pull", 19), ("Hang", 14), ("Set", 13), ("Impulse", 15)],
             TestName.ROTATION: [("Yaw rate", 14), ("Duration", 14), ("Planned rotation", 15)],
             "walk": [("Command", 20), ("Duration", 14), ("Planned distance", 15)]}
_FIXED = {"order": 9.0, "ctrl": 10.0, "id": 30.0, "yesno": 22.0, "log": 32.0, "tick": 11.0}
#: The notes take what is left, and at least a writing box's width.
MIN_NOTES_MM = BOX_MM


def columns(test: str, *, energy: bool, stop_rule: bool, run_order: bool) -> list[Column]:
    """The columns of a ``test`` block: order, (controller), id, settings, the registry's boxes, log, tick, notes.

    Raises :class:`ValidationError` when they do not fit :data:`PAGE_WIDTH_MM` with the notes' least width.
    """
    cols = [Column("#", "order", _FIXED["order"], "order")]
    if run_order:
        cols.append(Column("Ctrl", "ctrl", _FIXED["ctrl"], "ctrl"))
    cols.append(Column("Trial id", "id", _FIXED["id"], "tid"))
    cols += [Column(h, "setting", w, "setting") for h, w in _SETTINGS["walk" if test in WALK_TESTS else test]]
    for f in sheet_fields(test):
        kind = "yesno" if f.kind == "yesno" else "box"
        cols.append(Column(f.sheet, kind, _FIXED["yesno"] if kind == "yesno" else BOX_MM, "box yn" if kind == "yesno"
                           else "box"))
    if energy:
        cols.append(Column("Motor log file", "log", _FIXED["log"], "box log"))
    if stop_rule:
        cols.append(Column("Not run", "tick", _FIXED["tick"], "tick notrun"))
    used = sum(c.width_mm for c in cols)
    if used + MIN_NOTES_MM > PAGE_WIDTH_MM:
        raise ValidationError(f"the {test} trial sheet would be {used + MIN_NOTES_MM:.0f} mm wide, over the "
                              f"{PAGE_WIDTH_MM:.0f} mm of the paper: " + ", ".join(f"{c.header} {c.width_mm:g} mm"
                                                                                   for c in cols)
                              + f", notes {MIN_NOTES_MM:g} mm; drop a sheet box (outcome(sheet=None)) or narrow one")
    return cols + [Column("Notes", "notes", round(PAGE_WIDTH_MM - used, 1), "box notes")]


@dataclass
class Block:
    """The part of one test's block on one page: its rows, and whether it starts there (with its heading)."""

    protocol: str
    test: str
    trials: list[Trial]
    first: bool
    heading_mm: float = 0.0     # the heading's height when ``first`` (title, blanks, procedure, stop rule)

    def height_mm(self) -> float:
        """What it takes on the page."""
        return (self.heading_mm if self.first else CONTINUED_MM) + TABLE_HEAD_MM + len(self.trials) * ROW_MM


@dataclass
class Page:
    """One printed page: blocks of one or more tests."""

    blocks: list[Block] = field(default_factory=list)

    def height_mm(self) -> float:
        """The content's height (without the running header and footer)."""
        return sum(b.height_mm() for b in self.blocks)


#: Room for content on a page.
BODY_MM = PAGE_HEIGHT_MM - HEADER_MM - FOOTER_MM


def text_height_mm(text: str, width_mm: float = PAGE_WIDTH_MM - 5) -> float:
    """The height a paragraph of the procedure takes in its box (generously reckoned), padding included."""
    if not text:
        return 0.0
    per_line = max(1, int(width_mm / TEXT_CHAR_MM))
    return math.ceil(len(text) / per_line) * TEXT_LINE_MM + 3.0


def heading_mm(procedure: str, stop_rule: str) -> float:
    """A block's heading: its title and blanks line, the procedure, the stop rule."""
    return 12.0 + text_height_mm(procedure) + (text_height_mm(stop_rule) + 1.5 if stop_rule else 0.0)


def pack(trials: list[Trial], headings: dict[str, float]) -> list[Page]:
    """Cut ``trials`` (in the order given) into pages; a block is a run of trials of one protocol.

    ``headings``: each protocol's heading height (:func:`heading_mm`).
    """
    runs: list[list[Trial]] = []
    for t in trials:
        if runs and runs[-1][-1].protocol == t.protocol:
            runs[-1].append(t)
        else:
            runs.append([t])
    pages = [Page()]
    for run in runs:
        protocol, first = run[0].protocol, True
        rest = run
        while rest:
            page = pages[-1]
            room = BODY_MM - page.height_mm() - ((headings[protocol] if first else CONTINUED_MM) + TABLE_HEAD_MM)
            fits = int(room // ROW_MM) if room > 0 else 0
            if fits < min(MIN_ROWS_TO_START, len(rest)):
                if page.blocks:
                    pages.append(Page())
                    continue
                fits = max(fits, 1)  # a heading taller than a page: one row beside it, never none
            page.blocks.append(Block(protocol, rest[0].test, rest[:fits], first, headings[protocol]))
            rest, first = rest[fits:], False
    _fill_last(pages, headings)
    return [p for p in pages if p.blocks]


def _fill_last(pages: list[Page], headings: dict[str, float]) -> None:
    """Move rows from the end of the page before into the last page until it is a third full."""
    if len(pages) < 2:
        return
    last, before = pages[-1], pages[-2]
    while last.height_mm() < BODY_MM / 3:
        donor = before.blocks[-1]
        if len(donor.trials) <= MIN_ROWS_TO_START or before.height_mm() - ROW_MM < BODY_MM / 3:
            return
        head = last.blocks[0]
        if head.protocol != donor.protocol or head.first:  # the donor's block continues at the top of the last page
            head = Block(donor.protocol, donor.test, [], False, headings[donor.protocol])
            if last.height_mm() + head.height_mm() + ROW_MM > BODY_MM:
                return
            last.blocks.insert(0, head)
        head.trials.insert(0, donor.trials.pop())
