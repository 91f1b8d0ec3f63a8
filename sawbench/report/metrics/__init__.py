"""Metrics: the records of a campaign turned into the paper's five metrics.

Per test: the prepared rows (``frame``), success per push condition (``push``), impulse
tolerance per side (``tolerance``, ``search_tolerance``), rotation, velocity and energy
tables (``continuous``), the per-trial values every comparison reads (``values``), the
metric registry that declares each verdict metric once (``registry``), the campaigns'
headers and labels (``campaigns``), and the warnings a report shows first (``checks``).

May import: ``sawbench.report.stats`` and the layers below the report (trials, campaign,
records); never ``verdict``, ``render`` or the report's top modules.
"""
