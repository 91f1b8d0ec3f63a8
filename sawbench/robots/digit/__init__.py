"""Digit V3 robot profile and roadrunner controller specs (data files)."""
