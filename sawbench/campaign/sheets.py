"""Printable HTML trial sheets, one per test and controller."""
from __future__ import annotations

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


def write_sheets(campaign, out_dir: Path) -> list[Path]:
    """Render one sheet per (test, controller) into ``out_dir``; returns the paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    groups: dict[tuple[str, str, str], list[Trial]] = {}
    for row in sorted(campaign.schedule, key=lambda r: r.order):
        groups.setdefault((row.protocol, row.test, row.controller), []).append(row)
    for (pname, test, controller), rows in groups.items():
        protocol = campaign.protocols[pname]
        energy = any(r.takes_energy for r in rows)
        layout = sheet_layout(test, protocol, energy)
        prev = None
        view = []
        for r in rows:
            view.append({"order": r.order, "trial_id": r.trial_id, "settings": setting_texts(r),
                         "new_condition": r.condition_id != prev})
            prev = r.condition_id
        stop = STOP_RULE_TEXT[protocol.stop_rule] if isinstance(protocol, PushProtocol) else ""
        html = render("trial_sheet.html.j2", campaign=campaign, controller=controller, test=test,
                      protocol=protocol, rows=view, stop_rule_text=stop, **layout)
        path = out_dir / f"{pname}-{controller}.html"
        path.write_text(html, encoding="utf-8")
        written.append(path)
    return written
