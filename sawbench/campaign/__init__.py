"""Campaigns: protocols x controllers expanded into an ordered schedule of trials."""
from .folder import RESULT_COLUMNS, Campaign, load_campaign, plan_campaign
from ..trials.trial import SCHEDULE_COLUMNS, Trial
from .schedule import build_schedule
from .stoprules import trials_to_skip

__all__ = ["RESULT_COLUMNS", "SCHEDULE_COLUMNS", "Campaign", "Trial", "build_schedule", "load_campaign",
           "plan_campaign", "trials_to_skip"]
