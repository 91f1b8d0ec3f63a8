"""CI smoke run: train a few thousand steps, simulate one protocol with the exported spec, report.

Real components throughout: the MuJoCo environment, RecurrentPPO, an ONNX file run by ONNX
Runtime through the generic policy adapter, the record store and the report.
"""
from __future__ import annotations

import csv
import hashlib
import json

import pytest

pytest.importorskip("sb3_contrib")
pytest.importorskip("onnxruntime")

from sawbench.cli.main import main  # noqa: E402
from sawbench.train.spec import check_controller_spec  # noqa: E402

STEPS, ENVS, ROLLOUT = 2048, 2, 256            # 4 rollouts of 512 steps
VELOCITY = """\
schema_version: 2
test: velocity
name: velocity
velocity_x_m_s: 0.5
velocity_y_m_s: 0.0
duration_s: 2
trials: 2
settle_s: 0.5
settle_after_s: 0.5
"""


def _sha(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """train -> simulate -> report, through the command line."""
    root = tmp_path_factory.mktemp("smoke")
    out = root / "policy"
    main(["train", "default-biped", "--recipe", "sc", "--steps", str(STEPS), "--out", str(out), "--seed", "3",
          "--envs", str(ENVS), "--rollout-steps", str(ROLLOUT), "--batch-size", "128", "--epochs", "2",
          "--no-progress"])
    protocol = root / "velocity.yaml"
    protocol.write_text(VELOCITY)
    sim = root / "sim"
    main(["simulate", str(protocol), "--robot", "default-biped", "--controller",
          f"trained={out / 'controller.yaml'}", "--out", str(sim), "--no-progress"])
    main(["report", str(sim), "--out", str(root / "report")])
    return {"out": out, "sim": sim, "report": root / "report"}


@pytest.mark.slow
def test_the_run_writes_checkpoints_log_curve_policy_and_spec(run):
    out = run["out"]
    # 4 rollouts of 512 steps and a checkpoint every rollout (a tenth of 4 rollouts rounds up to 1)
    assert sorted(p.name for p in (out / "checkpoints").glob("*.zip")) == [
        "step_000512.zip", "step_001024.zip", "step_001536.zip", "step_002048.zip"]
    for name in ("policy.onnx", "controller.yaml", "reward_curve.png", "reward_log.csv", "training.yaml"):
        assert (out / name).is_file(), name
    assert (out / "reward_curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.parent.glob(".policy.*")), "the staging folder is gone"


def test_the_reward_log_has_one_row_per_rollout_and_terms_that_add_up(run):
    with (run["out"] / "reward_log.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["step"]) for r in rows] == [512, 1024, 1536, 2048]
    episodes = [int(r["episodes"]) for r in rows]
    assert episodes == sorted(episodes) and episodes[-1] > 0
    terms = [k for k in rows[0] if k.startswith("term_")]
    assert "term_base_height" in terms and "term_torque" in terms
    for r in rows:
        # the environment's reward is the sum of its weighted terms, so the rollout means add up too
        # (each cell has six significant digits)
        assert sum(float(r[k]) for k in terms) == pytest.approx(float(r["reward_mean"]), abs=2e-5)
        if r["episode_length_mean"]:
            assert 1 <= float(r["episode_length_mean"]) <= 800   # 16 s at 50 Hz
        # the command phases cover every step, and each term's overall mean is their shares'
        # average of its means per phase (a phase without steps has empty cells)
        shares = {p: float(r[f"share_{p}"]) for p in ("standing", "turning", "walking")}
        assert sum(shares.values()) == pytest.approx(1.0, abs=1e-5)
        for k in terms:
            parts = [shares[p] * float(r[f"{p}_{k}"]) for p in shares if r[f"{p}_{k}"] != ""]
            assert sum(parts) == pytest.approx(float(r[k]), abs=2e-5), k
            assert all(r[f"{p}_{k}"] == "" for p in shares if shares[p] == 0)


def test_the_spec_validates_with_a_relative_policy_and_the_lstm_memory(run):
    spec = check_controller_spec(run["out"] / "controller.yaml")
    assert spec.kind == "policy" and spec.policy == "policy.onnx"
    assert spec.recurrent.reset == "hidden_state"
    assert [(h.input, h.output, h.shape) for h in spec.recurrent.hidden_state] == [
        ("h_in", "h_out", [2, 1, 64]), ("c_in", "c_out", [2, 1, 64])]
    assert len(spec.joints) == 12 and len(spec.default_pose_rad) == 12


def test_the_records_are_simulated_with_the_trained_controller(run):
    out, sim = run["out"], run["sim"]
    from sawbench.store import Store

    ids = [f"velocity-trained-0.5mps-0mps-2s-r{k}" for k in (1, 2)]
    with Store.open(sim) as store:
        records = [store.latest(tid) for tid in ids]
    for rec in records:
        data = rec.model_dump(mode="json")
        assert data["source"] == "sim" and data["controller"] == "trained" and data["status"] == "done"
        info = data["sim"]["controller"]
        assert info["spec"].endswith("controller.yaml")
        assert info["spec_sha256"] == _sha(out / "controller.yaml")
        assert info["policy_sha256"] == _sha(out / "policy.onnx")
        assert info["version"].startswith("sawbench ") and " train step " in info["version"]
        assert info["type"].endswith("PolicyController")


def test_the_report_shows_the_controller(run):
    summary = json.loads((run["report"] / "summary.json").read_text())
    assert summary["campaigns"][0]["controllers"] == ["trained"]
    assert [v["controller"] for v in summary["velocity"]] == ["trained"]
    assert summary["velocity"][0]["trials"] == 2
    assert "trained" in (run["report"] / "report.html").read_text()


def test_the_folder_can_be_moved_whole_and_the_adapter_carries_the_memory(run, tmp_path, monkeypatch):
    import shutil

    import numpy as np

    from sawbench.sim.registry import load_controller_spec
    from sawbench.sim.robot import SimRobot

    moved = tmp_path / "elsewhere" / "policy"
    shutil.copytree(run["out"], moved)
    monkeypatch.chdir(tmp_path)               # neither the old folder nor the new one
    robot = SimRobot.from_profile("default-biped")
    controller = load_controller_spec(moved / "controller.yaml", robot)
    runner = controller.runner
    assert runner.path == (moved / "policy.onnx").resolve()
    assert runner.reset_mode == "hidden_state"
    obs = np.linspace(-0.5, 0.5, controller.obs_dim)
    first, second = runner(obs), runner(obs)
    assert np.max(np.abs(first - second)) > 1e-6      # the LSTM state was fed back
    runner.reset()
    np.testing.assert_array_equal(runner(obs), first)  # and zeroed at a reset



def test_the_last_checkpoint_is_the_exported_policy(run):
    import pickle

    import numpy as np
    from sb3_contrib import RecurrentPPO

    from sawbench.train.onnx_check import max_action_difference

    ckpt = run["out"] / "checkpoints"
    model = RecurrentPPO.load(ckpt / "step_002048.zip", device="cpu")
    with (ckpt / "step_002048.vecnormalize.pkl").open("rb") as f:
        normalizer = pickle.load(f)   # what VecNormalize.load reads, without an environment to wrap
    observations = np.random.default_rng(0).normal(0, 0.3, size=(15, model.observation_space.shape[0]))
    assert max_action_difference(model, normalizer, run["out"] / "policy.onnx", observations) <= 1e-5


def test_a_run_resumes_from_a_checkpoint_and_stops_at_its_time_limit(run, tmp_path):
    import yaml

    from sawbench.train import train_policy

    lines = []
    result = train_policy("default-biped", "sc", 2048, tmp_path / "resumed", seed=3, n_envs=ENVS, n_steps=ROLLOUT,
                          batch_size=128, n_epochs=2, resume=run["out"] / "checkpoints" / "step_001024.zip",
                          time_limit_s=1e-6, progress=lambda step, total, stats: lines.append((step, stats)))
    with (result.out / "reward_log.csv").open() as f:
        rows = list(csv.DictReader(f))
    # the first run's rows up to the checkpoint, then one rollout: the time limit stopped the next
    assert [int(r["step"]) for r in rows] == [512, 1024, 1536] and result.steps == 1536
    with (run["out"] / "reward_log.csv").open() as f:
        first = list(csv.DictReader(f))
    assert rows[:2] == [{k: r[k] for k in rows[0]} for r in first[:2]]
    doc = yaml.safe_load((result.out / "training.yaml").read_text())
    assert doc["stopped_by_time_limit"] is True and doc["resumed_from"].endswith("step_001024.zip")
    assert (result.out / "sb3" / "progress.csv").is_file()               # Stable-Baselines3's own log
    ends = [s for _, s in lines if s.get("rollout_end")]
    assert len(ends) == 1 and ends[0]["step"] == 1536                    # a line with that rollout's numbers
