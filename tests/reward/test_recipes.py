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
        assert r.commands.categories == CATEGORIES[:5]                         # the paper's five
        assert (r.commands.x_mps, r.commands.y_mps, r.commands.yaw_radps) == ((-0.5, 2.0), (-0.5, 0.5), (-0.5, 0.5))
        assert r.pushes.probability_per_step == 0.01 and r.reward == "single_contact"
    assert sc.commands.window_steps == (40, 100) and pp.commands.window_steps == (100, 300)
    assert sc.pushes.force_n == (200, 800) and sc.pushes.duration_s == (0.02, 0.02) and sc.pushes.direction == "horizontal"
    assert pp.pushes.force_n == (20, 200) and pp.pushes.duration_s == (0.2, 0.5) and pp.pushes.direction == "sphere"
    assert sc.domain_randomization == pp.domain_randomization
    with pytest.raises(LookupFailed, match="clock, sc, sc_pp"):
        shipped_recipe("sc++")


def test_the_recipes_carry_the_authors_randomization():
    # osudrl/roadrunner env/robots/digit/dynamics_randomization.json, as genericenv.py and
    # generic_sim.py apply it, and the state noise of both policies' experiment.info
    for name in ("sc", "sc_pp", "clock"):
        r = shipped_recipe(name)
        d = r.domain_randomization
        assert d.per_body and d.friction_range == (0.8, 1.2) and d.mass_scale_range == (0.75, 1.25)
        assert d.damping_scale_range == (0.5, 3.5) and d.com_offset_m == 0.05
        assert d.torque_delay_s == (0.002, 0.0035)          # randint(4, 8) cycles of 0.5 ms: 4..7
        assert d.delay_steps_range == (0, 0)                # no delay of whole control steps
        assert d.motor_strength_range == (0.9, 1.0) and d.floor_tilt_rad == 0.05 and d.encoder_offset_rad == 0.05
        assert d.contact_stiffness_scale_range == d.spring_scale_range == (0.9, 1.1)
        n = r.observation_noise
        assert (n.orientation_rad, n.angular_velocity_radps, n.joint_position_rad, n.joint_velocity_radps) == \
            (0.05, 0.1, 0.01, 0.1)
        assert r.initial_state.heading_rad == (-3.141593, 3.141593)
        assert r.commands.dead_zone.x_mps == r.commands.dead_zone.y_mps == r.commands.dead_zone.yaw_radps == 0.1
        assert r.control.rate_jitter_hz == (0, 5)
    clock = shipped_recipe("clock")
    assert clock.reward == "periodic_clock" and clock.episode.min_reward == 0.4 and clock.episode.duration_s == 6.0
    assert (clock.clock.cycle_time_s, clock.clock.swing_ratio, clock.clock.period_shifts) == (0.7, 0.5, (0.0, 0.5))
    assert clock.pushes.probability_per_step == 0.0
    assert clock.commands.category_weights == (0.2, 0.2, 0.3, 0.1, 0.2)


def test_the_default_biped_has_its_own_mass_and_centre_of_mass_ranges_and_digit_the_authors():
    # by hand: Digit's mass concentration sqrt(sum m^2)/M is 0.375, the biped's 0.598
    # (benchmarks/bench_train.py --mass-spread); 0.25 x 0.375 / 0.598 = 0.157, 0.05 x 0.627 = 0.031
    for name in ("sc", "sc_pp", "clock"):
        r = shipped_recipe(name)
        biped = r.for_robot("default_biped").domain_randomization
        assert biped.mass_scale_range == (0.843, 1.157) and biped.com_offset_m == 0.031
        assert biped.model_dump(exclude={"mass_scale_range", "com_offset_m"}) == \
            r.domain_randomization.model_dump(exclude={"mass_scale_range", "com_offset_m"})
        assert "0.627" in r.robots["default_biped"].reason
        for other in ("digit", "booster_t1"):
            assert r.for_robot(other) is r and r.domain_randomization.com_offset_m == 0.05


def test_the_torque_delay_is_drawn_over_whole_physics_steps():
    recipe = shipped_recipe("sc")
    rng = np.random.default_rng(3)
    kw = {"n_bodies": 13, "n_dofs": 18}
    at_2khz = {sample_domain(recipe, rng, physics_dt_s=0.0005, **kw)["torque_delay_steps"] for _ in range(300)}
    at_1khz = {sample_domain(recipe, rng, physics_dt_s=0.001, **kw)["torque_delay_steps"] for _ in range(300)}
    assert at_2khz == {4, 5, 6, 7} and at_1khz == {2, 3}     # 2.0-3.5 ms


def test_the_packaged_recipes_are_the_top_level_files():
    for name in ("sc", "sc_pp", "clock"):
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
    ("com_offset_m: 0.05", "com_ofset_m: 0.05", "domain_randomization.com_ofset_m", "unknown field"),
    ("torque_delay_s: [0.002, 0.0035]", "torque_delay_s: [0.004, 0.002]", "domain_randomization.torque_delay_s",
     "must not exceed"),
    ("categories: [standing, sagittal", "categories: [standng, sagittal", "commands.categories.0", "standing"),
    ("      com_offset_m: 0.031", "      com_offset: 0.031", "robots.default_biped.domain_randomization.com_offset",
     "unknown field"),
    ("mass_scale_range: [0.843, 1.157]", "mass_scale_range: [1.157, 0.843]",
     "robots.default_biped.domain_randomization.mass_scale_range", "must not exceed"),
    ("    reason: >-", "    why: >-", "robots.default_biped.why", "unknown field"),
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
            used = np.array({"standing": [0, 0, 0], "sagittal": [1, 0, 0], "lateral": [0, 1, 0],
                             "rotating_in_place": [0, 0, 1], "omnidirectional": [1, 1, 1]}[cat], dtype=bool)
            assert (block[0][~used] == 0).all()                                # zero where unused
            # where used: drawn, or zeroed by the dead zone of 0.1
            assert ((np.abs(block[0][used]) > 0.1) | (block[0][used] == 0)).all()
            windows_per_category[s.category[start]] += 1
            n_windows += 1
    windows_per_category = windows_per_category[:5]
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
    draws = [sample_domain(recipe, rng, physics_dt_s=0.001, n_bodies=13, n_dofs=18) for _ in range(300)]
    d = recipe.domain_randomization
    for key, (lo, hi) in (("friction_scale", d.friction_range), ("mass_scale", d.mass_scale_range),
                          ("damping_scale", d.damping_scale_range), ("motor_strength", d.motor_strength_range),
                          ("contact_stiffness_scale", d.contact_stiffness_scale_range),
                          ("spring_scale", d.spring_scale_range)):
        values = np.concatenate([np.atleast_1d(x[key]) for x in draws])
        assert values.min() >= lo and values.max() <= hi and values.max() - values.min() > 0.8 * (hi - lo)
    assert draws[0]["mass_scale"].shape == (13,) and draws[0]["damping_scale"].shape == (18,)   # per body, per dof
    offsets = np.stack([x["com_offset_m"] for x in draws])
    assert offsets.shape == (300, 13, 3) and np.abs(offsets).max() <= 0.05 and np.abs(offsets).max() > 0.045
    tilt = np.stack([x["floor_tilt_rad"] for x in draws])
    assert np.abs(tilt).max() <= 0.05 and tilt.std(axis=0).min() > 0.02        # U(-0.05, 0.05): sd 0.029
    assert {x["delay_steps"] for x in draws} == {0}
    with pytest.raises(ValueError, match="per body"):
        sample_domain(recipe, rng)


def test_the_dead_zone_zeroes_small_commands_as_often_as_their_ranges_say():
    recipe = shipped_recipe("sc")
    rng = np.random.default_rng(6)
    zero = {0: [0, 0], 1: [0, 0], 2: [0, 0]}      # per component: (zeroed, drawn) in windows that use it
    for _ in range(300):
        s = sample_commands(recipe, rng)
        for start in s.starts:
            cat = CATEGORIES[s.category[start]]
            for axis, uses in ((0, ("sagittal", "omnidirectional")), (1, ("lateral", "omnidirectional")),
                               (2, ("rotating_in_place", "omnidirectional"))):
                if cat in uses:
                    zero[axis][0] += int(s.command[start, axis] == 0)
                    zero[axis][1] += 1
    # |c| <= 0.1 of U(-0.5, 2.0): 0.2 / 2.5 = 0.08; of U(-0.5, 0.5): 0.2
    for axis, p in ((0, 0.08), (1, 0.2), (2, 0.2)):
        assert _binomial_ok(zero[axis][0], zero[axis][1], p), (axis, zero[axis])


def test_category_weights_set_how_often_each_category_comes():
    recipe = shipped_recipe("clock")
    rng = np.random.default_rng(7)
    counts = dict.fromkeys(recipe.commands.categories, 0)
    n = 0
    for _ in range(300):
        s = sample_commands(recipe, rng)
        for start in s.starts:
            counts[CATEGORIES[s.category[start]]] += 1
            n += 1
    for cat, p in zip(recipe.commands.categories, recipe.commands.category_weights):
        assert _binomial_ok(counts[cat], n, p), counts


def test_samplers_replay_from_a_seed():
    recipe = shipped_recipe("sc_pp")
    a = sample_pushes(recipe, np.random.default_rng(9))
    b = sample_pushes(recipe, np.random.default_rng(9))
    assert (a.force == b.force).all()
