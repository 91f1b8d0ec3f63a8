"""Printable HTML trial sheets: one per test and controller, and one in run order.

The sheets are paginated here, not by the browser: a fixed number of rows per page
(:data:`ROWS_FIRST_PAGE` on the first page of a test, which also holds the procedure,
:data:`ROWS_PER_PAGE` on the others), each page its own block with a running header
(campaign folder and id, test, controller, "page n of m") and footer. Print engines
differ in what they honour of CSS paged media (Chromium prints no page counters in
``@page`` margin boxes), so a page count fixed when the sheet is written is the one
that every browser prints the same. Rows have a fixed height and trial ids one line
(an id of a long controller name breaks once, within the row), so a page always fits
on A4 and on US Letter; a test in Chromium checks the printed page count.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..protocols import PushProtocol
from ..protocols.models import G_M_S2 as G
from ..templating import render
from ..trials.trial import Trial

STOP_RULE_TEXT = {
    "first_failure": "Stop testing an impulse at its first failure: once the robot falls in a trial of a "
                     "condition, skip the remaining repeats of that condition (record them as not run).",
    "escalation": "Stop at the first failure, and also skip every stronger impulse in the same direction "
                  "and duration once one fails.",
    "none": "Run every planned trial, whatever the outcome.",
}
#: How to rig each direction (x: the way the robot faces; y: its left).
_DIR_TEXT = {"+x": "+x (pull forward)", "-x": "-x (pull backward)",
             "+y": "+y (pull to its left)", "-y": "-y (pull to its right)"}


def setting_texts(trial: Trial) -> list[str]:
    """The settings to apply for a trial, in words (one string per sheet column)."""
    t = trial
    if t.is_search_slot:  # the search chooses the force
        return [_DIR_TEXT[t.direction], f"force chosen by the search (step {t.search_step})",
                f"set {t.duration_ms:g} ms", "-"]
    if t.test == "push":
        weight = f"{t.mass_kg:g} kg" if t.mass_kg is not None else f"{t.force_n / G:.2f} kg"
        return [_DIR_TEXT[t.direction], f"hang {weight} ({t.force_n:.1f} N)", f"set {t.duration_ms:g} ms",
                f"{t.impulse_ns:.1f} N·s"]
    if t.test == "rotation":
        return [f"{t.omega_rad_s:g} rad/s", f"{t.duration_s:g} s", f"{t.commanded_rotation_deg:.1f}°"]
    return [f"vx {t.velocity_x_m_s:g} m/s, vy {t.velocity_y_m_s:g} m/s", f"{t.duration_s:g} s",
            f"{t.commanded_distance_m:.2f} m"]


def sheet_layout(test: str, protocol, energy: bool) -> dict:
    """Title, column headers, boxes to fill and the procedure text of a test's sheet."""
    if test == "push":
        return dict(title="Push trials (standing fall percentage)",
                    setting_headers=["Direction to rig", "Weight to hang", "Duration on device", "Impulse"],
                    boxes=["Fell?", "Steps taken"], yes_no_box="Fell?",
                    procedure=(f"Command stand; wait {protocol.settle_s:g} s; fire the applicator with the rope at "
                               f"{protocol.rope_height_m * 100:.0f} cm. The trial fails if the robot falls within "
                               f"{protocol.recovery_window_s:g} s after the push."))
    if test == "rotation":
        return dict(title="Rotation trials (in-place rotation accuracy)",
                    setting_headers=["Yaw rate", "Duration", "Commanded rotation"],
                    boxes=["Actual rotation (deg)", "Angle error (deg)", "Drift (m)"], yes_no_box="",
                    procedure=(f"Stand in the middle of the {protocol.circle_diameter_m:.4g} m circle, facing the "
                               f"mark. Command stand; wait {protocol.settle_s:g} s; command the yaw rate for the "
                               "duration, then stand; after "
                               f"{protocol.settle_after_s:g} s measure the rotation (counter-clockwise +) and the "
                               "distance of the furthest foot outside the circle (0 if inside)."))
    boxes = ["Distance (m)", "Lateral offset (m)"] + (["Positive work (J)"] if energy else [])
    return dict(title="Walk trials (velocity accuracy" + (" and energy)" if energy else ")"),
                setting_headers=["Command", "Duration", "Commanded distance"], boxes=boxes, yes_no_box="",
                procedure=(f"Command stand; wait {protocol.settle_s:g} s; command the velocity for the duration, "
                           "then stand; after "
                           f"{protocol.settle_after_s:g} s measure the distance along the commanded direction "
                           "(negative if it went backwards) and the sideways offset (left +)."
                           + (" Keep the motor log of the walk for the energy metric." if energy else "")))


#: Rows of the first page of a test (it also holds the procedure and the stop rule).
ROWS_FIRST_PAGE = 20
#: Rows of every other page.
ROWS_PER_PAGE = 30
#: File name of the run-order sheet. Per-controller sheets are ``{protocol}-{controller}.html``
#: and so always hold a '-'; this name has none, so it never collides with one of them.
RUN_ORDER_SHEET = "run_order.html"

#: Column headers of the sheets' settings, per test: shorter than the forms' headers so
#: that every row stays on one line.
_SHEET_SETTING_HEADERS = {"push": ["Pull", "Hang", "Set", "Impulse"],
                          "rotation": ["Yaw rate", "Duration", "Commanded rotation"],
                          "walk": ["Command", "Duration", "Commanded distance"]}
#: The direction to pull, as printed in a sheet's "Pull" column.
_SHEET_DIR_TEXT = {"+x": "+x forward", "-x": "-x backward", "+y": "+y left", "-y": "-y right"}


def sheet_setting_texts(trial: Trial) -> list[str]:
    """The settings of a trial as printed in a sheet's columns (compact, one line each)."""
    t = trial
    if t.is_search_slot:  # the search chooses the force
        return [_SHEET_DIR_TEXT[t.direction], f"search step {t.search_step}", f"{t.duration_ms:g} ms", "-"]
    if t.test == "push":
        weight = f"{t.mass_kg:g} kg" if t.mass_kg is not None else f"{t.force_n / G:.2f} kg"
        return [_SHEET_DIR_TEXT[t.direction], weight, f"{t.duration_ms:g} ms", f"{t.impulse_ns:.1f} N·s"]
    if t.test == "rotation":
        return [f"{t.omega_rad_s:g} rad/s", f"{t.duration_s:g} s", f"{t.commanded_rotation_deg:.1f}°"]
    return [f"vx {t.velocity_x_m_s:g}, vy {t.velocity_y_m_s:g} m/s", f"{t.duration_s:g} s",
            f"{t.commanded_distance_m:.2f} m"]


@dataclass
class SheetPage:
    """One printed page of a sheet: the trials it lists and what its header says."""

    number: int
    test: str
    protocol: str
    rows: list[dict]
    controllers: list[str]
    first_of_block: bool
    layout: dict = field(repr=False, default_factory=dict)


def paginate(trials: list[Trial], rows_first: int = ROWS_FIRST_PAGE, rows_per_page: int = ROWS_PER_PAGE
             ) -> list[tuple[bool, list[Trial]]]:
    """Cut trials (in the order given) into pages: ``(first_of_block, trials)`` per page.

    A block is a run of consecutive trials of one protocol; each block starts a new page,
    whose first page holds ``rows_first`` rows and the others ``rows_per_page``.
    """
    if rows_first < 1 or rows_per_page < 1:
        raise ValueError("rows per page must be at least 1")
    pages: list[tuple[bool, list[Trial]]] = []
    block: list[Trial] = []

    def flush() -> None:
        if block:
            pages.append((True, block[:rows_first]))
            rest = block[rows_first:]
            pages.extend((False, rest[i:i + rows_per_page]) for i in range(0, len(rest), rows_per_page))

    for t in trials:
        if block and t.protocol != block[-1].protocol:
            flush()
            block = []
        block.append(t)
    flush()
    return pages


def sheet_pages(campaign, trials: list[Trial]) -> list[SheetPage]:
    """The pages of a sheet listing ``trials`` in this order, with the rows' printed texts.

    A row is marked ``new_condition`` when its condition differs from the previous trial's
    and ``switch`` when its controller does (the first row of the sheet is neither).
    """
    pages = []
    prev: Trial | None = None
    energy = {t.protocol for t in trials if t.takes_energy}
    for first, chunk in paginate(trials):
        protocol = campaign.protocols[chunk[0].protocol]
        test = chunk[0].test
        layout = sheet_layout(test, protocol, protocol.name in energy)
        layout["setting_headers"] = _SHEET_SETTING_HEADERS["walk" if test in ("velocity", "energy") else test]
        layout["stop_rule_text"] = STOP_RULE_TEXT[protocol.stop_rule] if isinstance(protocol, PushProtocol) else ""
        rows = []
        for t in chunk:
            head = f"{t.test}-{t.controller}-"  # where a long id may break: before its condition
            rows.append({"order": t.order, "trial_id": t.trial_id, "controller": t.controller,
                         "id_head": head, "id_tail": t.trial_id[len(head):],
                         "settings": sheet_setting_texts(t),
                         "new_condition": prev is not None and t.condition_id != prev.condition_id,
                         "switch": prev is not None and t.controller != prev.controller})
            prev = t
        controllers = list(dict.fromkeys(t.controller for t in chunk))
        pages.append(SheetPage(len(pages) + 1, test, protocol.name, rows, controllers, first, layout))
    return pages


def render_sheet(campaign, trials: list[Trial], *, folder_name: str, run_order: bool) -> str:
    """The HTML of one sheet listing ``trials`` (in run order), paginated.

    ``folder_name`` is the campaign folder the footer tells to record into (the final
    name, also when the sheet is written in a staging folder); ``run_order`` adds the
    controller column of a sheet that interleaves controllers.
    """
    trials = sorted(trials, key=lambda t: t.order)
    pages = sheet_pages(campaign, trials)
    return render("trial_sheet.html.j2", campaign=campaign, pages=pages, n_pages=len(pages),
                  folder_name=folder_name, run_order=run_order, ids=id_layout(trials),
                  controllers=list(dict.fromkeys(t.controller for t in trials)))


def _fit_pt(n_chars: int, full_pt: float, full_chars: int, min_pt: float) -> float:
    """A font size that keeps ``n_chars`` in the width ``full_chars`` take at ``full_pt``."""
    return round(max(min_pt, min(full_pt, full_pt * full_chars / max(n_chars, 1))), 2)


#: Trial ids up to this long are printed on one line; longer ones (long controller names)
#: may break after the controller name. The paper's longest, ``velocity-b-1mps-0mps-10s-r1``,
#: has 27 characters.
ONE_LINE_ID_CHARS = 28


def id_layout(trials: list[Trial]) -> dict:
    """How the trial id and controller columns print: ``ctrl_pt``, the controller's font size
    (full for names of up to three letters, smaller for longer ones), and ``wrap_ids``, whether
    an id may take a second line (only when one is longer than :data:`ONE_LINE_ID_CHARS`)."""
    return {"ctrl_pt": _fit_pt(max((len(t.controller) for t in trials), default=0), 10.0, 3, 7.0),
            "wrap_ids": max((len(t.trial_id) for t in trials), default=0) > ONE_LINE_ID_CHARS}


def write_sheets(campaign, out_dir: Path, folder_name: str | None = None) -> list[Path]:
    """Render the sheets into ``out_dir``; returns the paths.

    One sheet per (protocol, controller), ``{protocol}-{controller}.html``, and, when the
    campaign has several controllers, :data:`RUN_ORDER_SHEET` with every trial in the order
    of ``schedule.csv`` (the controllers interleaved as they are run). ``folder_name`` is
    the campaign folder's name printed in the footers (default: the folder the campaign
    was loaded from).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    folder_name = folder_name or campaign.path.name
    schedule = sorted(campaign.schedule, key=lambda r: r.order)
    written = []
    groups: dict[tuple[str, str], list[Trial]] = {}
    for row in schedule:
        groups.setdefault((row.protocol, row.controller), []).append(row)
    for (pname, controller), rows in groups.items():
        path = out_dir / f"{pname}-{controller}.html"
        path.write_text(render_sheet(campaign, rows, folder_name=folder_name, run_order=False), encoding="utf-8")
        written.append(path)
    if len(campaign.controllers) > 1:
        path = out_dir / RUN_ORDER_SHEET
        path.write_text(render_sheet(campaign, schedule, folder_name=folder_name, run_order=True), encoding="utf-8")
        written.append(path)
    return written
