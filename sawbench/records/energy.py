"""Energy outcome of a walk trial computed from its motor log (``record --log``)."""
from __future__ import annotations

from pathlib import Path

from ..campaign import Campaign
from ..errors import ValidationError
from ..protocols import EnergyProtocol
from .store import log_store_path


def _energy_protocol(campaign: Campaign, row: dict) -> EnergyProtocol | None:
    for p in campaign.protocols.values():
        if isinstance(p, EnergyProtocol):
            if row["test"] == "energy" and p.name == row["protocol"]:
                return p
            if row["test"] == "velocity" and row.get("measures_energy") == "true":
                return p
    return None


def energy_fields(campaign: Campaign, trial_id: str, log: str | Path, window_s: tuple[float, float] | None,
                  log_format: str | Path | None = None) -> dict:
    """Compute the work of a walk trial from ``log``; return the record's energy fields.

    The work definition and required channels come from the campaign's energy
    protocol. ``log_file`` names where :func:`sawbench.records.record_trial` (given
    ``log=``) keeps the copy of the log, inside the campaign.
    """
    from ..logs import compute_energy, load_log_format

    row = campaign.trial(trial_id)
    if row["test"] not in ("velocity", "energy"):
        raise ValidationError(f"--log: trial {trial_id} is a {row['test']} trial; energy is measured on walks")
    protocol = _energy_protocol(campaign, row)
    if protocol is None:
        raise ValidationError(f"--log: trial {trial_id} does not measure energy (the campaign has no energy "
                              "protocol with this walk)")
    fmt = load_log_format(log_format) if log_format else None
    result = compute_energy(log, window_s, definition=protocol.work_definition, fmt=fmt,
                            required_channels=protocol.required_channels)
    fields = result.record_fields()
    fields["window_s"] = tuple(float(x) for x in fields["window_s"])
    fields["positive_work_j"] = float(fields["positive_work_j"])
    fields["log_file"] = log_store_path(Path(log), fields["log_sha256"])
    return fields
