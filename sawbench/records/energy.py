"""Outcomes of a trial measured from its log (``record --log``): energy, and rotation, distance and drift.

:func:`log_fields` reads the log once (:func:`sawbench.logs.read_log_data`) and returns
the record fields it measures for the trial, with the log's hash, the campaign path of
its copy, the window and ``log_method`` (how each value was measured):

- a walk of a campaign with an energy protocol: ``positive_work_j`` and
  ``work_definition`` from the motor samples (CSV, Parquet, roadrunner, bag joint states);
- a walk whose log format names a pose source: ``distance_m`` and ``lateral_offset_m``;
- a rotation whose log format names a pose source: ``actual_rotation_deg`` and, with
  feet, ``drift_m``.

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
from ..trials.trial import Trial


def _energy_protocol(campaign: Campaign, trial: Trial) -> EnergyProtocol | None:
    for p in campaign.protocols.values():
        if isinstance(p, EnergyProtocol):
            if trial.test == "energy" and p.name == trial.protocol:
                return p
            if trial.test == "velocity" and trial.measures_energy:
                return p
    return None


def log_fields(campaign: Campaign, trial: Trial, log: str | Path, window_s: tuple[float, float] | None,
               log_format: str | Path | None = None) -> dict:
    """Measure ``trial``'s outcomes from ``log``; return the record's fields (see the module docstring).

    ``window_s``: the command window (start, end) in the log's seconds; None takes it
    from the log's command column or topic. ``log_format``: the YAML describing the
    log's layout, topic map and pose source.
    """
    from ..logs import load_log_format, measure_rotation, measure_walk, read_log_data

    if not (trial.is_walk or trial.test == "rotation"):
        raise ValidationError(f"log: trial {trial.trial_id} is a {trial.test} trial; energy is measured on walks, "
                              "rotation and drift on rotations, distance on walks")
    fmt = load_log_format(log_format) if log_format else None
    has_pose = fmt is not None and fmt.pose is not None
    energy = _energy_protocol(campaign, trial) if trial.is_walk else None
    if not has_pose:
        if trial.test == "rotation":
            raise ValidationError(f"log: trial {trial.trial_id} is a rotation; its log needs a pose source "
                                  "(pose: in the --log-format YAML, see docs/logs.md)")
        if energy is None:
            raise ValidationError(f"log: trial {trial.trial_id} does not measure energy (the campaign has no energy "
                                  "protocol with this walk) and the log format names no pose source")
    data = read_log_data(log, fmt, need_motors=energy is not None and not has_pose, motors=energy is not None)
    window, origin = data.window(window_s)
    fields: dict = {}
    methods = [f"window {window[0]:.3f}-{window[1]:.3f} s "
               + (f"from {data.command_from}" if origin == "command" else "as given")]
    if energy is not None and data.motor_groups:
        try:
            with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused below, by name
                result = data.energy(window, energy.work_definition, energy.required_channels)
        except ValidationError as exc:
            text = str(exc)
            raise ValidationError(text if text.startswith(str(log)) else f"{log}: {text}") from None
        fields.update(positive_work_j=float(result.work_j), work_definition=result.definition)
        methods.append(f"positive_work_j: {result.definition} work of {len(result.motors)} motor(s) from "
                       f"{data.motors_from}")
    protocol = campaign.protocols[trial.protocol]
    if has_pose:
        settle = float(getattr(protocol, "settle_after_s", 0.0))
        if trial.test == "rotation":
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
