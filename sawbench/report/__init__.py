"""Reports: metrics with honest statistics, paper-style figures, report.html and summary.json.

The metric functions are pure functions of a records DataFrame (as returned by
:func:`sawbench.records.load_records`, possibly concatenated over campaigns). The package
is in rooms (docs/architecture.md): ``stats`` (numbers only), ``metrics`` (the per-test
tables and the metric registry), ``verdict`` (the comparisons and their claims) and
``render`` (figures, HTML, terminal); ``build`` puts them together.
"""
from sawbench.report.build import (
    ReportResult,
    build_report,
    build_report_from_records,
    compute_metrics,
)
from sawbench.report.metrics.continuous import (
    energy_efficiency,
    rotation_accuracy,
    velocity_accuracy,
)
from sawbench.report.metrics.push import push_success
from sawbench.report.metrics.registry import METRICS, MetricId
from sawbench.report.metrics.tolerance import impulse_tolerance
from sawbench.report.stats.core import wilson_interval
from sawbench.report.verdict.compare import push_condition_comparisons, sim_vs_hardware
from sawbench.report.verdict.rows import verdict_rows

__all__ = [
    "METRICS",
    "MetricId",
    "ReportResult",
    "build_report",
    "build_report_from_records",
    "compute_metrics",
    "energy_efficiency",
    "impulse_tolerance",
    "push_condition_comparisons",
    "push_success",
    "rotation_accuracy",
    "sim_vs_hardware",
    "velocity_accuracy",
    "verdict_rows",
    "wilson_interval",
]
