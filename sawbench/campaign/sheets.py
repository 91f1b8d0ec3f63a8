"""Printable HTML trial sheets: one per test and controller, and one in run order.

The sheets are paginated here, not by the browser (:mod:`sawbench.campaign.sheet_pages`
lays the columns and pages out in millimetres): each page is its own block with a running
header (campaign folder and id, the tests and controllers on it, "page n of m", a QR code
that opens the form of the page's next trial to run) and footer. Print engines differ in what
they honour of CSS paged media (Chromium prints no page counters in ``@page`` margin boxes), so
a page count fixed when the sheet is written is the one that every browser prints the same.
Rows have a fixed height, and trial ids take two lines (test and controller, then the
condition), so a page always fits on A4 and on US Letter; a test in Chromium checks it.

The writing boxes come from the field registry (``outcome(sheet=...)``); where a walk measures
energy, a box for the motor log's file name. The sheets ``plan`` writes do not know the address
of ``sawbench serve``; the same sheets printed from its *Sheets* page carry the QR codes.
"""
from __future__ import annotations

from pathlib import Path

from ..protocols import PushProtocol
from ..protocols.models import G_M_S2 as G
from ..templating import render
from ..trials.trial import TestName, Trial, id_parts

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
    if t.test == TestName.PUSH:
        weight = f"{t.mass_kg:g} kg" if t.mass_kg is not None else f"{t.force_n / G:.2f} kg"
        return [_DIR_TEXT[t.direction], f"hang {weight} ({t.force_n:.1f} N)", f"set {t.duration_ms:g} ms",
                f"{t.impulse_ns:.1f} N·s"]
    if t.test == TestName.ROTATION:
        return [f"{t.omega_rad_s:g} rad/s", f"{t.duration_s:g} s", f"{t.commanded_rotation_deg:.1f}°"]
    return [f"vx {t.velocity_x_m_s:g} m/s, vy {t.velocity_y_m_s:g} m/s", f"{t.duration_s:g} s",
            f"{t.commanded_distance_m:.2f} m"]


def sheet_layout(test: str, protocol, energy: bool) -> dict:
    """Title, the settings' headers (as the forms show them) and the procedure text of a test's sheet."""
    if test == TestName.PUSH:
        return dict(title="Push trials (standing fall percentage)",
                    setting_headers=["Direction to rig", "Weight to hang", "Duration on device", "Impulse"],
                    procedure=(f"Command stand; wait {protocol.settle_s:g} s; fire the applicator with the rope at "
                               f"{protocol.rope_height_m * 100:.0f} cm. The trial fails if the robot falls within "
                               f"{protocol.recovery_window_s:g} s after the push."))
    if test == TestName.ROTATION:
        return dict(title="Rotation trials (in-place rotation accuracy)",
                    setting_headers=["Yaw rate", "Duration", "Commanded rotation"],
                    procedure=(f"Stand in the middle of the {protocol.circle_diameter_m:.4g} m circle, facing the "
                               f"mark. Command stand; wait {protocol.settle_s:g} s; command the yaw rate for the "
                               "duration, then stand; after "
                               f"{protocol.settle_after_s:g} s measure the rotation (counter-clockwise +) and the "
                               "distance of the furthest foot outside the circle (0 if inside)."))
    return dict(title="Walk trials (velocity accuracy" + (" and energy)" if energy else ")"),
                setting_headers=["Command", "Duration", "Commanded distance"],
                procedure=(f"Command stand; wait {protocol.settle_s:g} s; command the velocity for the duration, "
                           "then stand; after "
                           f"{protocol.settle_after_s:g} s measure the distance along the commanded direction "
                           "(negative if it went backwards) and the sideways offset (left +)."
                           + (" Keep the motor log of the walk and write its file name: the energy is computed "
                              "from it." if energy else "")))


#: File name of the run-order sheet. Per-controller sheets are ``{protocol}-{controller}.html``
#: and so always hold a '-'; this name has none, so it never collides with one of them.
RUN_ORDER_SHEET = "run_order.html"

#: The direction to pull, as printed in a sheet's "Pull" column.
_SHEET_DIR_TEXT = {"+x": "+x forward", "-x": "-x backward", "+y": "+y left", "-y": "-y right"}


def sheet_setting_texts(trial: Trial) -> list[str]:
    """The settings of a trial as printed in a sheet's columns (compact, one line each)."""
    t = trial
    if t.is_search_slot:  # the search chooses the force
        return [_SHEET_DIR_TEXT[t.direction], f"search step {t.search_step}", f"{t.duration_ms:g} ms", "-"]
    if t.test == TestName.PUSH:
        weight = f"{t.mass_kg:g} kg" if t.mass_kg is not None else f"{t.force_n / G:.2f} kg"
        return [_SHEET_DIR_TEXT[t.direction], weight, f"{t.duration_ms:g} ms", f"{t.impulse_ns:.1f} N·s"]
    if t.test == TestName.ROTATION:
        return [f"{t.omega_rad_s:g} rad/s", f"{t.duration_s:g} s", f"{t.commanded_rotation_deg:.1f}°"]
    return [f"vx {t.velocity_x_m_s:g}, vy {t.velocity_y_m_s:g} m/s", f"{t.duration_s:g} s",
            f"{t.commanded_distance_m:.2f} m"]


def _row(t: Trial, prev: Trial | None) -> dict:
    head = f"{t.test}-{t.controller}-"  # the id's first line; the condition and repeat on the second
    return {"order": t.order, "trial_id": t.trial_id, "controller": t.controller, "id_head": head,
            "id_tail": id_parts(t.trial_id[len(head):]), "settings": sheet_setting_texts(t),
            "new_condition": prev is not None and t.condition_id != prev.condition_id,
            "switch": prev is not None and t.controller != prev.controller}


def sheet_pages(campaign, trials: list[Trial], *, run_order: bool) -> list[dict]:
    """The pages of a sheet listing ``trials`` in this order: per page its blocks, each with its
    columns, its heading (on the block's first page) and its rows' printed texts.

    A row is marked ``new_condition`` when its condition differs from the previous trial's and
    ``switch`` when its controller does (the first row of the sheet is neither).
    """
    from .sheet_pages import columns, heading_mm, pack
    energy = {t.protocol for t in trials if t.takes_energy}
    layouts, headings = {}, {}
    for name in dict.fromkeys(t.protocol for t in trials):
        protocol = campaign.protocols[name]
        test = next(t.test for t in trials if t.protocol == name)
        layout = sheet_layout(test, protocol, name in energy)
        layout["stop_rule_text"] = STOP_RULE_TEXT[protocol.stop_rule] if isinstance(protocol, PushProtocol) else ""
        stops = isinstance(protocol, PushProtocol) and protocol.stop_rule not in ("none",)
        layout["columns"] = columns(test, energy=name in energy, stop_rule=stops, run_order=run_order)
        layouts[name], headings[name] = layout, heading_mm(layout["procedure"], layout["stop_rule_text"])
    previous = {t.trial_id: p for p, t in zip([None] + trials[:-1], trials)}
    pages = []
    for number, page in enumerate(pack(trials, headings), start=1):
        blocks = [{"protocol": b.protocol, "test": b.test, "first": b.first, "layout": layouts[b.protocol],
                   "rows": [_row(t, previous[t.trial_id]) for t in b.trials]} for b in page.blocks]
        rows = [t for b in page.blocks for t in b.trials]
        pages.append({"number": number, "blocks": blocks, "tests": list(dict.fromkeys(b.test for b in page.blocks)),
                      "controllers": list(dict.fromkeys(t.controller for t in rows)),
                      "orders": (rows[0].order, rows[-1].order)})
    return pages


def render_sheet(campaign, trials: list[Trial], *, folder_name: str, run_order: bool,
                 base_url: str | None = None) -> str:
    """The HTML of one sheet listing ``trials`` (in run order), paginated.

    ``folder_name`` is the campaign folder the footer tells to record into (the final
    name, also when the sheet is written in a staging folder); ``run_order`` adds the
    controller column of a sheet that interleaves controllers. ``base_url``: the address of
    ``sawbench serve`` (its origin); each page then carries a QR code of
    ``BASE/next?from=A&to=B``, the form of the page's first trial still to run.
    """
    trials = sorted(trials, key=lambda t: t.order)
    pages = sheet_pages(campaign, trials, run_order=run_order)
    if base_url:
        from markupsafe import Markup
        for p in pages:
            p["url"] = f"{base_url.rstrip('/')}/next?from={p['orders'][0]}&to={p['orders'][1]}"
            p["qr"] = Markup(qr_svg(p["url"], scale=2, title="the form of this page's next trial"))
    return render("trial_sheet.html.j2", campaign=campaign, pages=pages, n_pages=len(pages),
                  folder_name=folder_name, run_order=run_order, served=bool(base_url),
                  controllers=list(dict.fromkeys(t.controller for t in trials)),
                  title=sheet_title(campaign, trials, run_order), ctrl_pt=ctrl_font_pt(trials),
                  id_pt=id_font_pt(trials))


#: The longest condition-and-repeat part of a trial id that prints at the full 7.5 pt in its column.
ID_TAIL_CHARS = 16


def id_font_pt(trials: list[Trial]) -> float:
    """The font size of the ids' second line: 7.5 pt for up to :data:`ID_TAIL_CHARS` characters (e.g.
    ``+x-100N-200ms-r1``), smaller for longer ones (decimals of a force, at least 5.5 pt, then on two lines)."""
    n = max((len(t.trial_id) - len(f"{t.test}-{t.controller}-") for t in trials), default=0)
    return round(max(5.5, min(7.5, 7.5 * ID_TAIL_CHARS / max(n, 1))), 2)


def ctrl_font_pt(trials: list[Trial]) -> float:
    """The controller column's font size: 8 pt for names of up to three letters (with the switch mark),
    smaller for longer ones (at least 5.5 pt; a longer name takes two lines of its row)."""
    n = max((len(t.controller) for t in trials), default=0) + 2  # "⇒ " marks a switch
    return round(max(5.5, min(8.0, 8.0 * 5 / n)), 2)


def qr_svg(url: str, scale: int = 4, title: str = "address of this page") -> str:
    """The QR code of ``url`` as inline SVG markup (no script, no style attribute), drawn by segno.

    segno, a maintained and dependency-free encoder, rather than code of our own: the QR
    standard's Reed-Solomon coding and masking are easy to get subtly wrong.
    """
    import segno
    return segno.make(url, error="m", micro=False).svg_inline(scale=scale, border=4, dark="#000", light="#fff",
                                                              title=title)


def sheet_title(campaign, trials: list[Trial], run_order: bool) -> str:
    """The sheet's title: its test's, or "Trial sheet: run order"."""
    if run_order:
        return "Trial sheet: run order"
    first = trials[0]
    return sheet_layout(first.test, campaign.protocols[first.protocol], first.takes_energy)["title"]


def sheet_groups(campaign) -> dict[str, tuple[list[Trial], bool]]:
    """Every sheet of the campaign by file name: (its trials in run order, whether it is the run-order sheet).

    One sheet per (protocol, controller), ``{protocol}-{controller}.html``, and, when the
    campaign has several controllers, :data:`RUN_ORDER_SHEET` with every trial in the order
    of ``schedule.csv`` (the controllers interleaved as they are run).
    """
    schedule = sorted(campaign.schedule, key=lambda r: r.order)
    groups: dict[str, tuple[list[Trial], bool]] = {}
    for row in schedule:
        groups.setdefault(f"{row.protocol}-{row.controller}.html", ([], False))[0].append(row)
    if len(campaign.controllers) > 1:
        groups[RUN_ORDER_SHEET] = (schedule, True)
    return groups


def write_sheets(campaign, out_dir: Path, folder_name: str | None = None) -> list[Path]:
    """Render every sheet (:func:`sheet_groups`) into ``out_dir``; returns the paths.

    ``folder_name`` is the campaign folder's name printed in the footers (default: the
    folder the campaign was loaded from).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    folder_name = folder_name or campaign.path.name
    written = []
    for name, (rows, run_order) in sheet_groups(campaign).items():
        path = out_dir / name
        path.write_text(render_sheet(campaign, rows, folder_name=folder_name, run_order=run_order), encoding="utf-8")
        written.append(path)
    return written
