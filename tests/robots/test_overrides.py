"""Robot variants by override: a profile that extends another and changes its masses.

A heavier default biped is the lines of ``HEAVY`` (docs/robots.md, "Variants of a robot"):
the shipped model and controllers, the upper body (pelvis, chest and head: one rigid body
of 27 kg in the model) 6 kg heavier. These tests check that
the variant is that model with that mass (and inertia) and nothing else, that the default
controller, which reads the robot from the model, keeps it up through a push and a walk,
and how paths and errors of extended profiles behave.
"""
from __future__ import annotations

import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sawbench.campaign import plan_campaign
from sawbench.errors import ValidationError
from sawbench.records import Store
from sawbench.sim import runner
from sawbench.sim.profile import resolve_profile
from sawbench.sim.robot import SimRobot

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sim"))
import toy_robots as toys  # noqa: E402

HEAVY = """\
# The default biped carrying 6 kg more in its upper body (a backpack).
schema_version: 1
name: default_biped_heavy
extends: default_biped
description: The default biped with a 33 kg upper body instead of 27 kg.
model:
  body_mass_kg: {pelvis: 33.0}
"""


@pytest.fixture
def heavy(tmp_path) -> Path:
    path = tmp_path / "heavy.yaml"
    path.write_text(HEAVY)
    return path


def test_the_variant_is_the_shipped_model_with_one_mass_changed(heavy):
    base, variant = resolve_profile("default_biped"), resolve_profile(heavy)
    assert variant.name == "default_biped_heavy" and variant.extends == "default_biped"
    assert variant.mjcf_path() == base.mjcf_path()            # the shipped MJCF, not a copy
    assert variant.controllers.keys() == base.controllers.keys()
    assert variant.sources == [heavy.resolve(), base.source]
    nominal, robot = SimRobot.from_profile(base), SimRobot.from_profile(variant)
    upper = robot.base_id
    assert robot.model.body_mass[upper] == 33.0 and nominal.model.body_mass[upper] == 27.0
    np.testing.assert_allclose(robot.model.body_inertia[upper], nominal.model.body_inertia[upper] * 33.0 / 27.0,
                               rtol=1e-12)
    others = np.arange(robot.model.nbody) != upper
    np.testing.assert_array_equal(robot.model.body_mass[others], nominal.model.body_mass[others])
    assert robot.mass_kg == pytest.approx(nominal.mass_kg + 6.0, abs=1e-9)
    # the derived constants follow: the whole robot hangs below the pelvis
    assert robot.model.body_subtreemass[robot.base_id] == pytest.approx(robot.mass_kg - robot.model.body_mass[0])


def test_the_heavier_biped_stands_a_push_and_walks(heavy, tmp_path):
    for name, text in {
        "push.yaml": "test: push\ndirections: ['+x']\nforces: [{force_n: 79}]\ndurations_ms: [200]\n"
                     "trials_per_condition: 1\nsettle_s: 0.5\nrecovery_window_s: 1.5\n",
        "velocity.yaml": "test: velocity\nvelocity_x_m_s: 0.5\nduration_s: 2.0\ntrials: 1\nsettle_s: 0.5\n"
                         "settle_after_s: 1.0\n",
    }.items():
        (tmp_path / name).write_text(text)
    camp = plan_campaign([tmp_path / "push.yaml", tmp_path / "velocity.yaml"], ["default"], tmp_path / "camp",
                         seed=1, robot=str(heavy))
    summary = runner.simulate_campaign(camp.path, robot=str(heavy), progress=False)
    assert (summary.done, summary.aborted, summary.fell) == (2, 0, 0), summary.errors
    with Store.open(camp.path) as st:
        records = st.current()
    walk = next(r for r in records.values() if r.test == "velocity")
    assert {r.robot for r in records.values()} == {"default_biped_heavy"}
    # the trial's seeded variation scales every link mass
    assert walk.sim["robot_mass_kg"] == pytest.approx((47.2 + 6.0) * walk.sim["variation"]["mass_scale"], abs=0.01)
    assert 0.6 < walk.distance_m < 1.4          # about 0.5 m/s for 2 s, with the ramps


def test_paths_of_an_extended_profile_stay_relative_to_its_folder(tmp_path):
    parent = toys.write_glider(tmp_path / "robots" / "glider")
    spec = parent.parent / "zero.yaml"
    spec.write_text("kind: python\nfactory: toy_robots:ZeroController\n")
    text = parent.read_text().replace("rope: {site: rope}", "rope: {site: rope}\ncontrollers: {zero: zero.yaml}")
    parent.write_text(text)
    child = tmp_path / "variants" / "light.yaml"
    child.parent.mkdir()
    child.write_text("schema_version: 1\nname: light_glider\nextends: ../robots/glider/glider.yaml\n"
                     "model: {body_mass_kg: {base: 5.0}}\n")
    profile = resolve_profile(child)
    assert profile.mjcf_path() == (parent.parent / "glider.xml").resolve()
    assert Path(profile.controllers["zero"]).resolve() == spec.resolve()
    assert SimRobot.from_profile(profile).mass_kg == pytest.approx(5.0 + 2 * 1.0)


def test_bad_overrides_are_refused(tmp_path):
    cases = {
        "unknown body": ("extends: default_biped\nmodel: {body_mass_kg: {chest: 23.0}}\n", "'chest' is not in"),
        "not positive": ("extends: default_biped\nmodel: {body_mass_kg: {pelvis: 0}}\n", "positive"),
        "unknown parent": ("extends: default_bipd\n", "default_biped"),
        "a loop": ("extends: loop.yaml\n", "extends itself"),
    }
    for label, (body, message) in cases.items():
        path = tmp_path / "loop.yaml"
        path.write_text("schema_version: 1\nname: variant\n" + body)
        with pytest.raises(ValidationError, match=message):
            SimRobot.from_profile(path)
