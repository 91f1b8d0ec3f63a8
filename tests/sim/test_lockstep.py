"""Lock-step batches: many trials advanced together, their records their own.

The robot is the glider of tests/sim/toy_robots.py with PD drives and an IMU, the policy
a recurrent TorchScript LSTM in the style of unitree_rl_gym's (tests/sim/test_independence.py),
so a batched call must keep each trial's memory in its own row. Every trial has its own
seeded variation (friction, masses, joint noise, push onset), so the slots of a batch run
on different models. What is checked:

- with one row per policy call the lock-step engine gives every trial exactly the result
  of the one-trial engine (``--batch 1``): outcome, provenance and the trace's bytes,
  whatever the batch size and the order in which trials join;
- with the batched policy (16 rows a call) a trial's result does not change by a bit with
  the batch size, the other trials of its batch or their order, and it says so
  (``sim.policy_rows``);
- networks that cannot be batched (their rows not independent) are called per trial;
- through ``simulate_campaign``: two lock-step worker processes give the records of one,
  the progress counts trials as they finish, and an error of a trial is raised.
"""
from __future__ import annotations

import random
import sys
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from sawbench.campaign import plan_campaign  # noqa: E402
from sawbench.errors import ValidationError  # noqa: E402
from sawbench.records import Store  # noqa: E402
from sawbench.sim import runner  # noqa: E402
from sawbench.sim.batching import POLICY_ROWS, check_batched, policy_batch  # noqa: E402
from sawbench.sim.lockstep import LockstepEngine  # noqa: E402
from sawbench.sim.registry import resolve_controller  # noqa: E402
from sawbench.sim.robot import SimRobot  # noqa: E402
from sawbench.sim.targets import task_for  # noqa: E402
from sawbench.sim.worker import run_task  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_independence import EXPLICIT, ExplicitStatePolicy, NoResetPolicy, policy, write_robot, write_spec  # noqa: E402

SIM = "sim: {init_qpos_noise: 0.003, friction_range: [0.8, 1.2], mass_scale_range: [0.9, 1.1], " \
      "push_onset_jitter_s: 0.1}\n"
PROTOCOLS = {
    "push.yaml": "test: push\ndirections: ['+x', '-y']\nforces: [{force_n: 40}, {force_n: 300}]\ndurations_ms: [200]\n"
                 "trials_per_condition: 2\nstop_rule: none\nsettle_s: 0.2\nrecovery_window_s: 0.4\n" + SIM,
    "rotation.yaml": "test: rotation\nomega_rad_s: 0.8\ndurations_s: [0.4, 0.8]\ntrials: 2\nsettle_s: 0.2\n"
                     "settle_after_s: 0.2\n" + SIM,
    "energy.yaml": "test: energy\nvelocity_x_m_s: 0.5\nduration_s: 0.6\ntrials: 2\nsettle_s: 0.2\n"
                   "settle_after_s: 0.2\n" + SIM,
}


class LeakyPolicy(torch.nn.Module):
    """Nearly right: a row's output moves by 1e-7 of the other rows' sum (within the tolerance
    of the single-trial check, but not a trial's own)."""

    def __init__(self, n_in: int = 20, n_out: int = 3):
        super().__init__()
        self.layer = torch.nn.Linear(n_in, n_out)

    def forward(self, x):
        return self.layer(x) + 1e-7 * x.sum()


class CenteredPolicy(torch.nn.Module):
    """Subtracts the batch mean: a row's output depends on the other rows (cannot be batched)."""

    def __init__(self, n_in: int = 20, n_out: int = 3):
        super().__init__()
        self.layer = torch.nn.Linear(n_in, n_out)

    def forward(self, x):
        return self.layer(x - x.mean(0, keepdim=True))


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("lockstep")
    profile = write_robot(root / "robot")
    spec = write_spec(root / "policies", policy(), "g1")
    for name, text in PROTOCOLS.items():
        (root / name).write_text(text)
    camp = plan_campaign([root / n for n in PROTOCOLS], ["g1"], root / "camp", seed=11)
    tasks = [task_for(camp, t, str(profile), str(spec), camp.seed) for t in camp.schedule]
    return root, str(profile), str(spec), camp, tasks


def shuffled(tasks, seed):
    out = list(tasks)
    random.Random(seed).shuffle(out)
    return out


def results(engine_or_none, tasks) -> dict:
    return {r["trial_id"]: r for r in engine_or_none.run(tasks)}


def test_one_row_per_call_is_the_one_trial_engine_bit_for_bit(setup):
    _, _, _, _, tasks = setup
    assert len(tasks) == 14   # 8 pushes, 4 rotations, 2 energy walks
    alone = {t.trial_id: run_task(t) for t in tasks}
    assert {r["status"] for r in alone.values()} == {"done"}
    # the glider slides on its joints and never falls; the slots still finish at different ticks
    assert len({r["sim"]["details"]["physics_steps"] for r in alone.values()}) >= 3
    for batch, seed in ((5, 1), (16, 2)):
        together = results(LockstepEngine(batch, policy_rows=1), shuffled(tasks, seed))
        for tid, ref in alone.items():
            got = together[tid]
            assert got["outcome"] == ref["outcome"], (batch, tid)
            assert got["sim"] == ref["sim"], (batch, tid)
            assert got["trace"] == ref["trace"], (batch, tid)      # the Parquet bytes


def test_batched_records_do_not_depend_on_the_batch_or_the_other_trials(setup):
    _, _, _, _, tasks = setup
    ref = results(LockstepEngine(16), tasks)
    assert {r["sim"]["policy_rows"] for r in ref.values()} == {POLICY_ROWS}
    half = tasks[::2]
    for engine, subset, seed in ((LockstepEngine(3), tasks, 3), (LockstepEngine(7), half, 4),
                                 (LockstepEngine(1, POLICY_ROWS), half[:3], 5), (LockstepEngine(40), tasks, 6)):
        got = results(engine, shuffled(subset, seed))
        for task in subset:
            a, b = ref[task.trial_id], got[task.trial_id]
            assert (a["outcome"], a["sim"], a["trace"]) == (b["outcome"], b["sim"], b["trace"]), task.trial_id
    # the batched policy is the same policy: its trials are close to the one-trial engine's
    # (float32 rounding in another summation order moves a trajectory, not the behaviour)
    alone = run_task(tasks[-1])
    assert abs(ref[tasks[-1].trial_id]["outcome"]["distance_m"] - alone["outcome"]["distance_m"]) < 0.02


def test_every_way_of_keeping_memory_is_batched_and_checked(setup, tmp_path):
    root, profile, _, _, _ = setup
    robot = SimRobot.from_profile(profile)
    module = policy(seed=4)
    specs = {"method": write_spec(tmp_path, module, "g1"),
             "hidden_state": write_spec(tmp_path, ExplicitStatePolicy(module), "explicit", EXPLICIT),
             "reload": write_spec(tmp_path, NoResetPolicy(module), "plain")}
    for mode, spec in specs.items():
        controller = resolve_controller(str(spec), robot)
        assert controller.runner.reset_mode == mode
        maker, why = policy_batch(controller, 8)
        assert maker is not None, (mode, why)
        assert check_batched(controller.network, maker(), controller.input_size) is None
    # a network whose rows are not independent is refused, so its trials are called one by one
    bad = write_spec(tmp_path, CenteredPolicy(), "centered", "recurrent: {reset: none}\n")
    controller = resolve_controller(str(bad), robot)
    maker, why = policy_batch(controller, 8)
    assert maker is None and "differs from the single-trial call" in why, why
    leaky = write_spec(tmp_path, LeakyPolicy(), "leaky", "recurrent: {reset: none}\n")
    maker, why = policy_batch(resolve_controller(str(leaky), robot), 8)
    assert maker is None and "changes with what the other rows hold" in why, why


def test_a_network_that_cannot_be_batched_runs_per_trial_with_the_one_trial_records(setup, tmp_path):
    root, profile, _, camp, _ = setup
    spec = str(write_spec(tmp_path, CenteredPolicy(), "centered", "recurrent: {reset: none}\n"))
    tasks = [task_for(camp, t, profile, spec, camp.seed) for t in camp.schedule[:6]]
    together = results(LockstepEngine(4), tasks)
    for t in tasks:
        ref = run_task(t)
        assert "policy_rows" not in together[t.trial_id]["sim"]
        assert together[t.trial_id]["trace"] == ref["trace"]


def comparable(campaign_dir) -> dict:
    with Store.open(campaign_dir) as st:
        return {tid: rec.model_dump(exclude={"recorded_at", "campaign_id"}) for tid, rec in st.current().items()}


@pytest.mark.slow
def test_two_lock_step_workers_give_the_records_of_one(setup, tmp_path):
    root, profile, spec, _, _ = setup
    camps = [plan_campaign([root / n for n in PROTOCOLS], ["g1"], tmp_path / f"c{i}", seed=11) for i in (1, 2)]
    calls: list = []
    one = runner.simulate_campaign(camps[0].path, robot=profile, controller=spec, batch=4,
                                   progress=lambda f, t: calls.append((f, t)))
    two = runner.simulate_campaign(camps[1].path, robot=profile, controller=spec, batch=4, workers=2, progress=False)
    assert (one.batch, one.policy_rows, two.workers) == (4, POLICY_ROWS, 2)
    assert calls == [(i, 14) for i in range(15)]        # one call per trial as it finishes
    a, b = comparable(camps[0].path), comparable(camps[1].path)
    assert a.keys() == b.keys() and len(a) == 14
    for tid in a:
        assert a[tid] == b[tid], tid


def test_an_error_of_a_lock_step_trial_is_raised(setup, tmp_path):
    root, profile, _, camp, _ = setup
    bad = tmp_path / "wrong.yaml"
    bad.write_text(write_spec(tmp_path, policy(), "g1b").read_text().replace("default_pose_rad: [0, 0, 0]",
                                                                          "default_pose_rad: [0, 0, 0, 0]"))
    with pytest.raises(ValidationError, match="default_pose_rad has 4 values"):
        runner.simulate_campaign(camp.path, robot=profile, controller=str(bad), batch=4, progress=False,
                                 trial_ids=[camp.schedule[0].trial_id])
