"""RewardSpec: the shipped paper spec, the weighted total, variants, errors and vectorization."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sawbench.errors import ValidationError
from sawbench.reward import (RewardState, RewardTargets, compute_reward, load_reward_spec, paper_reward_spec,
                             targets_from_profile)
from sawbench.reward import history as H

from .states import TARGETS, neutral, quat_zyx

#: Table I's weights, typed from the paper.
TABLE_I = {"x_velocity": 0.15, "y_velocity": 0.15, "yaw_orientation": 0.1, "roll_pitch_orientation": 0.2,
           "feet_contact": 0.1, "base_height": 0.05, "feet_airtime": 1.0, "feet_orientation": 0.05,
           "feet_position": 0.05, "arm": 0.03, "base_acceleration": 0.1, "action_difference": 0.02, "torque": 0.02}


def test_the_shipped_spec_has_every_table_i_term_and_weight():
    spec = paper_reward_spec()
    assert {n: t.weight for n, t in spec.used_terms().items()} == TABLE_I
    t = spec.terms
    assert (t.x_velocity.scale, t.yaw_orientation.scale, t.roll_pitch_orientation.scale, t.feet_contact.grace_s,
            t.base_height.scale, t.feet_airtime.offset_s, t.feet_position.scale, t.arm.scale,
            t.base_acceleration.scale, t.action_difference.scale, t.torque.scale) == (
        5.0, 300.0, 30.0, 0.2, 20.0, 0.4, 3.0, 3.0, 0.01, 0.02, 0.02)


def test_the_total_is_the_weighted_sum_by_hand():
    s = neutral(command=[1.0, 0.0, 0.0], base_vel_xy=[0.8, 0.1], base_height=0.85,
                feet_touchdown=[True, False], feet_air_time=[0.5, 0.0], base_acc=[1.0, -2.0, 3.0],
                motor_torque=[50.0, -25.0])
    r = compute_reward(paper_reward_spec(), s, TARGETS)
    hand = (0.15 * math.exp(-0.2)            # x: (0.8 − 1)² · 5
            + 0.15 * math.exp(-0.05)         # y: 0.1² · 5
            + 0.1 * 1 + 0.2 * 1              # upright, on heading
            + 0.1 * 1                        # single contact now
            + 0.05 * math.exp(-1.0)          # height 0.05 low · 20
            + 1.0 * (0.5 - 0.4)              # left touchdown after 0.5 s
            + 0.05 * 1 + 0.05 * 1 + 0.03 * 1  # feet straight, walking, arms on target
            + 0.1 * math.exp(-0.06)          # Σ|b| = 6
            + 0.02 * 1                       # same action
            + 0.02 * math.exp(-0.01))        # mean torque fraction 0.5
    assert float(r.total) == pytest.approx(hand)
    assert float(r.weighted["feet_airtime"]) == pytest.approx(0.1)
    assert float(r.terms["base_height"]) == pytest.approx(math.exp(-1.0))


def _random_state(rng, lead):
    command = rng.uniform([-0.5, -0.5, -0.5], [2.0, 0.5, 0.5], lead + (3,))
    command[rng.random(lead) < 0.3] = 0.0                               # some standing
    command[..., 2][rng.random(lead) < 0.3] = 0.0                       # some not turning
    quat = np.stack([quat_zyx(*rng.uniform(-0.4, 0.4, 3)) for _ in range(int(np.prod(lead)))]).reshape(lead + (4,))
    return RewardState(
        command=command, base_vel_xy=rng.normal(0, 0.5, lead + (2,)), base_quat=quat,
        heading_target=rng.uniform(-0.3, 0.3, lead), base_height=rng.uniform(0.8, 1.0, lead),
        base_acc=rng.normal(0, 3, lead + (3,)), time_since_single_contact=rng.choice([0.0, 0.1, 0.3, np.inf], lead),
        feet_touchdown=rng.random(lead + (2,)) < 0.2, feet_air_time=rng.uniform(0, 0.8, lead + (2,)),
        feet_rpy=rng.normal(0, 0.1, lead + (2, 3)), feet_pos=rng.normal(0, 0.2, lead + (2, 3)),
        arm_qpos=rng.normal(0, 0.2, lead + (2,)), action=rng.normal(0, 0.3, lead + (3,)),
        prev_action=rng.normal(0, 0.3, lead + (3,)), motor_torque=rng.normal(0, 40, lead + (2,)))


def test_the_batched_reward_equals_a_loop_over_steps_and_robots():
    rng = np.random.default_rng(11)
    state = _random_state(rng, (7, 3))                          # 7 steps × 3 robots
    spec = paper_reward_spec()
    batched = compute_reward(spec, state, TARGETS)
    assert batched.total.shape == (7, 3)
    for t in range(7):
        for n in range(3):
            one = compute_reward(spec, state.at((t, n)), TARGETS)
            assert one.total.shape == ()
            assert float(batched.total[t, n]) == pytest.approx(float(one.total), rel=1e-12)
            for name in one.terms:
                assert float(batched.terms[name][t, n]) == pytest.approx(float(one.terms[name]), rel=1e-12)
    # and the standing steps really took the standing branches
    standing = np.all(state.command == 0, axis=-1)
    assert standing.any() and (batched.terms["feet_airtime"][standing] == 1.0).all()


def test_a_trace_becomes_a_state_through_the_history_helpers():
    # one robot standing still for 0.1 s then stepping: the helpers give the state's fields
    dt, T = 0.02, 6
    contact = np.array([[1, 1], [1, 1], [1, 0], [1, 0], [1, 1], [1, 1]], dtype=bool)
    touchdown, air = H.touchdown_series(contact, dt)
    action = np.linspace(0, 0.5, T)[:, None] * np.ones(3)
    state = RewardState(
        command=np.tile([0.5, 0, 0], (T, 1)), base_vel_xy=np.tile([0.5, 0.0], (T, 1)),
        base_quat=np.tile([1.0, 0, 0, 0], (T, 1)), heading_target=np.zeros(T), base_height=np.full(T, 0.9),
        base_acc=np.zeros((T, 3)), time_since_single_contact=H.time_since_single_contact_series(contact, dt),
        feet_touchdown=touchdown, feet_air_time=air, feet_rpy=np.zeros((T, 2, 3)),
        feet_pos=np.tile(TARGETS.feet_pos_m, (T, 1, 1)), arm_qpos=np.tile(TARGETS.arm_qpos_rad, (T, 1)),
        action=action, prev_action=H.previous_series(action), motor_torque=np.zeros((T, 2)))
    r = compute_reward(paper_reward_spec(), state, TARGETS)
    assert r.terms["feet_contact"].tolist() == [0, 0, 1, 1, 1, 1]       # single contact from sample 2
    # right lands at sample 4 after 2 samples (0.04 s) in the air: 0.04 − 0.4 = −0.36
    assert r.terms["feet_airtime"] == pytest.approx([0, 0, 0, 0, -0.36, 0])
    # action steps of 0.1 on 3 joints: Σ|Δa| = 0.3 from sample 1
    assert r.terms["action_difference"] == pytest.approx([1.0] + [math.exp(-0.02 * 0.3)] * 5)


def test_a_variant_spec_leaves_terms_out_and_changes_parameters(tmp_path):
    f = tmp_path / "variant.yaml"
    f.write_text("kind: reward\nname: no_style\nterms:\n  x_velocity: {weight: 1.0, scale: 2.0}\n"
                 "  base_height: {weight: 0.5}\n", encoding="utf-8")
    spec = load_reward_spec(f)
    r = compute_reward(spec, neutral(base_vel_xy=[0.5, 0.0], base_height=0.8), TARGETS)
    assert set(r.terms) == {"x_velocity", "base_height"}
    # 1.0 · e^(−2·0.5²) + 0.5 · e^(−20·0.1) (default scale 20)
    assert float(r.total) == pytest.approx(math.exp(-0.5) + 0.5 * math.exp(-2.0))


def test_bad_specs_name_file_line_and_field(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("kind: reward\nname: bad\nterms:\n  x_velocity: {weight: 0.1}\n  feet_contcat: {weight: 0.1}\n"
                 "  arm: {weight: 0.1, scale: -3}\n  torque: {weight: 0.1}\n", encoding="utf-8")
    with pytest.raises(ValidationError) as err:
        load_reward_spec(f)
    text = str(err.value)
    assert f"{f}:5: terms.feet_contcat: unknown field" in text
    assert f"{f}:6: terms.arm.scale:" in text and "greater than 0" in text
    assert f"{f}:7: terms.torque.scale: required field is missing" in text


def test_targets_from_a_profile_mapping():
    profile = {"name": "biped", "reward_targets": {"base_height_m": 0.9, "torque_max_nm": [80, 80],
                                                   "feet_pos_m": [[0, 0.1, -0.9], [0, -0.1, -0.9]]}}
    t = targets_from_profile(profile)
    assert isinstance(t, RewardTargets) and t.base_height_m == 0.9 and t.arm_qpos_rad.shape == (0,)
    with pytest.raises(ValidationError) as err:
        targets_from_profile({"reward_targets": {"base_height": 0.9}}, "my.yaml")
    assert "my.yaml: reward_targets.base_height: unknown field" in str(err.value)
    assert "my.yaml: reward_targets.torque_max_nm: required field is missing" in str(err.value)
    with pytest.raises(ValidationError, match="feet_pos_m: expected shape"):
        targets_from_profile({"base_height_m": 1, "torque_max_nm": 5, "feet_pos_m": [0, 0, 0]})


def test_a_state_with_mismatched_axes_is_refused():
    with pytest.raises(ValueError, match="base_height: leading axes"):
        neutral(base_height=[0.9, 0.9])
    with pytest.raises(ValueError, match=r"feet_rpy: expected trailing shape \(\.\.\., 2, 3\)"):
        neutral(feet_rpy=np.zeros((3, 3)))


def test_a_recipes_reward_field_resolves_to_a_spec(tmp_path):
    from sawbench.errors import LookupFailed
    from sawbench.reward import resolve_reward_spec, shipped_recipe

    assert resolve_reward_spec(shipped_recipe("sc").reward) == paper_reward_spec()
    (tmp_path / "mine.yaml").write_text("kind: reward\nname: mine\nterms:\n  torque: {weight: 1, scale: 0.5}\n",
                                        encoding="utf-8")
    recipe_file = tmp_path / "recipe.yaml"
    assert resolve_reward_spec("mine.yaml", relative_to=recipe_file).name == "mine"     # next to the recipe
    with pytest.raises(LookupFailed, match="single_contact"):
        resolve_reward_spec("single-contact")
