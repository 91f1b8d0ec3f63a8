"""Simulation of sawbench protocols in MuJoCo (``sawbench simulate``)."""
