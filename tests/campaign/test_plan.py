"""Planning: counts, order, counterbalancing, determinism, sharing, refusal, sheets."""
from __future__ import annotations

import csv
import sqlite3

import pytest
from bs4 import BeautifulSoup

from paths import PROTOCOLS
from sawbench.campaign import load_campaign, plan_campaign
from sawbench.errors import CampaignError, ValidationError


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_paper_push_campaign_counts(tmp_path):
    c = plan_campaign([PROTOCOLS / "push.yaml"], ["a", "b"], tmp_path / "c")
    rows = _rows(tmp_path / "c" / "schedule.csv")
    # directions x forces x durations x trials x controllers
    assert len(rows) == 4 * 6 * 4 * 5 * 2 == len(c.schedule)
    assert len({r["trial_id"] for r in rows}) == len(rows)
    for col in ("trial_id", "test", "protocol", "controller", "repeat", "order",
                "direction", "force_n", "duration_ms", "impulse_ns"):
        assert col in rows[0]
    r = next(r for r in rows if r["trial_id"] == "push-b--y-214N-500ms-r5")
    assert float(r["impulse_ns"]) == pytest.approx(214 * 0.5)
    assert (tmp_path / "c" / "store.sqlite").exists()
    with sqlite3.connect(tmp_path / "c" / "store.sqlite") as db:
        assert db.execute("SELECT COUNT(*) FROM records").fetchone()[0] == 0


def test_ascending_impulse_within_each_direction(small_campaign):
    rows = [r for r in small_campaign.schedule if r.controller == "a"]
    dirs = [r.direction for r in rows]
    # directions in protocol order, each as one contiguous run
    assert dirs == sorted(dirs, key=["+x", "-y"].index)
    for d in ("+x", "-y"):
        impulses = [r.impulse_ns for r in rows if r.direction == d]
        assert impulses == sorted(impulses)
    # 79 N x 200 ms = 15.8 N·s is first; 12 kg = 117.68 N x 400 ms = 47.07 N·s is last
    first = [r for r in rows if r.direction == "+x"][0]
    last = [r for r in rows if r.direction == "+x"][-1]
    assert first.impulse_ns == pytest.approx(15.8)
    assert last.impulse_ns == pytest.approx(12 * 9.80665 * 0.4, abs=1e-3)
    assert last.mass_kg == 12.0


def test_abba_counterbalancing(small_campaign):
    order = []
    for r in sorted(small_campaign.schedule, key=lambda r: r.order):
        block = (r.condition_id, r.controller)
        if not order or order[-1] != block:
            order.append(block)
    controllers_by_condition = {}
    for cond, ctrl in order:
        controllers_by_condition.setdefault(cond, []).append(ctrl)
    sequence = list(controllers_by_condition.values())
    assert sequence[0] == ["a", "b"] and sequence[1] == ["b", "a"] and sequence[2] == ["a", "b"]
    # repeats of a condition are consecutive for each controller
    rows = sorted(small_campaign.schedule, key=lambda r: r.order)
    reps = [r.repeat for r in rows[:3]]
    assert reps == [1, 2, 3]


def test_same_inputs_same_schedule_byte_for_byte(tmp_path, small_push):
    plan_campaign([small_push], ["a", "b"], tmp_path / "one", seed=7)
    plan_campaign([small_push], ["a", "b"], tmp_path / "two", seed=7)
    assert (tmp_path / "one/schedule.csv").read_bytes() == (tmp_path / "two/schedule.csv").read_bytes()
    assert (tmp_path / "one/results.csv").read_bytes() == (tmp_path / "two/results.csv").read_bytes()


def test_random_order_is_seeded(tmp_path, small_push):
    text = small_push.read_text() + "order: random\nstop_rule: first_failure\n"
    small_push.write_text(text)
    orders = {}
    for seed in (1, 1, 2):
        out = tmp_path / f"s{seed}-{len(orders)}"
        c = plan_campaign([small_push], ["a"], out, seed=seed)
        orders.setdefault(seed, []).append([r.trial_id for r in c.schedule])
    assert orders[1][0] == orders[1][1]
    assert orders[1][0] != orders[2][0]
    assert sorted(orders[1][0]) == sorted(orders[2][0])


def test_energy_shares_the_velocity_walk(tmp_path):
    c = plan_campaign([PROTOCOLS / "velocity.yaml", PROTOCOLS / "energy.yaml"], ["a"], tmp_path / "c")
    tests = [r.test for r in c.schedule]
    assert tests == ["velocity"] * 5
    assert all(r.measures_energy is True for r in c.schedule)


def test_energy_with_another_walk_has_its_own_trials(tmp_path):
    e = tmp_path / "energy.yaml"
    e.write_text("test: energy\nvelocity_x_m_s: 0.5\ntrials: 2\n")
    c = plan_campaign([PROTOCOLS / "velocity.yaml", e], ["a"], tmp_path / "c")
    assert [r.test for r in c.schedule].count("energy") == 2
    assert [r.measures_energy for r in c.schedule if r.test == "velocity"] == [False] * 5


def test_rotation_schedule(tmp_path):
    c = plan_campaign([PROTOCOLS / "rotation.yaml"], ["a"], tmp_path / "c")
    assert [r.trial_id for r in c.schedule][:2] == ["rotation-a-0.5rads-1s-r1", "rotation-a-0.5rads-1s-r2"]
    r = c.trial("rotation-a-0.5rads-30s-r5")
    assert float(r.commanded_rotation_deg) == pytest.approx(0.5 * 30 * 180 / 3.141592653589793, abs=1e-3)


def test_refuses_to_overwrite_without_force(tmp_path, small_push):
    plan_campaign([small_push], ["a"], tmp_path / "c")
    with pytest.raises(CampaignError, match="--force"):
        plan_campaign([small_push], ["a"], tmp_path / "c")
    plan_campaign([small_push], ["b"], tmp_path / "c", force=True)
    assert load_campaign(tmp_path / "c").controllers == ["b"]


def test_invalid_protocol_writes_nothing(tmp_path, small_push):
    bad = tmp_path / "bad.yaml"
    bad.write_text("test: push\nforces: [{force_n: 79}]\ndurations_ms: [2]\n")
    with pytest.raises(ValidationError, match="bad.yaml:3"):
        plan_campaign([small_push, bad], ["a"], tmp_path / "c")
    assert not (tmp_path / "c").exists()
    assert [p.name for p in tmp_path.iterdir()] and not any(p.name.startswith(".c.") for p in tmp_path.iterdir())


@pytest.mark.parametrize("names, needle", [(["a", "a"], "repeat"), (["has space"], "letters"), ([], "at least one")])
def test_bad_controller_names(tmp_path, small_push, names, needle):
    with pytest.raises(ValidationError, match=needle):
        plan_campaign([small_push], names, tmp_path / "c")


def test_sheets_match_the_schedule(small_campaign):
    sheets = small_campaign.path / "sheets"
    assert sorted(p.name for p in sheets.iterdir()) == ["push-a.html", "push-b.html", "run_order.html"]
    for ctrl in ("a", "b"):
        soup = BeautifulSoup((sheets / f"push-{ctrl}.html").read_text(), "html.parser")
        ids = [tr["data-trial-id"] for tr in soup.select("table.trials tbody tr")]
        expected = [r.trial_id for r in sorted(small_campaign.schedule, key=lambda r: r.order)
                    if r.controller == ctrl]
        assert ids == expected
        assert soup.select_one(".campaign-id").text == small_campaign.campaign_id
        assert "first failure" in soup.select_one(".stop-rule").text
        row = soup.select_one('tr[data-trial-id="push-%s--y-117.68N-400ms-r1"]' % ctrl)
        cells = [td.text for td in row.select("td.setting")]
        assert cells[0].startswith("-y") and cells[1] == "12 kg" and "400 ms" in cells[2]
        assert "@media print" in soup.style.text


def test_results_template_lists_every_trial(small_campaign):
    rows = _rows(small_campaign.path / "results.csv")
    assert [r["trial_id"] for r in rows] == [r.trial_id for r in small_campaign.schedule]
    assert all(r["fell"] == "" for r in rows)
