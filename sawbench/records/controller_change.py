"""Which controller is on the robot: the trial recorded last, and the warning when the next trial needs another.

The browser forms and the terminal walk both compare the trial about to be run with the
last trial recorded *from this device* (the browser's cookie, the walk's own session) and
with the last trial recorded in the campaign by anyone, not with the trial before it in run
order: a scope change, a re-run or a second device all change what the robot last ran.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..campaign import Campaign
from ..errors import CampaignError
from ..store import FRAME_FIELDS, Store
from ..trials.trial import Trial


def is_rule_made(status: str, notes: str | None) -> bool:
    """Whether a record is one the stop rule wrote (a not-run naming the fall, or a re-offer)."""
    return status == "pending" or (status == "not_run" and str(notes or "").startswith("stop rule "))


def last_recorded(campaign: Campaign, store: Store | None = None) -> Trial | None:
    """The trial recorded last in the campaign (None before the first record).

    What people (or the simulation) entered counts; the stop rule's own records do not:
    they say nothing about the controller on the robot.
    """
    if store is None:
        with Store.open(campaign.path) as opened:
            return last_recorded(campaign, opened)
    i = {f: FRAME_FIELDS.index(f) for f in ("trial_id", "status", "recorded_at", "notes")}
    entered = [r for r in store.current_rows() if not is_rule_made(r[i["status"]], r[i["notes"]])]
    if not entered:
        return None
    return trial_or_none(campaign, max(entered, key=lambda r: str(r[i["recorded_at"]]))[i["trial_id"]])


def trial_or_none(campaign: Campaign, trial_id: str | None) -> Trial | None:
    """The campaign's trial ``trial_id`` (None for no id or an unknown one: an old cookie, another campaign's)."""
    if not trial_id:
        return None
    try:
        return campaign.trial(trial_id)
    except CampaignError:
        return None


@dataclass(frozen=True)
class ControllerChange:
    """The trial about to run needs another controller than the robot last ran (per what was recorded)."""

    now: str
    device: Trial | None     # the last trial recorded from this device, when its controller differs
    campaign: Trial | None   # the last trial recorded in the campaign, when its controller differs

    def lines(self) -> list[str]:
        """The warning's detail: what was recorded last, from this device and in the campaign."""
        out = []
        if self.device is not None:
            out.append(f"Last recorded from this device: {self.device.controller} ({self.device.trial_id}).")
        if self.campaign is not None:
            out.append(f"Last recorded in the campaign: {self.campaign.controller} ({self.campaign.trial_id}).")
        return out


def controller_change(trial: Trial, device_last: Trial | None, campaign_last: Trial | None) -> ControllerChange | None:
    """The warning for ``trial`` (None when both the device's and the campaign's last trial ran its controller)."""
    device = device_last if device_last is not None and device_last.controller != trial.controller else None
    other = campaign_last if campaign_last is not None and campaign_last.controller != trial.controller else None
    if other is not None and device is not None and other.controller == device.controller:
        other = None  # it says nothing more than the device's last trial
    if device is None and other is None:
        return None
    return ControllerChange(trial.controller, device, other)
