"""Reports: metrics with honest statistics, paper-style figures, report.html and summary.json.

The metric functions are pure functions of a records DataFrame (as returned by
:func:`sawbench.records.load_records`, possibly concatenated over campaigns).
"""
from sawbench.report.build import (
    ReportResult,
    build_report,
    build_report_from_records,
    compute_metrics,
)
from sawbench.report.verdict.compare import (
    compare_controllers,
    compare_sources,
    sim_vs_hardware,
)
from sawbench.report.metrics.continuous import (
    energy_efficiency,
    rotation_accuracy,
    velocity_accuracy,
)
from sawbench.report.metrics.push import push_success
from sawbench.report.stats.core import wilson_interval
from sawbench.report.metrics.tolerance import impulse_tolerance

__all__ = [
    "ReportResult",
    "build_report",
    "build_report_from_records",
    "compare_controllers",
    "compare_sources",
    "compute_metrics",
    "energy_efficiency",
    "impulse_tolerance",
    "push_success",
    "rotation_accuracy",
    "sim_vs_hardware",
    "velocity_accuracy",
    "wilson_interval",
]
