"""Domain randomization applied to the robot, and the episode plan a seed gives."""
from __future__ import annotations

import numpy as np
import pytest

from sawbench.envs.randomization import DomainRandomizer, plan_episode
from sawbench.reward import sample_commands, sample_domain, sample_pushes, shipped_recipe
from sawbench.sim.robot import SimRobot

NEUTRAL = {"friction_scale": 1.0, "mass_scale": 1.0, "damping_scale": 1.0, "com_offset_m": np.zeros(3),
           "delay_steps": 0}


def test_a_draw_is_applied_from_the_model_as_built_and_undone():
    robot = SimRobot.from_profile("default-biped")
    m = robot.model
    nominal = {name: getattr(m, name).copy() for name in ("geom_friction", "body_mass", "dof_damping", "body_ipos")}
    randomizer = DomainRandomizer(robot, decimation=20)
    draw = {"friction_scale": 1.2, "mass_scale": 1.1, "damping_scale": 0.5,
            "com_offset_m": np.array([0.01, -0.02, 0.005]), "delay_steps": 2}
    for _ in range(2):                                    # twice: nothing compounds
        randomizer.apply(draw)
        np.testing.assert_allclose(m.geom_friction[:, 0], 1.2 * nominal["geom_friction"][:, 0])
        np.testing.assert_allclose(m.body_mass[1:], 1.1 * nominal["body_mass"][1:])
        # biped.xml: joint damping 0.5 on every hinge, none on the free joint
        np.testing.assert_allclose(m.dof_damping, [0] * 6 + [0.25] * 12)
        np.testing.assert_allclose(m.body_ipos[robot.base_id], nominal["body_ipos"][robot.base_id] + [0.01, -0.02, 0.005])
        assert robot.drive.delay_steps == 40              # 2 control steps of 20 physics steps
    randomizer.apply(NEUTRAL)
    for name, value in nominal.items():
        np.testing.assert_array_equal(getattr(m, name), value)
    assert robot.drive.delay_steps == 0
    np.testing.assert_array_equal(robot.data.qpos, robot.standing_qpos())   # reset to the standing pose


def test_the_plan_draws_domain_commands_pushes_in_that_order():
    recipe = shipped_recipe("sc_pp")
    robot = SimRobot.from_profile("default-biped")
    plan = plan_episode(recipe, np.random.default_rng(4), robot)
    rng = np.random.default_rng(4)
    domain = sample_domain(recipe, rng, physics_dt_s=0.001, n_bodies=robot.model.nbody - 1, n_dofs=robot.model.nv)
    commands = sample_commands(recipe, rng)
    pushes = sample_pushes(recipe, rng)
    assert plan.domain.keys() == domain.keys()
    for key, value in domain.items():
        np.testing.assert_array_equal(plan.domain[key], value)
    np.testing.assert_array_equal(plan.command, commands.command)
    np.testing.assert_array_equal(plan.push_force, pushes.force)
    assert plan.command.shape == plan.push_force.shape == (800, 3)
    assert np.any(plan.push_force != 0)                       # sc_pp pushes every few seconds
    # then the first state: the heading, the joint noise (none in sc_pp), the encoder offsets
    heading = rng.uniform(-3.141593, 3.141593)
    encoder = rng.uniform(-0.05, 0.05, 12)
    assert plan.heading_rad == heading
    np.testing.assert_array_equal(plan.encoder_offset_rad, encoder)
    np.testing.assert_array_equal(plan.joint_noise_rad, 0.0)


@pytest.mark.parametrize("recipe", ["sc", "sc_pp"])
def test_pushes_reach_the_robot_during_their_steps(recipe):
    import gymnasium

    import sawbench.envs  # noqa: F401
    env = gymnasium.make("sawbench/SaW-v0", robot="default-biped", recipe=recipe).unwrapped
    for seed in range(40):
        env.reset(seed=seed)
        force = env._plan.push_force
        pushed = np.flatnonzero(np.any(force != 0, axis=1))
        if not len(pushed) or pushed[0] > 100:
            continue
        first = int(pushed[0])
        for k in range(first + 1):
            _, _, terminated, _, _ = env.step(np.zeros(12))
            if k < first:
                assert env.robot.external_force_n is None
            if terminated:
                break
        if k == first:
            np.testing.assert_array_equal(env.robot.external_force_n, force[first])
            lo, hi = (20, 200) if recipe == "sc_pp" else (200, 800)    # the recipes' force ranges (N)
            assert lo <= np.linalg.norm(force[first]) <= hi
            return
    pytest.fail("no seed of 40 gave an early push before the robot fell")
