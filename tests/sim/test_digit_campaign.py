"""The paper's Digit policies and the Booster T1 through the command line, on a few trials.

`sawbench simulate` plans and runs short versions of the push and velocity protocols on
the third-party models in ../shared, then `sawbench report` reports on the campaigns, and
the report's summary.json is checked against the records and against the numbers of the
roadrunner interface notes (shared/docs/roadrunner-digit-interface.md §8). The long
measurements are docs/measure_digit.py's (docs/digit.md).
"""
from __future__ import annotations

import contextlib
import io
import json

import pytest

from paths import SHARED
from sawbench.cli.main import main

DIGIT = SHARED / "third_party" / "roadrunner-digit"
T1 = SHARED / "third_party" / "booster-t1"

pytestmark = pytest.mark.skipif(not (DIGIT.is_dir() and T1.is_dir()),
                                reason="../shared third-party Digit and T1 models are not available")

#: No seeded variation: the nominal robot, as in the interface notes' measurements.
NO_VARIATION = """\
sim:
  init_qpos_noise: 0.0
  push_onset_jitter_s: 0.0
  friction_range: [1.0, 1.0]
  mass_scale_range: [1.0, 1.0]
  delay_steps_range: [0, 0]
"""

#: Two conditions, one trial each: the paper's smallest push, and a -y push.
PUSH = """\
test: push
name: push
directions: ["+x", "-y"]
forces: [{force_n: 79}]
durations_ms: [200]
trials_per_condition: 1
settle_s: 1.5
recovery_window_s: 2.0
""" + NO_VARIATION

WALK_S = 3.0
VELOCITY = f"""\
test: velocity
name: velocity
velocity_x_m_s: 1.0
duration_s: {WALK_S}
trials: 1
settle_s: 2.0
settle_after_s: 3.0
""" + NO_VARIATION

# Bounds on the distance of a 1 m/s x 3 s walk measured after standing 3 s, derived from
# the interface notes' 10 s walks (§8). Single-contact: 9.41 m in 10 s and 0.963 m/s over
# the last 5 s, so start-up costs about 10 x 0.963 - 9.41 = 0.22 m; it moves 0.16 m after
# the stand command: 3 x 0.963 - 0.22 + 0.16 = 2.83 m. Clock: 9.72 m, 1.02 m/s, 0.43 m after
# the stop: 3 x 1.02 - 0.48 + 0.43 = 3.01 m. Allowed: about +-12 % around these.
EXPECTED_DISTANCE_M = {"single_contact": (2.5, 3.2), "clock": (2.65, 3.4)}


def run_cli(argv: list[str]) -> str:
    """Run `sawbench ARGV` with its output captured; fail on a non-zero exit; return stdout."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main(argv)
        except SystemExit as exc:
            if exc.code not in (0, None):
                pytest.fail(f"sawbench {' '.join(argv)} exited {exc.code}: {err.getvalue()}{out.getvalue()}")
    return out.getvalue()


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """Simulate the three short campaigns and report on them; yields (summary, campaign dirs)."""
    mp = pytest.MonkeyPatch()
    mp.setenv("SAWBENCH_DIGIT_DIR", str(DIGIT))
    mp.setenv("SAWBENCH_T1_DIR", str(T1))
    tmp = tmp_path_factory.mktemp("digit-campaign")
    (tmp / "push.yaml").write_text(PUSH)
    (tmp / "velocity.yaml").write_text(VELOCITY)
    dirs = {"push": tmp / "push", "digit": tmp / "digit", "t1": tmp / "t1"}
    run_cli(["simulate", str(tmp / "push.yaml"), "--robot", "digit", "--controller", "single-contact",
             "--out", str(dirs["push"]), "--no-progress"])
    run_cli(["plan", str(tmp / "velocity.yaml"), "--controller", "single_contact", "--controller", "clock",
             "--robot", "digit", "--out", str(dirs["digit"])])
    run_cli(["simulate", str(dirs["digit"]), "--robot", "digit",
             "--controller", "single_contact=single-contact,clock=clock", "--no-progress"])
    run_cli(["simulate", str(tmp / "velocity.yaml"), "--robot", "booster_t1", "--controller", "walk",
             "--out", str(dirs["t1"]), "--no-progress"])
    # The three campaigns run different tests, so one controller name means one policy: pool.
    run_cli(["report", *(str(d) for d in dirs.values()), "--pool-campaigns", "--out", str(tmp / "report")])
    summary = json.loads((tmp / "report" / "summary.json").read_text())
    yield summary, dirs
    mp.undo()


def _records(campaign_dir):
    from sawbench.records import load_records
    df = load_records(campaign_dir)
    return {r["trial_id"]: r for r in df.to_dict("records")}


@pytest.mark.slow
def test_push_conditions_are_reported_one_trial_each(report):
    summary, dirs = report
    recs = _records(dirs["push"])
    rows = {(r["direction"], r["force_n"], r["duration_ms"]): r
            for r in summary["push"] if r["controller"] == "single_contact"}
    assert set(rows) == {("+x", 79.0, 200.0), ("-y", 79.0, 200.0)}
    for (direction, _, _), row in rows.items():
        rec = recs[f"push-single_contact-{direction}-79N-200ms-r1"]
        assert rec["status"] == "done" and rec["source"] == "sim"
        assert row["trials"] == 1 and row["impulse_ns"] == pytest.approx(79 * 0.2)
        assert row["successes"] == (0 if rec["fell"] else 1)
    # The paper's smallest impulse (15.8 N·s) is far below what the policy withstands while standing.
    assert rows[("+x", 79.0, 200.0)]["successes"] == 1


def test_digit_policies_walk_the_commanded_distance(report):
    summary, dirs = report
    recs = _records(dirs["digit"])
    rows = {r["controller"]: r for r in summary["velocity"] if r["controller"] in EXPECTED_DISTANCE_M}
    assert set(rows) == set(EXPECTED_DISTANCE_M)
    for name, (low, high) in EXPECTED_DISTANCE_M.items():
        rec = recs[f"velocity-{name}-1mps-0mps-3s-r1"]
        row = rows[name]
        assert rec["status"] == "done"
        assert row["trials"] == 1 and row["commanded_m_s"] == 1.0 and row["duration_s"] == WALK_S
        assert row["distance_m_mean"] == pytest.approx(rec["distance_m"])
        assert row["velocity_m_s_mean"] == pytest.approx(rec["distance_m"] / WALK_S)
        assert row["distance_m_std"] is None  # one trial: no sample std
        assert low <= rec["distance_m"] <= high, (name, rec["distance_m"])
        # Walks straight: the sideways part is small against the distance (0.22 m over 9.4 m in §8).
        assert abs(rec["lateral_offset_m"]) < 0.15 * rec["distance_m"]


def test_t1_walks_forward(report):
    summary, dirs = report
    rec = _records(dirs["t1"])["velocity-walk-1mps-0mps-3s-r1"]
    row = next(r for r in summary["velocity"] if r["controller"] == "walk")
    assert rec["status"] == "done" and row["trials"] == 1
    assert row["velocity_m_s_mean"] == pytest.approx(rec["distance_m"] / WALK_S)
    # The report's own plausibility band for a walk: 0.5-1.5 x the commanded distance.
    assert 0.5 * WALK_S <= rec["distance_m"] <= 1.5 * WALK_S
    campaigns = {c["robot"] for c in summary["campaigns"]}
    assert campaigns == {"digit", "booster_t1"}


def test_the_three_campaigns_are_complete(report):
    summary, _ = report
    for c in summary["campaigns"]:
        assert c["counts"]["done"] == c["counts"]["planned"], c
        assert c["sources"] == ["sim"]
