"""The shipped recipes, their validation, and the samplers tested statistically."""
from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from sawbench.cli.main import main
from sawbench.errors import LookupFailed, ValidationError
from sawbench.reward import CATEGORIES, load_recipe, sample_commands, sample_domain, sample_pushes, shipped_recipe

REPO = Path(__file__).resolve().parents[2]


def test_the_shipped_recipes_carry_the_papers_numbers():
    sc, pp = shipped_recipe("sc"), shipped_recipe("sc_pp")
    for r in (sc, pp):
        assert r.episode.duration_s == 16.0 and r.episode.end_on_fall
        assert r.control.dt_s == 0.02 and r.control.pd_dt_s == 0.0005          # 50 Hz, 2 kHz
        assert r.commands.categories == CATEGORIES
        assert (r.commands.x_mps, r.commands.y_mps, r.commands.yaw_radps) == ((-0.5, 2.0), (-0.5, 0.5), (-0.5, 0.5))
        assert r.pushes.probability_per_step == 0.01 and r.reward == "single_contact"
    assert sc.commands.window_steps == (40, 100) and pp.commands.window_steps == (100, 300)
    assert sc.pushes.force_n == (200, 800) and sc.pushes.duration_s == (0.02, 0.02) and sc.pushes.direction == "horizontal"
    assert pp.pushes.force_n == (20, 200) and pp.pushes.duration_s == (0.2, 0.5) and pp.pushes.direction == "sphere"
    assert sc.domain_randomization == pp.domain_randomization
    with pytest.raises(LookupFailed, match="sc, sc_pp"):
        shipped_recipe("sc++")


def test_the_packaged_recipes_are_the_top_level_files():
    for name in ("sc", "sc_pp"):
        assert (REPO / "sawbench" / "_recipes" / f"{name}.yaml").read_bytes() == (REPO / "recipes" / f"{name}.yaml").read_bytes()


def _write_bad(tmp_path, old, new):
    text = (REPO / "recipes" / "sc.yaml").read_text(encoding="utf-8")
    assert old in text
    f = tmp_path / "bad.yaml"
    f.write_text(text.replace(old, new), encoding="utf-8")
    line = text[: text.index(old)].count("\n") + 1
    return f, line


@pytest.mark.parametrize("old,new,field,message", [
    ("window_steps: [40, 100]", "window_steps: [100, 40]", "commands.window_steps", "must not exceed"),
    ("probability_per_step: 0.01", "probability_per_step: 1.5", "pushes.probability_per_step", "less than or equal to 1"),
    ("direction: horizontal", "direction: upward", "pushes.direction", "horizontal"),
    ("com_offset_m: 0.02", "com_ofset_m: 0.02", "domain_randomization.com_ofset_m", "unknown field"),
    ("categories: [standing, sagittal", "categories: [standng, sagittal", "commands.categories.0", "standing"),
])
def test_a_bad_recipe_names_file_line_and_field(tmp_path, old, new, field, message):
    f, line = _write_bad(tmp_path, old, new)
    with pytest.raises(ValidationError) as err:
        load_recipe(f)
    problems = [p for p in err.value.problems if p.startswith(f"{f}:{line}: {field}:")]
    assert problems and message in problems[0], err.value.problems


def test_sawbench_validate_accepts_recipes_and_reward_specs(tmp_path, capsys):
    main(["validate", str(REPO / "recipes" / "sc.yaml"), str(REPO / "recipes" / "sc_pp.yaml"),
          str(REPO / "sawbench" / "_reward" / "single_contact.yaml")])
    out = capsys.readouterr().out
    assert "ok (training recipe 'sc')" in out and "ok (reward spec 'single_contact')" in out
    f, line = _write_bad(tmp_path, "duration_s: 16.0", "duration_s: -1")
    with pytest.raises(SystemExit) as exit_:
        main(["validate", str(f)])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert f"{f}:{line}: episode.duration_s:" in err, err


# ---- samplers ----

def _binomial_ok(k: int, n: int, p: float, z: float = 4.5) -> bool:
    """k within z standard deviations of Binomial(n, p)'s mean (a fixed seed keeps it reproducible)."""
    return abs(k - n * p) <= z * math.sqrt(n * p * (1 - p))


@pytest.mark.parametrize("name,window", [("sc", (40, 100)), ("sc_pp", (100, 300))])
def test_commands_respect_ranges_windows_and_categories(name, window):
    recipe = shipped_recipe(name)
    rng = np.random.default_rng(5)
    windows_per_category = np.zeros(len(CATEGORIES), dtype=int)
    n_windows = 0
    for _ in range(150):
        s = sample_commands(recipe, rng)
        assert s.command.shape == (800, 3) and s.category.shape == (800,)  # 16 s at 50 Hz
        c = s.command
        assert (c[:, 0] >= -0.5).all() and (c[:, 0] <= 2.0).all()
        assert (np.abs(c[:, 1:]) <= 0.5).all()
        lengths = np.diff(np.append(s.starts, 800))
        assert (lengths[:-1] >= window[0]).all() and (lengths <= window[1]).all()   # the last may be cut at 16 s
        for start, length in zip(s.starts, lengths):
            block = c[start:start + length]
            assert (block == block[0]).all()                                    # held for the whole window
            cat = CATEGORIES[s.category[start]]
            used = {"standing": [0, 0, 0], "sagittal": [1, 0, 0], "lateral": [0, 1, 0],
                    "rotating_in_place": [0, 0, 1], "omnidirectional": [1, 1, 1]}[cat]
            assert ((block[0] != 0) == np.array(used, dtype=bool)).all()       # zero exactly where unused
            windows_per_category[s.category[start]] += 1
            n_windows += 1
    assert (windows_per_category > 0).all()
    for k in windows_per_category:                                             # uniform over the five
        assert _binomial_ok(int(k), n_windows, 1 / 5), windows_per_category


def test_a_window_lasts_uniformly_over_its_steps():
    recipe = shipped_recipe("sc")
    rng = np.random.default_rng(8)
    lengths = np.concatenate([np.diff(sample_commands(recipe, rng, duration_s=200.0).starts) for _ in range(20)])
    # 61 possible lengths, 40..100: each about 1/61 of the windows; the mean is 70
    counts = np.bincount(lengths, minlength=101)[40:101]
    assert counts.min() > 0 and lengths.min() >= 40 and lengths.max() <= 100
    assert abs(lengths.mean() - 70) < 4.5 * math.sqrt((61 ** 2 - 1) / 12 / len(lengths))


def test_single_contact_pushes_one_percent_per_frame_one_step_each():
    recipe = shipped_recipe("sc")
    rng = np.random.default_rng(1)
    starts = frames = 0
    for _ in range(200):
        p = sample_pushes(recipe, rng)
        frames += p.force.shape[0]
        starts += len(p.start)
        assert (p.duration_steps == 1).all()                                   # one 20 ms step
        mag = np.linalg.norm(p.force_vector, axis=-1)
        assert ((mag >= 200) & (mag <= 800)).all() and (p.force_vector[:, 2] == 0).all()
        assert (np.linalg.norm(p.force, axis=-1) > 0).sum() == len(p.start)
    assert frames == 200 * 800
    assert _binomial_ok(starts, frames, 0.01), starts                          # ≈ 1 600 ± 40


def test_single_contact_pp_pushes_are_long_and_three_dimensional():
    recipe = shipped_recipe("sc_pp")
    rng = np.random.default_rng(2)
    starts = eligible = 0
    vectors, lengths = [], []
    for _ in range(300):
        p = sample_pushes(recipe, rng)
        n = p.force.shape[0]
        covered = np.minimum(p.duration_steps, n - p.start)
        assert (np.linalg.norm(p.force, axis=-1) > 0).sum() == covered.sum()   # pushes never overlap
        assert (np.diff(p.start) >= p.duration_steps[:-1]).all()
        # a push may start only at frames with none under way
        eligible += n - int((covered - 1).sum())
        starts += len(p.start)
        vectors.append(p.force_vector)
        lengths.append(p.duration_steps)
    v, lengths = np.concatenate(vectors), np.concatenate(lengths)
    assert _binomial_ok(starts, eligible, 0.01), (starts, eligible)
    mag = np.linalg.norm(v, axis=-1)
    assert mag.min() >= 20 and mag.max() <= 200
    assert lengths.min() == 10 and lengths.max() == 25                      # 200-500 ms at 20 ms
    # uniform over the sphere: each component of the unit vector has mean 0 and variance 1/3
    unit = v / mag[:, None]
    assert np.abs(unit.mean(axis=0)).max() < 4.5 * math.sqrt(1 / 3 / len(unit))
    assert np.abs(unit.var(axis=0) - 1 / 3).max() < 0.05


def test_domain_draws_stay_in_their_ranges():
    recipe = shipped_recipe("sc")
    rng = np.random.default_rng(4)
    draws = [sample_domain(recipe, rng) for _ in range(500)]
    d = recipe.domain_randomization
    for key, (lo, hi) in (("friction_scale", d.friction_range), ("mass_scale", d.mass_scale_range),
                          ("damping_scale", d.damping_scale_range), ("delay_steps", d.delay_steps_range)):
        values = np.array([x[key] for x in draws])
        assert values.min() >= lo and values.max() <= hi and values.max() - values.min() > 0.8 * (hi - lo)
    assert max(np.abs(x["com_offset_m"]).max() for x in draws) <= d.com_offset_m
    assert {x["delay_steps"] for x in draws} == {0, 1, 2}


def test_samplers_replay_from_a_seed():
    recipe = shipped_recipe("sc_pp")
    a = sample_pushes(recipe, np.random.default_rng(9))
    b = sample_pushes(recipe, np.random.default_rng(9))
    assert (a.force == b.force).all()
