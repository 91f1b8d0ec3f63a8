"""Planning: counts, order, counterbalancing, determinism, sharing, refusal, sheets."""
from __future__ import annotations

import csv
import re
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


# -- plan --force never deletes data -------------------------------------------------------------

def _fill_results(folder, **values):
    rows = _rows(folder / "results.csv")
    rows[1].update(values)
    with open(folder / "results.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return rows[1]["trial_id"]


@pytest.mark.parametrize("values", [{"fell": "yes"}, {"notes": "rope slack"}, {"steps_taken": "2"}])
def test_force_refuses_a_results_csv_with_anything_typed_in(small_campaign, small_push, values):
    tid = _fill_results(small_campaign.path, **values)
    before = (small_campaign.path / "results.csv").read_bytes()
    with pytest.raises(CampaignError, match=rf"results.csv has 1 filled row\(s\).*line 3 \({re.escape(tid)}\)"):
        plan_campaign([small_push], ["a"], small_campaign.path, force=True)
    assert (small_campaign.path / "results.csv").read_bytes() == before


def test_force_refuses_any_file_changed_since_planning_and_names_each(small_campaign, small_push):
    sheet = next((small_campaign.path / "sheets").glob("*.html"))
    sheet.write_text(sheet.read_text() + "<!-- signed -->")
    with open(small_campaign.path / "results.csv", "a", newline="") as fh:  # re-saved: one more blank line
        fh.write("\n")
    with pytest.raises(CampaignError) as err:
        plan_campaign([small_push], ["a"], small_campaign.path, force=True)
    assert f"sheets/{sheet.name}" in str(err.value) and "results.csv" in str(err.value)


def test_force_refuses_a_pending_log_and_moved_aside_logs(small_campaign, small_push):
    (small_campaign.path / "store.sqlite-wal.foreign-20260101T000000Z").write_bytes(b"kept")
    with pytest.raises(CampaignError, match=r"store.sqlite-wal.foreign-20260101T000000Z"):
        plan_campaign([small_push], ["a"], small_campaign.path, force=True)
    (small_campaign.path / "store.sqlite-wal.foreign-20260101T000000Z").unlink()
    (small_campaign.path / "store.sqlite-wal").write_bytes(b"pending")
    with pytest.raises(CampaignError, match="store.sqlite-wal holds changes not yet written into the store"):
        plan_campaign([small_push], ["a"], small_campaign.path, force=True)


def test_force_replaces_a_campaign_of_plans_own_files_with_hashes_in_its_manifest(small_campaign, small_push):
    again = plan_campaign([small_push], ["b"], small_campaign.path, force=True)
    assert again.controllers == ["b"] and again.campaign_id != small_campaign.campaign_id
    lines = (small_campaign.path / ".sawbench-plan").read_text().splitlines()
    hashed = dict(reversed(line.split("  ", 1)) for line in lines if "  " in line)
    import hashlib
    assert hashed["schedule.csv"] == hashlib.sha256((small_campaign.path / "schedule.csv").read_bytes()).hexdigest()
    assert "store.sqlite" in lines  # listed bare: it changes by design


def test_planning_refuses_more_than_it_can_hold_whatever_max_trials_says(tmp_path):
    huge = tmp_path / "huge.yaml"
    huge.write_text("test: push\nname: push\ndirections: ['+x']\nforces: [" + ", ".join(
        f"{{force_n: {80 + i}}}" for i in range(100)) + "]\ndurations_ms: [200]\ntrials_per_condition: 100\n")
    with pytest.raises(ValidationError, match="10,000,000 trials .*more than sawbench can plan \\(1,000,000"):
        plan_campaign([huge], ["a"] + [f"c{i}" for i in range(999)], tmp_path / "c", max_trials=10 ** 9)
    assert not (tmp_path / "c").exists()


# -- the campaign folder checked on load --------------------------------------------------------

def _edit(path, old, new):
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


@pytest.mark.parametrize("edit, message", [
    (lambda p: _edit(p / "schedule.csv", ",+x,79,,200,", ",+x,80,,200,"), "line 2: force_n is '80', planned '79'"),
    (lambda p: _edit(p / "schedule.csv", ",first_failure,", ",none,"), "stop_rule is 'none', planned 'first_failure'"),
    (lambda p: _edit(p / "schedule.csv", "1,push-a-+x-79N-200ms-r1,push,push,a,1,", "1,push-a-+x-79N-200ms-r1,push,push,b,1,"),
     "controller is 'b', planned 'a'"),
    (lambda p: p.joinpath("schedule.csv").write_text("".join(
        line for i, line in enumerate(p.joinpath("schedule.csv").read_text().splitlines(True)) if i != 2)),
     "the planned line 3 (push-a-+x-79N-200ms-r2) is missing"),
])
def test_an_edited_schedule_is_refused_naming_the_line(small_campaign, edit, message):
    edit(small_campaign.path)
    with pytest.raises(CampaignError, match="changed after it was planned") as err:
        load_campaign(small_campaign.path)
    assert message in str(err.value)
    with pytest.warns(Warning, match="schedule.csv was changed after planning"):
        loose = load_campaign(small_campaign.path, check=False)
    assert loose.problems and message in loose.problems[0]


def test_a_protocol_edited_in_campaign_yaml_is_refused(small_campaign):
    from sawbench.campaign.folder import campaign_folder_problems

    assert campaign_folder_problems(small_campaign.path) == []
    _edit(small_campaign.path / "campaign.yaml", "trials_per_condition: 3", "trials_per_condition: 2")
    with pytest.raises(CampaignError, match="protocol 'push' was changed after planning"):
        load_campaign(small_campaign.path)
    problems = campaign_folder_problems(small_campaign.path)
    assert len(problems) == 1 and "campaign.yaml: protocol 'push'" in problems[0]


def test_the_stored_protocol_hash_is_that_of_the_resolved_definition(small_campaign):
    # the check computes the hash from campaign.yaml's text alone, as plan computed it from the model
    import yaml
    from sawbench.campaign.integrity import resolved_hash
    from sawbench.protocols import load_protocol, protocol_hash

    meta = yaml.safe_load((small_campaign.path / "campaign.yaml").read_text())
    entry = meta["protocols"][0]
    assert resolved_hash(entry["resolved"]) == entry["hash"] == small_campaign.protocol_hashes["push"]
    assert entry["hash"] == protocol_hash(load_protocol(small_campaign.path.parent / "small_push.yaml"))


def test_a_campaign_planned_before_the_schedule_hash_still_loads(small_campaign):
    _edit(small_campaign.path / "campaign.yaml", "schedule_sha256:", "old_schedule_sha256:")
    meta = small_campaign.path / "campaign.yaml"
    meta.write_text("\n".join(line for line in meta.read_text().splitlines() if "old_schedule_sha256" not in line))
    _edit(small_campaign.path / "schedule.csv", ",+x,79,,200,", ",+x,80,,200,")
    assert load_campaign(small_campaign.path).problems == []  # nothing to compare with: not refused
