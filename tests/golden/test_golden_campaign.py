"""The golden campaign folder, store included, reported; summary.json against values by hand.

``tests/golden/campaign/`` was made by ``make_golden.py`` through sawbench's own front ends
(plan, ``record --import`` of the filled results.csv, one correction with a reason). This
test copies it, runs :func:`sawbench.report.build_report` on the copy (store → records →
report) and compares the numbers of ``summary.json`` with values worked out below from the
outcomes the operator wrote, using the paper's and docs/summary-json.md's definitions:
success = did not fall, rates over trials run (not-run trials excluded), 95 % Wilson score
intervals from the closed formula, |angular error| mean and sample std, drift mean and
sample std, velocity = distance / Δt, J/m = positive work / distance per trial. Every
comparison is exact to 1e-12 (relative above 1).
"""
from __future__ import annotations

import json
import math
import shutil
import sqlite3
import statistics
from pathlib import Path

import pytest
from scipy import stats

from sawbench.report import build_report

HERE = Path(__file__).resolve().parent
GOLDEN = HERE / "campaign"
Z = statistics.NormalDist().inv_cdf(0.975)   # two-sided 95 %

# -- the outcomes, as written on the sheets ---------------------------------------------------
#: (controller, direction, force_n) -> fell per repeat actually run (the stop rule skips the rest).
PUSH = {
    ("a", "+x", 79): [False, False, False], ("a", "+x", 150): [False, False, False],
    ("a", "+x", 214): [False, True], ("a", "-y", 79): [False, False, False],
    ("a", "-y", 150): [False, True], ("a", "-y", 214): [True],
    ("b", "+x", 79): [False, False, False], ("b", "+x", 150): [True], ("b", "+x", 214): [False, True],
    ("b", "-y", 79): [False, True], ("b", "-y", 150): [True], ("b", "-y", 214): [True],
}
#: (controller, duration_s) -> [(angle_error_deg, drift_m)] of the current records; a's second
#: 5 s trial was imported with 0.30 m and corrected to 0.03 m; b's second 5 s trial is pending.
ROTATION = {
    ("a", 1): [(2.5, 0.0), (-1.5, 0.02)], ("a", 5): [(6.0, 0.05), (4.0, 0.03)],
    ("b", 1): [(8.0, 0.10), (-6.0, 0.12)], ("b", 5): [(20.0, 0.35)],
}
#: controller -> [(distance_m, positive_work_j)] of the done walks (1 m/s for 10 s); b's third aborted.
WALKS = {"a": [(9.6, 1500.0), (9.9, 1600.0), (10.2, 1450.0)], "b": [(8.0, 1800.0), (8.5, 1900.0)]}
OMEGA, WALK_S, SPEED, PUSH_MS = 0.5, 10.0, 1.0, 200.0


def close(got, want) -> bool:
    """Equal to 1e-12 (absolute up to 1, relative above)."""
    return got is not None and abs(got - want) <= 1e-12 * max(1.0, abs(want))


def wilson(k: int, n: int) -> tuple[float, float]:
    """95 % Wilson score interval, the closed formula."""
    p = k / n
    centre = (p + Z * Z / (2 * n)) / (1 + Z * Z / n)
    half = Z / (1 + Z * Z / n) * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n))
    return centre - half, centre + half


def sample_std(xs):
    m = sum(xs) / len(xs)
    return math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1))


def fisher_two_sided(k_a: int, n_a: int, k_b: int, n_b: int) -> float:
    """Fisher's exact test from the hypergeometric probabilities of every table with the same margins."""
    k, n = k_a + k_b, n_a + n_b

    def prob(x):
        return math.comb(k, x) * math.comb(n - k, n_a - x) / math.comb(n, n_a)

    observed = prob(k_a)
    return sum(prob(x) for x in range(max(0, n_a - (n - k)), min(k, n_a) + 1) if prob(x) <= observed * (1 + 1e-9))


@pytest.fixture(scope="module")
def summary(tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("golden")
    folder = Path(shutil.copytree(GOLDEN, tmp / "campaign"))   # opening a store writes next to it
    build_report(folder, tmp / "report", formats=())
    return json.loads((tmp / "report" / "summary.json").read_text())


def one(rows, **where):
    found = [r for r in rows if all(r[k] == v for k, v in where.items())]
    assert len(found) == 1, (where, found)
    return found[0]


def test_the_golden_folder_is_the_planned_campaign_with_its_store():
    assert {p.name for p in GOLDEN.iterdir()} == {"campaign.yaml", "schedule.csv", "results.csv", "store.sqlite"}
    with sqlite3.connect(f"file:{GOLDEN / 'store.sqlite'}?mode=ro", uri=True) as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        statuses = dict(db.execute("SELECT status, COUNT(*) FROM records GROUP BY status").fetchall())
        versions = db.execute("SELECT trial_id, version FROM records WHERE version > 1").fetchall()
    run = sum(len(v) for v in PUSH.values())
    skipped = 3 * len(PUSH) - run
    rotations = sum(len(v) for v in ROTATION.values())
    walks = sum(len(v) for v in WALKS.values())
    assert statuses == {"done": run + rotations + walks + 1, "not_run": skipped, "aborted": 1}  # +1: v2
    assert versions == [("rotation-a-0.5rads-5s-r2", 2)]


def test_campaign_header_and_counts(summary):
    assert summary["schema"] == "sawbench.summary"
    (c,) = summary["campaigns"]
    assert (c["campaign_id"], c["created_at"], c["robot"]) == ("golden000001", "2026-01-15T09:00:00+00:00", "digit")
    assert c["controllers"] == ["a", "b"] and c["sources"] == ["hardware"]
    assert sorted(p["name"] for p in c["protocols"]) == ["energy", "push", "rotation", "velocity"]
    run = sum(len(v) for v in PUSH.values())
    done = run + sum(len(v) for v in ROTATION.values()) + sum(len(v) for v in WALKS.values())
    planned = 3 * len(PUSH) + 2 * 2 * 2 + 3 * 2
    assert c["counts"] == {"planned": planned, "done": done, "not_run": 3 * len(PUSH) - run, "pending": 1,
                           "excluded": 1, "aborted": 1, "invalid": 0}


@pytest.mark.parametrize("key", sorted(PUSH), ids=lambda k: f"{k[0]}{k[1]}{k[2]}N")
def test_push_success_rate_and_wilson_interval(summary, key):
    controller, direction, force = key
    fell = PUSH[key]
    n, k = len(fell), fell.count(False)
    row = one(summary["push"], controller=controller, direction=direction, force_n=force)
    assert (row["source"], row["duration_ms"]) == ("hardware", PUSH_MS)
    assert close(row["impulse_ns"], force * PUSH_MS / 1000)
    assert (row["trials"], row["successes"], row["planned"]) == (n, k, 3)
    assert (row["not_run"], row["pending"], row["excluded"]) == (3 - n, 0, 0)
    assert close(row["success_rate"], k / n)
    low, high = wilson(k, n)
    assert close(row["ci_low"], low) and close(row["ci_high"], high)


def test_controller_b_falls_at_weaker_pushes(summary):
    def pooled(c):
        runs = [f for (cc, _, _), fs in PUSH.items() if cc == c for f in fs]
        return runs.count(False), len(runs)

    (ka, na), (kb, nb) = pooled("a"), pooled("b")
    assert (ka, na, kb, nb) == (11, 14, 5, 10)
    # per direction: the descriptive Fisher test of the conditions both ran
    for d in ("+x", "-y"):
        runs = {c: [f for (cc, dd, _), fs in PUSH.items() if cc == c and dd == d for f in fs] for c in "ab"}
        (kda, nda), (kdb, ndb) = ((runs[c].count(False), len(runs[c])) for c in "ab")
        row = one(summary["comparisons"], condition=f"{d}, pooled over the conditions both ran")
        assert (row["controller_a"], row["controller_b"], row["n_a"], row["n_b"]) == ("a", "b", nda, ndb)
        assert close(row["value_a"], kda / nda) and close(row["value_b"], kdb / ndb)
        assert close(row["p_value"], fisher_two_sided(kda, nda, kdb, ndb))
    # over all conditions, the verdict's push success row: 11 of 14 against 5 of 10
    verdict = one(summary["verdict"], metric="push_success", kind="controllers")
    assert (verdict["n_a"], verdict["n_b"]) == (na, nb)
    assert close(verdict["value_a"], ka / na) and close(verdict["value_b"], kb / nb)
    # the weakest push that made each controller fall, per direction, as the report's rows say
    first_fall = {(c, d): min(r["force_n"] for r in summary["push"] if (r["controller"], r["direction"]) == (c, d)
                              and r["successes"] < r["trials"])
                  for c in "ab" for d in ("+x", "-y")}
    assert first_fall == {("a", "+x"): 214, ("a", "-y"): 150, ("b", "+x"): 150, ("b", "-y"): 79}


@pytest.mark.parametrize("key", sorted(ROTATION), ids=lambda k: f"{k[0]}-{k[1]}s")
def test_rotation_angular_error_and_drift(summary, key):
    controller, duration = key
    errors = [e for e, _ in ROTATION[key]]
    drifts = [d for _, d in ROTATION[key]]
    row = one(summary["rotation"], controller=controller, duration_s=duration)
    assert row["omega_rad_s"] == OMEGA and row["trials"] == len(errors)
    assert (row["planned"], row["pending"], row["excluded"]) == (2, 2 - len(errors), 0)
    assert close(row["commanded_rotation_deg"], math.degrees(OMEGA * duration))
    assert close(row["angle_error_deg_mean_abs"], sum(abs(e) for e in errors) / len(errors))
    assert close(row["angle_error_deg_bias"], sum(errors) / len(errors))          # ω > 0: sign +1
    assert close(row["drift_m_mean"], sum(drifts) / len(drifts))
    if len(errors) > 1:
        assert close(row["angle_error_deg_std"], sample_std([abs(e) for e in errors]))
        assert close(row["drift_m_std"], sample_std(drifts))
    else:   # the std of one trial is undefined: null, never 0
        assert row["angle_error_deg_std"] is None and row["drift_m_std"] is None


def test_the_correction_is_what_the_report_uses(summary):
    row = one(summary["rotation"], controller="a", duration_s=5.0)
    assert close(row["drift_m_mean"], (0.05 + 0.03) / 2)       # not (0.05 + 0.30) / 2


@pytest.mark.parametrize("controller", sorted(WALKS))
def test_velocity_accuracy(summary, controller):
    distances = [d for d, _ in WALKS[controller]]
    velocities = [d / WALK_S for d in distances]
    row = one(summary["velocity"], controller=controller)
    assert (row["commanded_m_s"], row["duration_s"], row["trials"]) == (SPEED, WALK_S, len(distances))
    assert close(row["commanded_distance_m"], SPEED * WALK_S)
    assert (row["planned"], row["excluded"]) == (3, 3 - len(distances))
    assert close(row["distance_m_mean"], sum(distances) / len(distances))
    assert close(row["distance_m_std"], sample_std(distances))
    assert close(row["velocity_m_s_mean"], sum(velocities) / len(velocities))
    assert close(row["velocity_m_s_std"], sample_std(velocities))
    assert close(row["ratio_to_commanded"], sum(velocities) / len(velocities) / SPEED)


@pytest.mark.parametrize("controller", sorted(WALKS))
def test_energy_per_metre(summary, controller):
    work = [w for _, w in WALKS[controller]]
    per_metre = [w / d for d, w in WALKS[controller]]
    row = one(summary["energy"], controller=controller)
    assert row["trials"] == len(work) and row["work_definition"] == "positive_per_joint"
    assert close(row["positive_work_j_mean"], sum(work) / len(work))
    assert close(row["positive_work_j_std"], sample_std(work))
    assert close(row["energy_j_per_m_mean"], sum(per_metre) / len(per_metre))
    assert close(row["energy_j_per_m_std"], sample_std(per_metre))
    assert row["cost_of_transport_mean"] is None          # no robot mass given


def test_velocity_comparison_welch_statistic(summary):
    """The verdict compares each walk's |velocity error|, |d / 10 s - 1 m/s|, with Welch's test."""
    ea = [abs(d / WALK_S - 1.0) for d, _ in WALKS["a"]]
    eb = [abs(d / WALK_S - 1.0) for d, _ in WALKS["b"]]
    t = (statistics.fmean(ea) - statistics.fmean(eb)) / math.sqrt(
        sample_std(ea) ** 2 / len(ea) + sample_std(eb) ** 2 / len(eb))
    df = (sample_std(ea) ** 2 / len(ea) + sample_std(eb) ** 2 / len(eb)) ** 2 / (
        (sample_std(ea) ** 2 / len(ea)) ** 2 / (len(ea) - 1) + (sample_std(eb) ** 2 / len(eb)) ** 2 / (len(eb) - 1))
    row = one(summary["verdict"], metric="velocity_abs_error_m_s", kind="controllers")
    assert close(row["estimate"], statistics.fmean(ea) - statistics.fmean(eb))
    assert close(row["p_value"], 2 * stats.t.sf(abs(t), df))


def test_warnings_name_every_truncated_incomplete_and_aborted_condition(summary):
    truncated = {(c, f"{d}, {f} N, 200 ms") for (c, d, f), fs in PUSH.items() if len(fs) < 3}
    got = {(w["controller"], w["condition"]) for w in summary["warnings"] if w["category"] == "stop-rule truncation"}
    assert got == truncated
    cats = {(w["category"], w["test"], w["controller"]) for w in summary["warnings"]}
    assert ("incomplete condition", "rotation", "b") in cats
    assert ("aborted or invalid", "velocity", "b") in cats
