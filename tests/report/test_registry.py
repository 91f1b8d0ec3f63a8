"""The metric registry: one declaration per metric, read by every consumer."""
import ast
import io
from pathlib import Path

import numpy as np
import pytest
from rich.console import Console

import sawbench
from sawbench.report.metrics import registry, values
from sawbench.report.metrics.registry import Analysis, Better, Family, Metric
from sawbench.report.render import tradeoff
from sawbench.report.render.terminal import print_verdict
from sawbench.report.summary import verdict_problems, verdict_rows as contract_rows
from sawbench.report.verdict.rows import verdict_rows
from sawbench.trials.trial import TestName

from .synth import campaign, rotation_records

REPORT = Path(sawbench.__file__).parent / "report"


def test_every_metric_id_is_declared_once_with_one_id_per_quantity():
    ids = [str(m.id) for m in registry.METRICS]
    assert len(ids) == len(set(ids)) == len(registry.METRIC_IDS)
    assert set(ids) == {m.value for m in registry.MetricId}
    # the same quantity never has two ids: the old names of |angular error| and velocity are gone
    for stale in ("rotation_abs_angle_error_deg", "velocity_m_s"):
        assert stale not in ids
    for path in REPORT.rglob("*.py"):
        assert "rotation_abs_angle_error_deg" not in path.read_text(encoding="utf-8"), path


def test_no_consumer_keeps_its_own_table_of_metrics():
    """Labels, better directions and panels come from the registry: no module of the report lists metric ids."""
    offenders = []
    for path in REPORT.rglob("*.py"):
        if path.name == "registry.py":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Dict):
                keys = [k.value for k in node.keys if isinstance(k, ast.Constant) and isinstance(k.value, str)]
                if sum(k in registry.METRIC_IDS for k in keys) >= 2:
                    offenders.append(f"{path.relative_to(REPORT)}:{node.lineno}")
    assert not offenders, offenders


@pytest.fixture
def extra_metric(monkeypatch):
    """A new metric declared once: the rotation drift per second of rotation."""
    def drift_rate(records):
        v = values.rotation_drift(records)
        seconds = v["group"].str.replace(" s", "", regex=False).astype(float)
        return v.assign(value=v["value"] / seconds)

    metric = Metric("rotation_drift_rate_m_per_s", "rotation drift per second", "drift per second", "m/s",
                    Better.LOWER, TestName.ROTATION, Analysis.CONTINUOUS, Family.HEADLINE, drift_rate,
                    "drift per second (m/s)", "mean", "has lower {name} than")
    monkeypatch.setattr(registry, "METRICS", registry.METRICS + (metric,))
    monkeypatch.setattr(registry, "BY_ID", {**registry.BY_ID, metric.id: metric})
    monkeypatch.setattr(registry, "METRIC_IDS", registry.METRIC_IDS + (metric.id,))
    return metric


def test_a_new_metric_is_one_declaration(extra_metric):
    rng = np.random.default_rng(1)
    rec = campaign(rotation_records(rng, {"a": (4.0, 0.05), "b": (4.0, 0.30)}, durations=(1.0, 5.0)))
    rows = [r for r in verdict_rows(rec) if r["metric"] == extra_metric.id]
    # the verdict compares it per group, in the Holm family, with its label in the sentence
    assert [r["group"] for r in rows] == ["1 s", "5 s"] and all(r["in_family"] for r in rows)
    assert rows[0]["statement"].startswith(("a has lower drift per second (1 s) than b",
                                            "no detectable difference in drift per second (1 s)"))
    assert verdict_problems(contract_rows(rows)) == []
    # the trade-off figure draws its panel, labelled and marked as the registry says
    points = tradeoff.panel_data({}, rec)
    assert set(points.loc[points["metric"] == extra_metric.id, "group"]) == {"1 s", "5 s"}
    fig = tradeoff.panel_figure(points, extra_metric.id, {"a": "#000", "b": "#111"})
    texts = {t.get_gid(): t.get_text() for t in fig.axes[0].texts if t.get_gid() in ("title", "better")}
    assert texts == {"title": "rotation drift per second", "better": "better ↓"}
    assert fig.axes[0].get_ylabel() == "drift per second (m/s)"
    # the terminal names it by its label
    console = Console(width=80, file=io.StringIO(), color_system=None, record=True)
    print_verdict(contract_rows(rows), console)
    assert "rotation drift per second" in console.export_text()


def test_the_median_error_row_is_a_declared_descriptive_metric():
    m = registry.metric("rotation_median_abs_error_deg")
    assert m.analysis is Analysis.MANN_WHITNEY and m.family is Family.DESCRIPTIVE and m.centre == "median"
    rng = np.random.default_rng(2)
    rows = verdict_rows(rotation_records(rng, {"a": (2.0, 0.05), "b": (6.0, 0.05)}, trials=8))
    med = [r for r in rows if r["metric"] == "rotation_median_abs_error_deg"]
    assert med and all(not r["in_family"] and r["claim"] != "finding" for r in med)
    assert all(r["test"].startswith("Mann-Whitney") for r in med)
    with pytest.raises(KeyError, match="unknown metric 'speed'; known: push_impulse_tolerance"):
        registry.metric("speed")
