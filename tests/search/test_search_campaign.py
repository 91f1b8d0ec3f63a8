"""Adaptive push search in planning and simulation: slots, chains, the run loop, resume.

The run-loop tests replace the simulator by a synthetic robot with a known logistic
boundary (its outcome drawn from the trial's own seed), and check every recorded force
against a design driven step by step outside the runner with the same outcomes.
"""
from __future__ import annotations

import csv
import sys
from pathlib import Path

import pytest

from sawbench.campaign import load_campaign, plan_campaign
from sawbench.campaign.schedule import build_schedule
from sawbench.campaign.stoprules import trials_to_skip
from sawbench.protocols import load_protocol
from sawbench.records import Store
from sawbench.search import SearchDesign, search_force_range
from sawbench.sim import runner
from sawbench.sim.chains import build_chains, chain_key

sys.path.insert(0, str(Path(__file__).resolve().parent))
from synthetic_push import SEARCH, stands, synthetic_trial, write_protocol  # noqa: E402


@pytest.fixture
def synthetic(monkeypatch):
    monkeypatch.setattr(runner, "execute_trial", synthetic_trial)


def expected_paths(protocol, campaign) -> dict[tuple, list[tuple[float, bool]]]:
    """Per (direction, duration): the (force, stood) sequence of a design driven by hand."""
    out = {}
    for d in protocol.directions:
        for dur in protocol.durations_ms:
            design = SearchDesign(protocol.search, dur, search_force_range(protocol, dur))
            path = []
            for step in range(1, protocol.search.budget + 1):
                force = design.next_force()
                if force is None:
                    break
                tid = f"push-a-{d}-search-{dur:g}ms-s{step:02d}"
                ok = stands(round(force, 4), dur, runner.trial_seed(campaign.seed, tid))
                design.update(force, ok)
                path.append((round(force, 4), ok))
            out[(d, float(dur))] = path
    return out


def recorded(folder) -> dict:
    with Store.open(folder) as st:
        return st.current()


# -- planning ------------------------------------------------------------------------------

def test_planning_for_simulation_gives_search_slots(tmp_path):
    p = load_protocol(write_protocol(tmp_path))
    rows = build_schedule([p], ["a", "b"], simulation=True)
    assert len(rows) == 2 * 2 * 2 * 7  # directions x durations x controllers x budget
    first = [r for r in rows if r.controller == "a" and r.direction == "+x" and r.duration_ms == 200.0]
    assert [r.trial_id for r in first] == [f"push-a-+x-search-200ms-s{i:02d}" for i in range(1, 8)]
    assert [r.search_step for r in first] == list(range(1, 8))
    assert all(r.force_n is None and r.impulse_ns is None and r.stop_rule == "search" for r in rows)
    # each controller's slots of one search run one after another, as one chain
    chains = build_chains(rows)
    assert len(chains) == 2 * 2 * 2 and all(len(c) == 7 for c in chains)
    assert len({chain_key(t) for t in first}) == 1


def test_planning_for_hardware_plans_the_grid(tmp_path):
    p = load_protocol(write_protocol(tmp_path))
    rows = build_schedule([p], ["a"])
    assert len(rows) == 2 * 2 * 2 * 5  # directions x forces x durations x trials_per_condition
    assert all(r.search_step is None and r.force_n in (79.0, 214.0) for r in rows)


def test_schedule_csv_carries_the_step_and_reads_back_typed(tmp_path):
    c = plan_campaign([write_protocol(tmp_path)], ["a"], tmp_path / "c", simulation=True)
    with open(tmp_path / "c" / "schedule.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows[0]["search_step"] == "1" and rows[0]["force_n"] == "" and rows[0]["impulse_ns"] == ""
    assert rows[6]["trial_id"].endswith("-s07") and rows[6]["search_step"] == "7"
    again = load_campaign(c.path)
    assert [t.search_step for t in again.schedule[:7]] == list(range(1, 8))
    assert again.schedule[0].force_n is None and again.schedule[0].is_search_slot


def test_a_schedule_without_the_search_step_column_still_loads(tmp_path):
    c = plan_campaign([write_protocol(tmp_path)], ["a"], tmp_path / "c")  # the grid
    path = tmp_path / "c" / "schedule.csv"
    lines = path.read_text().splitlines()
    assert lines[0].endswith(",search_step")
    path.write_text("\n".join(ln.rsplit(",", 1)[0] for ln in lines) + "\n")  # as an older sawbench wrote it
    meta = tmp_path / "c" / "campaign.yaml"  # which recorded no hash of the schedule
    meta.write_text("".join(ln for ln in meta.read_text().splitlines(True) if not ln.startswith("schedule_sha256:")))
    again = load_campaign(c.path)
    assert len(again.schedule) == 40 and all(t.search_step is None for t in again.schedule)


def test_a_search_slot_that_fell_skips_nothing():
    rows = build_schedule([load_protocol_text(SEARCH % 6.0)], ["a"], simulation=True)
    fell = {rows[0].trial_id: True, rows[1].trial_id: True}
    assert trials_to_skip(rows, fell) == {}


def load_protocol_text(text):
    from sawbench.protocols import protocol_from_data
    import yaml
    return protocol_from_data(yaml.safe_load(text), "test protocol")


# -- the run loop ----------------------------------------------------------------------------

def test_simulate_chooses_each_force_from_the_outcomes_so_far(tmp_path, synthetic):
    c = plan_campaign([write_protocol(tmp_path)], ["a"], tmp_path / "c", seed=3, simulation=True)
    summary = runner.simulate_campaign(c.path, controller="default")
    expected = expected_paths(c.protocols["search"], c)
    recs = recorded(c.path)
    n_run = sum(len(p) for p in expected.values())
    assert summary.trials_run == n_run and summary.not_run == 28 - n_run == summary.search_not_run
    assert summary.not_run > 0  # at least one search converged before its budget
    for (d, dur), path in expected.items():
        slots = [t for t in c.schedule if t.direction == d and t.duration_ms == dur]
        got = [(recs[t.trial_id].measured_force_n, not recs[t.trial_id].fell) for t in slots[:len(path)]]
        assert got == path
        for t in slots[:len(path)]:
            rec = recs[t.trial_id]
            assert rec.source == "sim" and rec.status == "done"
            assert rec.sim["search"] == {"step": t.search_step, "force_n": rec.measured_force_n, "method": "quest_plus"}
        for t in slots[len(path):]:
            assert recs[t.trial_id].status == "not_run"
            assert "search stopped after" in recs[t.trial_id].notes and "converged" in recs[t.trial_id].notes


def test_forces_stay_inside_the_force_range_and_the_safety_limit(tmp_path, synthetic):
    c = plan_campaign([write_protocol(tmp_path)], ["a"], tmp_path / "c", seed=1, simulation=True)
    runner.simulate_campaign(c.path, controller="default")
    recs = recorded(c.path)
    forces = [recs[t.trial_id].measured_force_n for t in c.schedule if recs[t.trial_id].status == "done"]
    assert forces and all(79.0 - 1e-9 <= f <= 214.0 + 1e-9 for f in forces)
    assert all(recs[t.trial_id].measured_force_n * t.duration_ms / 1000.0 <= 130.0 + 1e-9
               for t in c.schedule if recs[t.trial_id].status == "done")


def test_an_interrupted_search_resumes_exactly(tmp_path, synthetic):
    proto = write_protocol(tmp_path)
    whole = plan_campaign([proto], ["a"], tmp_path / "whole", seed=5, simulation=True)
    runner.simulate_campaign(whole.path, controller="default")
    part = plan_campaign([proto], ["a"], tmp_path / "part", seed=5, simulation=True)
    first = [t.trial_id for t in part.schedule if t.search_step in (1, 2)]
    runner.simulate_campaign(part.path, controller="default", trial_ids=first)  # "interrupted" after two steps
    assert set(recorded(part.path)) == set(first)
    again = runner.simulate_campaign(part.path, controller="default")
    assert again.trials_already_recorded == len(first)

    def outcomes(folder):
        return {tid: (r.status, r.measured_force_n, r.fell, r.notes) for tid, r in recorded(folder).items()}
    assert outcomes(part.path) == outcomes(whole.path)


def test_a_resumed_run_records_the_slots_of_a_search_that_had_stopped(tmp_path, synthetic):
    c = plan_campaign([write_protocol(tmp_path)], ["a"], tmp_path / "c", seed=3, simulation=True)
    runner.simulate_campaign(c.path, controller="default")
    recs = recorded(c.path)
    stopped = [t for t in c.schedule if recs[t.trial_id].status == "not_run"]
    assert stopped
    # as if the run had died between the last result and the not_run records: remove those
    import sqlite3
    with sqlite3.connect(c.path / "store.sqlite") as db:
        for t in stopped:
            db.execute("DELETE FROM records WHERE trial_id = ?", (t.trial_id,))
            db.execute("DELETE FROM current WHERE trial_id = ?", (t.trial_id,))
    again = runner.simulate_campaign(c.path, controller="default")
    assert again.trials_run == 0 and again.not_run == len(stopped)
    assert {t.trial_id for t in stopped} <= {tid for tid, r in recorded(c.path).items() if r.status == "not_run"}


def test_plan_says_the_search_is_for_simulation_and_plans_it_with_sim(tmp_path):
    from typer.testing import CliRunner
    from sawbench.cli.main import app
    proto = str(write_protocol(tmp_path))
    cli = CliRunner()
    hw = cli.invoke(app, ["plan", proto, "-c", "a", "--out", str(tmp_path / "hw")])
    assert hw.exit_code == 0, hw.output
    assert "40 trials" in hw.output and "applies to simulation only" in hw.output
    sim = cli.invoke(app, ["plan", proto, "-c", "a", "--out", str(tmp_path / "sim"), "--sim"])
    assert sim.exit_code == 0, sim.output
    assert "28 trials" in sim.output and "adaptive search slots" in sim.output
    assert "next: sawbench simulate" in sim.output
    sheet = (tmp_path / "sim" / "sheets" / "search-a.html").read_text()
    assert "search step 1" in sheet and "search step 7" in sheet
