"""What a trial's trace says at a glance: duration, fall, energy, tilt, push (``sawbench trace``)."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..logs import energy_of_log
from .energy import trace_step_energy
from .trace import Trace


def tilt_deg(qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
    """Angle between a body's z axis and the vertical (deg) from its quaternion's x and y.

    For a unit quaternion (w, x, y, z) the z component of the body's z axis is
    1 − 2(x² + y²) (the (3, 3) entry of the rotation matrix).
    """
    zz = np.clip(1.0 - 2.0 * (np.asarray(qx, float) ** 2 + np.asarray(qy, float) ** 2), -1.0, 1.0)
    return np.degrees(np.arccos(zz))


def total_power_w(trace: Trace) -> np.ndarray:
    """Σ_j τ_j·ω_j per row (W): the signed total motor power."""
    return np.sum(trace.matrix("torque_nm").astype(float) * trace.matrix("velocity_rad_s"), axis=1)


def push_magnitude_n(trace: Trace) -> np.ndarray:
    """|F| of the push force per row (N)."""
    c = trace.columns
    return np.sqrt(c["push.fx_n"].astype(float) ** 2 + c["push.fy_n"] ** 2 + c["push.fz_n"] ** 2)


def push_impulse_ns(trace: Trace) -> float:
    """∫|F| dt of the push (N·s); the force holds from a row's time to the next row's."""
    t = trace.time_s
    if t.size < 2:
        return 0.0
    return float(np.sum(push_magnitude_n(trace)[:-1] * np.diff(t)))


def summarize_trace(trace: Trace) -> dict[str, Any]:
    """The trial in numbers (plain JSON types); see ``docs/simulate.md`` for each key.

    ``energy_j`` is the work over the energy window (walk to stand command) by the
    trace's work definition, computed as the record's: summed per physics step
    (:func:`sawbench.sim.energy.trace_step_energy`); for a trace of layout 1 (written
    before that) integrated as a hardware log (:func:`sawbench.logs.energy_of_log`), as
    its record was. None for a trial that measured no energy.
    """
    meta, c, t = trace.meta, trace.columns, trace.time_s
    full = trace.full_rows()
    tilt = tilt_deg(c["base.qx"][full], c["base.qy"][full])
    z = c["base.z_m"][full].astype(float)
    xy = np.column_stack([c["base.x_m"][full], c["base.y_m"][full]]).astype(float)
    force = push_magnitude_n(trace)
    power = total_power_w(trace)
    out: dict[str, Any] = {
        "trial_id": meta.get("trial_id"), "test": meta.get("test"), "controller": meta.get("controller"),
        "robot": meta.get("robot"), "status": meta.get("status"), "notes": meta.get("notes") or "",
        "rows": int(t.size), "duration_s": float(t[-1] - t[0]) if t.size else 0.0,
        "fell": bool(meta.get("fell")) or meta.get("error_kind") == "fell",
        "fall_reason": meta.get("fall_reason"), "fall_time_s": meta.get("fall_time_s"),
        "max_tilt_deg": float(tilt.max()) if tilt.size else math.nan,
        "min_base_height_m": float(z.min()) if z.size else math.nan,
        "base_travel_m": float(np.linalg.norm(xy[-1] - xy[0])) if len(xy) else 0.0,
        "push_peak_n": float(force.max()) if force.size else 0.0,
        "push_impulse_ns": push_impulse_ns(trace),
        "peak_power_w": float(power.max()) if power.size else 0.0,
        "contact_fraction": {f: float(np.nanmean(c[f"{f}.contact"][full])) if full.any() else math.nan
                             for f in trace.feet},
        "energy_j": None, "energy_window_s": None, "work_definition": None,
    }
    window = meta.get("energy_window_s")
    if window:
        definition = meta.get("work_definition", "positive_per_joint")
        span = (float(window[0]), float(window[1]))
        if meta.get("layout") == 1:
            result = energy_of_log(trace.motor_log(), span, definition, max_gap_factor=None, log_sha256="")
        else:
            result = trace_step_energy(trace, span, definition)
        out.update(energy_j=result.work_j, energy_window_s=[float(window[0]), float(window[1])],
                   work_definition=definition)
    return out


def format_summary(summary: dict[str, Any]) -> list[str]:
    """The summary as lines for the terminal."""
    s = summary
    fell = "yes" if s["fell"] else "no"
    if s["fall_reason"]:
        fell += f" at {s['fall_time_s']:.2f} s ({s['fall_reason']})"
    lines = [f"trial {s['trial_id']} ({s['test']}, controller {s['controller']}, robot {s['robot']}): {s['status']}"
             + (f" - {s['notes']}" if s["notes"] else ""),
             f"  duration      {s['duration_s']:.3f} s ({s['rows']} rows)",
             f"  fell          {fell}",
             f"  max tilt      {s['max_tilt_deg']:.2f} deg; lowest base {s['min_base_height_m']:.3f} m; "
             f"base moved {s['base_travel_m']:.3f} m",
             f"  push          peak {s['push_peak_n']:.1f} N, impulse {s['push_impulse_ns']:.2f} N·s",
             f"  power         peak {s['peak_power_w']:.1f} W (total motor power)",
             "  foot contact  " + ", ".join(f"{k} {100 * v:.0f} %" for k, v in s["contact_fraction"].items())]
    if s["energy_j"] is not None:
        w = s["energy_window_s"]
        lines.append(f"  energy        {s['energy_j']:.3f} J ({s['work_definition']}, {w[0]:.3f}-{w[1]:.3f} s)")
    else:
        lines.append("  energy        not measured in this trial")
    return lines
