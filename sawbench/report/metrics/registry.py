"""The metric registry: every metric of the verdict declared once.

A :class:`Metric` says what a verdict row compares and how: its id (the one name of the
quantity in ``summary.json``, the CSV tables, the verdict and the docs), its label and
unit, which direction is better, which test's trials it reads and how its per-trial
values are extracted (:mod:`sawbench.report.metrics.values`), which analysis compares two
sides (its test and effect size, :class:`Analysis`), whether it is in the Holm family of
the headline claims (:class:`Family`), and the label of its trade-off panel.

The verdict (:mod:`sawbench.report.verdict.rows`), its sentences, the trade-off figure,
the terminal and ``summary.json`` all read this table; ``tests/report/test_registry.py``
checks that each consumer derives from it. Adding a metric is one declaration here plus
its test.

The Holm family holds one row per concept and group: impulse tolerance per direction,
push success over all conditions, |angular error| and drift per rotation condition,
|velocity error| per walk, and the energy of a walk once, as the cost of transport where
the robot's mass is known and as energy per metre otherwise (the two are the same number
over m g, so the family never counts it twice). The median |angular error| is descriptive:
the same quantity as the mean, summarised robustly, outside the family.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Callable

import pandas as pd

from sawbench.report.metrics import values
from sawbench.trials.trial import TestName


class MetricId(str, Enum):
    """The id of each verdict metric (a string: it compares equal to the ids in ``summary.json``)."""

    PUSH_IMPULSE_TOLERANCE = "push_impulse_tolerance"
    PUSH_SUCCESS = "push_success"
    ROTATION_ABS_ERROR = "rotation_abs_error_deg"
    ROTATION_MEDIAN_ABS_ERROR = "rotation_median_abs_error_deg"
    ROTATION_DRIFT = "rotation_drift_m"
    VELOCITY_ABS_ERROR = "velocity_abs_error_m_s"
    ENERGY_PER_METRE = "energy_j_per_m"
    COST_OF_TRANSPORT = "cost_of_transport"

    def __str__(self) -> str:
        return self.value


class Better(str, Enum):
    """Which direction of a metric is better."""

    HIGHER = "higher"
    LOWER = "lower"


class Analysis(str, Enum):
    """How two sides are compared (each test's interval inverts it: :mod:`sawbench.report.stats.twogroup`)."""

    #: J50 ratio, penalised likelihood-ratio test, profile interval (:mod:`sawbench.report.verdict.pushmodel`)
    PUSH_MODEL = "push_model"
    #: success rate over the conditions both sides ran, score test and score interval
    SUCCESS_RATE = "success_rate"
    #: the report's continuous test: Welch (difference of means) or, with --continuous-test
    #: mannwhitney, the Hodges-Lehmann shift with the Mann-Whitney test
    CONTINUOUS = "continuous"
    #: always the Hodges-Lehmann shift with the Mann-Whitney test (medians)
    MANN_WHITNEY = "mann_whitney"


class Family(str, Enum):
    """Whether a metric's rows are in the Holm family of the headline claims."""

    HEADLINE = "headline"
    #: in the family where the robot's mass is known (cost of transport) or where it is not
    #: (energy per metre), the other row descriptive
    ENERGY_WITH_MASS = "energy_with_mass"
    ENERGY_WITHOUT_MASS = "energy_without_mass"
    DESCRIPTIVE = "descriptive"


@dataclass(frozen=True)
class Metric:
    """One verdict metric (see the module docstring)."""

    #: a :class:`MetricId` (or, for a metric declared outside sawbench, its id as a string)
    id: MetricId | str
    #: display name in tables, panels and the terminal
    label: str
    #: the noun phrase of a sentence ("|angular error|")
    name: str
    unit: str
    better: Better
    test: TestName
    analysis: Analysis
    family: Family
    #: per-trial values (None for the push metrics, which the push analyses read themselves)
    values: Callable[[pd.DataFrame], pd.DataFrame] | None
    #: the y-axis label of its trade-off panel
    panel_label: str
    #: what a side's value is: "mean", "median", "J50", "success rate"
    centre: str
    #: how the better side is said to be better: "{winner} {phrase} {loser}"
    phrase: str
    #: how the effect is expressed: a difference (a - b) or a ratio (a / b)
    effect: str = "difference"

    @property
    def lower_is_better(self) -> bool:
        return self.better is Better.LOWER


METRICS: tuple[Metric, ...] = (
    Metric(MetricId.PUSH_IMPULSE_TOLERANCE, "impulse tolerance (J50)", "impulse tolerance", "N·s", Better.HIGHER,
           TestName.PUSH, Analysis.PUSH_MODEL, Family.HEADLINE, None, "J50 (N·s)", "J50", "withstands",
           effect="ratio"),
    Metric(MetricId.PUSH_SUCCESS, "push success", "push success", "", Better.HIGHER, TestName.PUSH,
           Analysis.SUCCESS_RATE, Family.HEADLINE, None, "success rate", "success rate", "survives more pushes than"),
    Metric(MetricId.ROTATION_ABS_ERROR, "rotation |angular error|", "|angular error|", "deg", Better.LOWER,
           TestName.ROTATION, Analysis.CONTINUOUS, Family.HEADLINE, values.rotation_abs_error,
           "|angular error| (deg)", "mean", "has lower {name} than"),
    Metric(MetricId.ROTATION_MEDIAN_ABS_ERROR, "rotation median |angular error|", "median |angular error|", "deg",
           Better.LOWER, TestName.ROTATION, Analysis.MANN_WHITNEY, Family.DESCRIPTIVE, values.rotation_abs_error,
           "median |angular error| (deg)", "median", "has lower {name} than"),
    Metric(MetricId.ROTATION_DRIFT, "rotation drift", "drift", "m", Better.LOWER, TestName.ROTATION,
           Analysis.CONTINUOUS, Family.HEADLINE, values.rotation_drift, "drift (m)", "mean",
           "has lower {name} than"),
    Metric(MetricId.VELOCITY_ABS_ERROR, "velocity |error|", "|velocity error|", "m/s", Better.LOWER,
           TestName.VELOCITY, Analysis.CONTINUOUS, Family.HEADLINE, values.velocity_abs_error,
           "|velocity error| (m/s)", "mean |error|", "tracks the commanded speed more closely than"),
    Metric(MetricId.ENERGY_PER_METRE, "energy per metre", "energy per metre", "J/m", Better.LOWER,
           TestName.ENERGY, Analysis.CONTINUOUS, Family.ENERGY_WITHOUT_MASS, values.energy_per_metre,
           "energy (J/m)", "mean", "uses less {name} than"),
    Metric(MetricId.COST_OF_TRANSPORT, "cost of transport", "cost of transport", "", Better.LOWER, TestName.ENERGY,
           Analysis.CONTINUOUS, Family.ENERGY_WITH_MASS, values.cost_of_transport, "cost of transport", "mean",
           "has lower {name} than"),
)

BY_ID: dict[str, Metric] = {str(m.id): m for m in METRICS}
#: The metric ids in verdict order.
METRIC_IDS: tuple[str, ...] = tuple(str(m.id) for m in METRICS)


def metric(metric_id: str) -> Metric:
    """The declaration of ``metric_id``; ``KeyError`` naming the known ids when there is none."""
    try:
        return BY_ID[str(metric_id)]
    except KeyError:
        raise KeyError(f"unknown metric {metric_id!r}; known: {', '.join(METRIC_IDS)}") from None


def label(metric_id: str) -> str:
    """The display name of a metric (the id with spaces when it is not registered)."""
    m = BY_ID.get(str(metric_id))
    return m.label if m is not None else str(metric_id).replace("_", " ")


def order(metric_id: str) -> int:
    """Sort key: registry order, unknown metrics last."""
    return METRIC_IDS.index(str(metric_id)) if str(metric_id) in BY_ID else len(METRIC_IDS)


__all__ = ["Analysis", "BY_ID", "Better", "Family", "METRICS", "METRIC_IDS", "Metric", "MetricId", "label", "metric",
           "order"]
