"""Booster T1 robot profile and walking-policy spec (data files)."""
