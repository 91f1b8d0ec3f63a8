"""Energy outcome of a walk trial computed from its motor log (``record --log``)."""
from __future__ import annotations

from pathlib import Path

from ..campaign import Campaign
from ..errors import ValidationError
from ..protocols import EnergyProtocol
from .store import Store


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
    """Compute the work of a walk trial from ``log``, keep a copy of the log, return record fields.

    The work definition and required channels come from the campaign's energy
    protocol. The log is copied into the campaign (content-addressed) before anything
    is recorded, so the record always points at a file that exists.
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
    with Store.open(campaign.path) as store:
        digest, rel = store.store_log(log)
    if digest != fields["log_sha256"]:
        raise ValidationError(f"{log}: the file changed while it was read; try again")
    fields["window_s"] = tuple(float(x) for x in fields["window_s"])
    fields["positive_work_j"] = float(fields["positive_work_j"])
    fields["log_file"] = rel
    return fields
