"""``sawbench train`` on the command line: help, missing extras, output folder rules."""
from __future__ import annotations

import subprocess
import sys

import pytest

from typer.testing import CliRunner

from sawbench.cli.main import app, main
from sawbench.errors import ValidationError
from sawbench.train.run import MANIFEST, check_output_folder

#: Python code that hides the training packages, as on an install without the ``train`` extra.
BLOCK = "import sys\nfor m in ('torch', 'stable_baselines3', 'sb3_contrib'):\n    sys.modules[m] = None\n"


def _python(code: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BLOCK + code], cwd=cwd, capture_output=True, text=True, timeout=300)


def test_help_has_an_example():
    result = CliRunner().invoke(app, ["train", "--help"], terminal_width=200)
    assert result.exit_code == 0, result.output
    assert "Example" in result.output and "sawbench train default-biped" in result.output


def test_without_the_extra_it_names_the_extra_and_exits_non_zero(tmp_path):
    done = _python("from sawbench.cli.main import main\n"
                   f"main(['train', 'default-biped', '--steps', '100', '--out', {str(tmp_path / 'x')!r}])", tmp_path)
    assert done.returncode == 2
    assert "pip install 'sawbench[train]'" in done.stderr and "torch" in done.stderr
    assert "Traceback" not in done.stderr
    assert not (tmp_path / "x").exists()


def test_without_torch_sawbench_and_the_other_commands_still_work(tmp_path):
    done = _python("import sawbench, sawbench.train\nfrom sawbench.cli.main import main\n"
                   "main(['simulate', '--help'])\nprint('torch loaded:', sys.modules.get('torch') is not None)",
                   tmp_path)
    assert done.returncode == 0, done.stderr
    assert "torch loaded: False" in done.stdout


def test_an_existing_folder_that_is_not_a_training_run_is_refused(tmp_path):
    (tmp_path / "mine.txt").write_text("keep me")
    with pytest.raises(ValidationError, match="not the output of `sawbench train`"):
        check_output_folder(tmp_path, force=True)
    assert (tmp_path / "mine.txt").read_text() == "keep me"


def test_a_previous_run_is_replaced_only_with_force(tmp_path):
    (tmp_path / MANIFEST).write_text("policy.onnx\n")
    with pytest.raises(ValidationError, match="--force"):
        check_output_folder(tmp_path, force=False)
    check_output_folder(tmp_path, force=True)        # allowed: no exception
    check_output_folder(tmp_path / "new", force=False)  # a new folder is fine
    with pytest.raises(ValidationError, match="parent folder"):
        check_output_folder(tmp_path / "no" / "such", force=False)


def test_bad_options_exit_2_naming_the_option(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["train", "default-biped", "--steps", "100", "--out", str(tmp_path / "o"), "--envs", "2",
              "--rollout-steps", "16", "--batch-size", "64"])
    assert exit_.value.code == 2
    assert "--batch-size) 64" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_an_unknown_recipe_exits_2_listing_the_recipes_and_leaves_nothing(tmp_path, capsys):
    pytest.importorskip("sb3_contrib")
    with pytest.raises(SystemExit) as exit_:
        main(["train", "default-biped", "--recipe", "bogus", "--steps", "100", "--out", str(tmp_path / "o"),
              "--no-progress"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "unknown recipe 'bogus'" in err and "sc_pp" in err
    assert list(tmp_path.iterdir()) == []     # neither the folder nor its staging folder


def test_force_refuses_a_previous_run_holding_files_of_the_users(tmp_path):
    (tmp_path / MANIFEST).write_text("policy.onnx\ncontroller.yaml\n")
    (tmp_path / "policy.onnx").write_bytes(b"onnx")
    (tmp_path / "controller.yaml").write_text("kind: onnx\n")
    (tmp_path / "sim").mkdir()
    (tmp_path / "sim" / "campaign.yaml").write_text("a campaign simulated with the policy\n")
    (tmp_path / "notes.txt").write_text("keep me")
    with pytest.raises(ValidationError, match=r"did not write \(notes.txt, sim/\)"):
        check_output_folder(tmp_path, force=True)
    assert (tmp_path / "notes.txt").read_text() == "keep me" and (tmp_path / "sim" / "campaign.yaml").is_file()
    (tmp_path / "notes.txt").unlink()
    (tmp_path / "sim" / "campaign.yaml").unlink()
    (tmp_path / "sim").rmdir()
    check_output_folder(tmp_path, force=True)  # only the run's own files: replaced


def test_help_fits_80_columns_with_every_option_whole():
    result = CliRunner().invoke(app, ["train", "--help"], terminal_width=80, env={"COLUMNS": "80"})
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert max(len(line) for line in lines) <= 80
    assert "…" not in result.output                      # no option name or help cut short
    for option in ("--checkpoint-every", "--rollout-steps", "--hyperparameters", "--time-limit", "--resume",
                   "--mirror", "--tensorboard"):
        assert option in result.output
    own = [line for line in lines if "--force" in line or "--progress" in line or "--tensorboard" in line]
    assert own and not any("<bool>" in line for line in own)


def test_a_log_gets_one_line_per_rollout(capsys, monkeypatch):
    from sawbench.cli.train import training_progress

    monkeypatch.setattr(sys.stderr, "isatty", lambda: False)
    with training_progress(True, 4096) as progress:
        progress(512, 4096, {})                           # a step: nothing in a log
        progress(1024, 4096, {"rollout_end": True, "episode_reward_mean": 12.5, "episode_length_mean": 40.0,
                              "reward_mean": 0.31})
        progress(2048, 4096, {"rollout_end": True, "episode_reward_mean": None, "reward_mean": 0.3})
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2
    assert err[0].startswith("train: 1024/4096 steps (25 %)") and "episode reward 12.50, length 40" in err[0]
    assert "no episode ended in this rollout" in err[1] and "reward per step 0.300" in err[1]
