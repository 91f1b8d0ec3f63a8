"""The trial runner: seeds, chains and the stop rule, records, resume, workers, CLI wiring."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

from sawbench.campaign import Trial, plan_campaign
from sawbench.records import Store, load_records
from sawbench.sim import runner

sys.path.insert(0, str(Path(__file__).resolve().parent))  # toy_robots, also for worker processes
import toy_robots as toys  # noqa: E402

PUSH = """\
test: push
directions: ["+x", "-y"]
forces: [{force_n: 5}, {force_n: 150}, {force_n: 200}]
durations_ms: [300]
trials_per_condition: 3
stop_rule: %s
settle_s: 0.5
recovery_window_s: 2
sim: {push_onset_jitter_s: 0.2, init_qpos_noise: 0.001}
"""
ZERO = "toy_robots:ZeroController"
GLIDE = "toy_robots:GliderController"


def plan_push(tmp_path: Path, stop_rule: str, name="camp"):
    proto = tmp_path / f"push_{stop_rule}.yaml"
    proto.write_text(PUSH % stop_rule)
    return plan_campaign([proto], ["zero"], tmp_path / name, seed=7)


@pytest.fixture
def post_profile(tmp_path):
    return str(toys.write_post(tmp_path / "post"))


def comparable(campaign_dir) -> dict:
    """Current records without the wall-clock time, keyed by trial id."""
    with Store.open(campaign_dir) as st:
        return {tid: rec.model_dump(exclude={"recorded_at"}) for tid, rec in st.current().items()}


# -- seeds and chains ----------------------------------------------------------------------

def test_trial_seed_depends_on_campaign_seed_and_trial_only():
    a = runner.trial_seed(7, "push-a-+x-79N-200ms-r1")
    assert a == runner.trial_seed(7, "push-a-+x-79N-200ms-r1")
    assert a != runner.trial_seed(8, "push-a-+x-79N-200ms-r1")
    assert a != runner.trial_seed(7, "push-a-+x-79N-200ms-r2")
    assert 0 <= a < 2 ** 32


def test_chains_follow_the_stop_rule():
    def row(order, rule, direction, force, dur, rep, test="push"):
        return Trial(order=order, trial_id=f"{test}-{direction}-{force}-{dur}-r{rep}", test=test, protocol="p",
                     controller="c", repeat=rep, condition_id=f"{direction}-{force}-{dur}", direction=direction,
                     force_n=float(force), duration_ms=float(dur), stop_rule=rule)

    rows = [row(1, "escalation", "+x", 79, 200, 1), row(2, "escalation", "+x", 79, 200, 2),
            row(3, "escalation", "+x", 100, 200, 1), row(4, "escalation", "+x", 79, 400, 1),
            row(5, "escalation", "-x", 79, 200, 1)]
    chains = [[r.order for r in c] for c in runner.build_chains(rows)]
    assert chains == [[1, 2, 3], [4], [5]]   # one chain per direction x duration, ascending impulse
    rows = [row(1, "first_failure", "+x", 79, 200, 1), row(2, "first_failure", "+x", 79, 200, 2),
            row(3, "first_failure", "+x", 100, 200, 1), row(4, "none", "+y", 79, 200, 1),
            row(5, "none", "+y", 79, 200, 2)]
    assert [[r.order for r in c] for c in runner.build_chains(rows)] == [[1, 2], [3], [4], [5]]


# -- whole runs on the post ----------------------------------------------------------------

def status_of(campaign_dir) -> dict:
    df = load_records(campaign_dir)
    return {r.trial_id: (r.status, None if r.status != "done" else bool(r.fell)) for r in df.itertuples()}


def test_escalation_stop_rule_and_records(tmp_path, post_profile):
    c = plan_push(tmp_path, "escalation")
    summary = runner.simulate_campaign(c.path, robot=post_profile, controller=ZERO, progress=False)
    st = status_of(c.path)
    for d in ("+x", "-y"):
        # 5 N never tips the post; 150 N does at once; the stronger 200 N is then not run.
        assert [st[f"push-zero-{d}-5N-300ms-r{k}"] for k in (1, 2, 3)] == [("done", False)] * 3
        assert st[f"push-zero-{d}-150N-300ms-r1"] == ("done", True)
        assert {st[f"push-zero-{d}-150N-300ms-r{k}"] for k in (2, 3)} == {("not_run", None)}
        assert {st[f"push-zero-{d}-200N-300ms-r{k}"] for k in (1, 2, 3)} == {("not_run", None)}
    assert (summary.done, summary.fell, summary.not_run, summary.aborted) == (8, 2, 10, 0)
    df = load_records(c.path)
    assert set(df["source"]) == {"sim"} and set(df["robot"]) == {"post"}
    with Store.open(c.path) as store:
        rec = store.latest("push-zero-+x-5N-300ms-r2")
    assert rec.sim["seed"] == runner.trial_seed(7, rec.trial_id)
    assert rec.sim["robot"]["name"] == "post" and rec.sim["controller"]["spec"] == ZERO
    assert rec.sim["sawbench_version"] and rec.sawbench_version
    assert 0 <= rec.sim["variation"]["push_onset_jitter_s"] <= 0.2
    assert rec.measured_force_n == 5 and rec.measured_duration_ms == pytest.approx(300)


def test_first_failure_runs_stronger_impulses(tmp_path, post_profile):
    c = plan_push(tmp_path, "first_failure")
    runner.simulate_campaign(c.path, robot=post_profile, controller=ZERO, progress=False)
    st = status_of(c.path)
    assert st["push-zero-+x-200N-300ms-r1"] == ("done", True)
    assert st["push-zero-+x-200N-300ms-r2"] == ("not_run", None)


def test_repeats_differ_but_reruns_are_identical(tmp_path, post_profile):
    c1, c2 = plan_push(tmp_path, "none", "one"), plan_push(tmp_path, "none", "two")
    ids = [f"push-zero-+x-5N-300ms-r{k}" for k in (1, 2, 3)]
    for c in (c1, c2):
        runner.simulate_campaign(c.path, robot=post_profile, controller=ZERO, progress=False, trial_ids=ids)
    a, b = comparable(c1.path), comparable(c2.path)
    for tid in ids:
        a[tid].pop("campaign_id"), b[tid].pop("campaign_id")
        assert a[tid] == b[tid]
    onsets = {a[t]["sim"]["details"]["push_onset_s"] for t in ids}
    assert len(onsets) == 3   # seeded jitter: repeats are not copies


def test_resume_after_interruption(tmp_path, post_profile, monkeypatch):
    c = plan_push(tmp_path, "escalation")
    real = runner.execute_trial
    calls = {"n": 0}

    def flaky(task):
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt
        return real(task)

    monkeypatch.setattr(runner, "execute_trial", flaky)
    with pytest.raises(KeyboardInterrupt):
        runner.simulate_campaign(c.path, robot=post_profile, controller=ZERO, progress=False)
    partial = comparable(c.path)
    assert len([r for r in partial.values() if r["status"] == "done"]) == 3
    monkeypatch.setattr(runner, "execute_trial", real)
    summary = runner.simulate_campaign(c.path, robot=post_profile, controller=ZERO, progress=False)
    assert summary.trials_already_recorded == len(partial)
    final = comparable(c.path)
    assert len(final) == 18 and all(r["version"] == 1 for r in final.values())
    for tid, rec in partial.items():
        assert final[tid] == rec
    # Same outcome as an uninterrupted run of the same campaign.
    fresh = plan_push(tmp_path, "escalation", "fresh")
    runner.simulate_campaign(fresh.path, robot=post_profile, controller=ZERO, progress=False)
    assert status_of(fresh.path) == status_of(c.path)


@pytest.mark.slow
def test_two_workers_give_the_same_records_as_one(tmp_path, post_profile):
    one, two = plan_push(tmp_path, "escalation", "one"), plan_push(tmp_path, "escalation", "two")
    runner.simulate_campaign(one.path, robot=post_profile, controller=ZERO, progress=False, workers=1)
    s = runner.simulate_campaign(two.path, robot=post_profile, controller=ZERO, progress=False, workers=2)
    assert s.workers == 2
    a, b = comparable(one.path), comparable(two.path)
    assert a.keys() == b.keys()
    for tid in a:
        a[tid].pop("campaign_id"), b[tid].pop("campaign_id")
        assert a[tid] == b[tid], tid


# -- walks, errors, planning from protocols, CLI -------------------------------------------

def test_velocity_and_energy_share_the_walk(tmp_path):
    profile = toys.write_glider(tmp_path / "glider", yaw_rad=-0.4)
    sim = "settle_s: 0.5\nsim: {init_qpos_noise: 0.0, mass_scale_range: [0.9, 1.1]}\n"
    (tmp_path / "v.yaml").write_text("test: velocity\nvelocity_x_m_s: 0.6\nduration_s: 3\ntrials: 2\n"
                                     "settle_after_s: 1.5\n" + sim)
    (tmp_path / "e.yaml").write_text("test: energy\nvelocity_x_m_s: 0.6\nduration_s: 3\ntrials: 2\n"
                                     "settle_after_s: 1.5\n" + sim)
    c = plan_campaign([tmp_path / "v.yaml", tmp_path / "e.yaml"], ["glide"], tmp_path / "camp", seed=1)
    assert {r.test for r in c.schedule} == {"velocity"}
    runner.simulate_campaign(c.path, robot=str(profile), controller=GLIDE, progress=False)
    df = load_records(c.path)
    assert list(df["status"]) == ["done", "done"]
    assert df["distance_m"].tolist() == pytest.approx([1.8, 1.8], abs=3e-3)
    with Store.open(c.path) as st:
        for rec in st.current().values():
            mass = rec.sim["robot_mass_kg"]   # varied per trial
            assert rec.positive_work_j == pytest.approx(0.5 * mass * 0.6 ** 2, rel=0.02)
            assert rec.work_definition == "positive_per_joint"
    masses = {rec.sim["robot_mass_kg"] for rec in Store.open(c.path).current().values()}
    assert len(masses) == 2 and all(abs(m / toys.GLIDER_MASS_KG - 1) <= 0.1 + 1e-9 for m in masses)


def test_blowup_is_recorded_as_aborted(tmp_path):
    c, s = toys.simulate_exploding_glider(tmp_path)
    assert s.aborted == 1 and s.done == 0
    with Store.open(c.path) as st:
        (rec,) = st.current().values()
    assert rec.status == "aborted" and "non-finite" in rec.notes
    assert rec.sim["error"]["kind"] == "numerical"


def test_cached_robot_matches_a_fresh_one(tmp_path):
    import numpy as np

    from sawbench.sim.robot import SimRobot
    from sawbench.sim.variation import Variation
    profile = str(toys.write_glider(tmp_path / "g"))
    loaded = runner._load(profile, GLIDE)
    # Vary twice: the second variation must start from the nominal model, not compound.
    for v in (Variation(seed=1, friction_scale=1.2, mass_scale=1.05, delay_steps=1),
              Variation(seed=2, friction_scale=1.07, mass_scale=0.95, delay_steps=2)):
        runner.apply_variation(loaded, v)
    fresh = SimRobot.from_profile(profile, v)
    for name in ("geom_friction", "body_mass", "body_inertia"):
        np.testing.assert_allclose(getattr(loaded.robot.model, name), getattr(fresh.model, name), rtol=1e-12)
    assert loaded.robot.drive.delay_steps == fresh.drive.delay_steps == 2
    assert loaded.robot.mass_kg == pytest.approx(0.95 * toys.GLIDER_MASS_KG) == fresh.mass_kg


def test_cli_plans_runs_and_resumes(tmp_path, post_profile):
    from typer.testing import CliRunner

    from sawbench.cli.main import app
    proto = tmp_path / "push.yaml"
    proto.write_text(PUSH % "escalation")
    args = ["simulate", str(proto), "--robot", post_profile, "--controller", ZERO, "--out", str(tmp_path / "c"),
            "--no-progress", "--seed", "3"]
    first = CliRunner().invoke(app, args)
    assert first.exit_code == 0, first.output
    assert "8 done (2 fell), 10 not run" in first.output
    again = CliRunner().invoke(app, args)
    assert again.exit_code == 0 and "18 already recorded" in again.output
    df = load_records(tmp_path / "c")
    assert (df["status"] != "pending").all() and set(df["controller"]) == {"ZeroController"}


def test_controller_mapping_for_several_controllers(tmp_path):
    proto = tmp_path / "r.yaml"
    proto.write_text("test: rotation\ndurations_s: [1]\ntrials: 1\n")
    c = plan_campaign([proto], ["a", "b"], tmp_path / "camp")
    assert runner.controller_specs(c, "a=x:y,b=z:w") == {"a": "x:y", "b": "z:w"}
    assert runner.controller_specs(c, "b") == {"b": "b"}
    with pytest.raises(runner.CampaignError, match="say which one"):
        runner.controller_specs(c, "pkg:make")
    assert math.isclose(len(c.schedule), 2)


def test_a_hardware_campaign_is_not_simulated_into(tmp_path):
    from sawbench.campaign import plan_campaign
    from sawbench.errors import CampaignError
    from sawbench.records import record_trial
    from sawbench.sim.runner import simulate_campaign

    p = tmp_path / "rot.yaml"
    p.write_text("test: rotation\ndurations_s: [1]\ntrials: 2\n")
    c = plan_campaign([p], ["a"], tmp_path / "c")
    record_trial(c, "rotation-a-0.5rads-1s-r1", {"angle_error_deg": "1", "drift_m": "0"})
    with pytest.raises(CampaignError, match="hardware records of controller"):
        simulate_campaign(c.path, controller="a=default", progress=False)


def test_no_function_of_the_run_loop_is_over_80_lines():
    import ast

    source = Path(runner.__file__).read_text(encoding="utf-8")
    long = [(node.name, node.end_lineno - node.lineno + 1) for node in ast.walk(ast.parse(source))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno + 1 > 80]
    assert not long, long
