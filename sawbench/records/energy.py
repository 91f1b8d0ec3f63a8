"""Outcomes of a trial measured from its log (``record --log``): energy, and rotation, distance and drift.

:func:`log_fields` reads the log once (:func:`sawbench.logs.read_log_data`) and returns
the record fields it measures for the trial, with the log's hash, the campaign path of
its copy, the window and ``log_method`` (how each value was measured):

- a walk of a campaign with an energy protocol: ``positive_work_j`` and
  ``work_definition`` from the motor samples (CSV, Parquet, roadrunner, bag joint states);
  a log without motor samples is refused, unless its log format says so (``energy: false``
  or ``ros.joint_states: null``), and then the record's ``log_method`` says it was not measured;
- a walk whose log format names a pose source: ``distance_m`` and ``lateral_offset_m``;
- a rotation whose log format names a pose source: ``actual_rotation_deg`` and, with
  feet, ``drift_m`` (without feet the drift is typed: :data:`DRIFT_HINT`).

The values go through the write path's screening like typed ones; a value also typed
for the same trial must agree within the field's tolerance.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..campaign import Campaign
from ..errors import ValidationError
from ..protocols import EnergyProtocol
from ..store import log_store_path
from ..trials.trial import TestName, Trial


def _energy_protocol(campaign: Campaign, trial: Trial) -> EnergyProtocol | None:
    for p in campaign.protocols.values():
        if isinstance(p, EnergyProtocol):
            if trial.test == TestName.ENERGY and p.name == trial.protocol:
                return p
            if trial.test == TestName.VELOCITY and trial.measures_energy:
                return p
    return None


def _energy_waived(fmt) -> str | None:
    """How the log format says its log holds no energy (None: it does not say so)."""
    if fmt is None:
        return None
    if not fmt.energy:
        return "energy: false"
    if fmt.ros.joint_states is None:
        return "ros.joint_states: null"
    return None


#: What to do when a rotation's log gives no drift (the record needs it).
DRIFT_HINT = ("give the drift measured by hand with --set drift_m=METRES (how far the furthest foot ended outside "
              "the circle, 0 if inside), or record the feet in the log: per-body pose topics of the bag "
              "(pose: {source: odometry, feet: [/mocap/left_foot/pose, /mocap/right_foot/pose]}), tf frames "
              "(source: tf, feet: [left_foot, right_foot]) or mocap bodies (source: mocap); see docs/logs.md")


def missing_from_log(trial: Trial, log: str | Path, outcome: dict) -> str | None:
    """Why a done record measured from ``log`` would lack a required outcome, and what to do (None: it does not)."""
    if trial.test == TestName.ROTATION and outcome.get("status", "done") == "done" and outcome.get("drift_m") is None:
        return f"{log} gives the rotation but no drift_m (its pose source has no feet): {DRIFT_HINT}"
    return None


def log_fields(campaign: Campaign, trial: Trial, log: str | Path, window_s: tuple[float, float] | None,
               log_format: str | Path | None = None) -> dict:
    """Measure ``trial``'s outcomes from ``log``; return the record's fields (see the module docstring).

    ``window_s``: the command window (start, end) in the log's seconds; None takes it
    from the log's command column or topic. ``log_format``: the YAML describing the
    log's layout, topic map and pose source.
    """
    from ..logs import load_log_format, measure_rotation, measure_walk, read_log_data

    if not (trial.is_walk or trial.test == TestName.ROTATION):
        raise ValidationError(f"log: trial {trial.trial_id} is a {trial.test} trial; energy is measured on walks, "
                              "rotation and drift on rotations, distance on walks")
    fmt = load_log_format(log_format) if log_format else None
    has_pose = fmt is not None and fmt.pose is not None
    energy = _energy_protocol(campaign, trial) if trial.is_walk else None
    waived = _energy_waived(fmt) if energy is not None else None
    if not has_pose:
        if trial.test == TestName.ROTATION:
            raise ValidationError(f"log: trial {trial.trial_id} is a rotation; its log needs a pose source "
                                  "(pose: in the --log-format YAML, see docs/logs.md)")
        if energy is None or waived:
            raise ValidationError(f"log: trial {trial.trial_id} measures no energy from this log ("
                                  + ("the campaign has no energy protocol with this walk" if energy is None
                                     else f"the log format says {waived}") + ") and the log format names no pose "
                                  "source")
    measure_energy = energy is not None and not waived
    data = read_log_data(log, fmt, need_motors=measure_energy, motors=measure_energy,
                         window_s=window_s if window_s is not None else "command")
    if measure_energy and not data.motor_groups:
        raise ValidationError(
            f"{log}: trial {trial.trial_id} is a walk planned to measure energy ({energy.name}), but this "
            f"{data.kind} log has no motor samples; give its motor log with --log (and the distance with --set "
            "distance_m=...), or set `energy: false` in the log format to store the walk without its energy")
    window, origin = data.window(window_s)
    fields: dict = {}
    methods = [f"window {window[0]:.3f}-{window[1]:.3f} s "
               + (f"from {data.command_from}" if origin == "command" else "as given")]
    if measure_energy:
        try:
            with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused below, by name
                result = data.energy(window, energy.work_definition, energy.required_channels)
        except ValidationError as exc:
            text = str(exc)
            raise ValidationError(text if text.startswith(str(log)) else f"{log}: {text}") from None
        fields.update(positive_work_j=float(result.work_j), work_definition=result.definition)
        methods.append(f"positive_work_j: {result.definition} work of {len(result.motors)} motor(s) from "
                       f"{data.motors_from}")
    elif energy is not None:
        methods.append(f"positive_work_j: not measured, as the log format says ({waived})")
    protocol = campaign.protocols[trial.protocol]
    if has_pose:
        settle = float(getattr(protocol, "settle_after_s", 0.0))
        if trial.test == TestName.ROTATION:
            pose = measure_rotation(data.pose, window, float(protocol.circle_diameter_m), settle)
        else:
            pose = measure_walk(data.pose, window, float(trial.velocity_x_m_s or 0.0),
                                float(trial.velocity_y_m_s or 0.0), settle)
        fields.update(pose.values)
        methods.append(pose.method)
    fields.update(log_sha256=data.sha256, log_file=log_store_path(data.path, data.sha256),
                  window_s=(float(window[0]), float(window[1])),
                  log_method="; ".join(methods + data.notes))
    return fields
