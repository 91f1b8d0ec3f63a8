"""Edges of the adaptive search found in review: an aborted slot, searches pooled over
campaigns, a hardware folder given to simulate, and a budget below the default min_trials."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from sawbench.campaign import plan_campaign
from sawbench.errors import CampaignError
from sawbench.protocols import PushSearch
from sawbench.records import Store
from sawbench.report import build_report
from sawbench.sim import runner
from sawbench.sim.targets import campaign_for

sys.path.insert(0, str(Path(__file__).resolve().parent))
from synthetic_push import synthetic_trial, write_protocol  # noqa: E402

ABORTED_SLOT = "push-a-+x-search-200ms-s02"


def _aborting_at_step_2(task):
    """The synthetic robot, except that the simulation of one slot aborts."""
    if task.trial.trial_id == ABORTED_SLOT:
        return {"status": "aborted", "notes": "simulation became unstable", "trace": None, "outcome": {},
                "sim": {"details": {}}}
    return synthetic_trial(task)


def _rows(report_dir: Path, direction: str, duration_ms: float) -> list[dict]:
    doc = json.loads((report_dir / "summary.json").read_text())
    return [r for r in doc["impulse_tolerance"] if r["direction"] == direction and r["duration_ms"] == duration_ms]


def test_an_aborted_slot_ends_its_search_and_the_report_says_so(tmp_path, monkeypatch):
    monkeypatch.setattr(runner, "execute_trial", _aborting_at_step_2)
    c = plan_campaign([write_protocol(tmp_path)], ["a"], tmp_path / "c", seed=3, simulation=True)
    runner.simulate_campaign(c.path, controller="default")
    with Store.open(c.path) as st:
        recs = st.current()
    chain = sorted((t for t in c.schedule if t.direction == "+x" and t.duration_ms == 200.0), key=lambda t: t.search_step)
    statuses = [recs[t.trial_id].status for t in chain]
    # step 1 ran, step 2 aborted; the design would choose step 2's force again, so the search ends there
    assert statuses == ["done", "aborted"] + ["not_run"] * 5
    assert all("aborted" in recs[t.trial_id].notes for t in chain[2:])
    build_report([c.path], tmp_path / "r")
    (row,) = [r for r in _rows(tmp_path / "r", "+x", 200.0) if r["controller"] == "a"]
    assert row["search_stopped"] == "aborted" and "1 slot(s) aborted or invalid" in row["note"]
    # the other searches are untouched by it and end as usual
    other = [r for r in _rows(tmp_path / "r", "-y", 300.0) if r["controller"] == "a"]
    assert other and other[0]["search_stopped"] in ("converged", "budget")


def test_a_resumed_run_does_not_restart_a_search_that_aborted(tmp_path, monkeypatch):
    monkeypatch.setattr(runner, "execute_trial", _aborting_at_step_2)
    c = plan_campaign([write_protocol(tmp_path)], ["a"], tmp_path / "c", seed=3, simulation=True)
    runner.simulate_campaign(c.path, controller="default", trial_ids=[ABORTED_SLOT.replace("s02", "s01"), ABORTED_SLOT])
    monkeypatch.setattr(runner, "execute_trial", synthetic_trial)  # the fault is gone on the second run
    summary = runner.simulate_campaign(c.path, controller="default")
    with Store.open(c.path) as st:
        recs = st.current()
    assert all(recs[ABORTED_SLOT.replace("s02", f"s{k:02d}")].status == "not_run" for k in range(3, 8))
    assert summary.search_not_run >= 5


def test_searches_of_two_campaigns_pooled_keep_the_logistic_row(tmp_path, monkeypatch):
    monkeypatch.setattr(runner, "execute_trial", synthetic_trial)
    wide = write_protocol(tmp_path, name="wide.yaml")
    narrow = tmp_path / "narrow.yaml"
    narrow.write_text(wide.read_text().replace("forces: [{force_n: 79}, {force_n: 214}]",
                                               "forces: [{force_n: 150}, {force_n: 300}]")
                      .replace("max_impulse_ns: 130", "max_impulse_ns: 150"))
    folders = []
    for name, proto in (("c1", wide), ("c2", narrow)):
        c = plan_campaign([proto], ["a"], tmp_path / name, seed=3, simulation=True)
        runner.simulate_campaign(c.path, controller="default")
        folders.append(c.path)
    # before the fix: ValueError (a force of one search outside the other's range) from replaying both as one
    build_report(folders, tmp_path / "r", pool_campaigns=True)
    rows = [r for r in _rows(tmp_path / "r", "+x", 200.0) if r["controller"] == "a"]
    assert rows and all(r["search_stopped"] is None and "QUEST+" not in str(r["method"]) for r in rows)
    # each campaign on its own still gets its search's posterior
    build_report(folders[:1], tmp_path / "r1")
    (alone,) = [r for r in _rows(tmp_path / "r1", "+x", 200.0) if r["controller"] == "a"]
    assert "QUEST+" in alone["method"]


def test_simulate_refuses_a_folder_planned_for_hardware_when_the_protocol_searches(tmp_path):
    proto = write_protocol(tmp_path)
    plan_campaign([proto], ["default"], tmp_path / "c", seed=0)  # hardware: the grid
    with pytest.raises(CampaignError, match="planned for hardware"):
        campaign_for([str(proto)], str(tmp_path / "c"), None, "default", 0)


@pytest.mark.parametrize("budget, expected", [(2, 2), (3, 3), (7, 4)])
def test_min_trials_defaults_to_four_or_the_budget(budget, expected):
    assert PushSearch(budget=budget, stop_width_ns=4.0).min_trials == expected
