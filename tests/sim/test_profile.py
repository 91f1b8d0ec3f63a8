"""Robot profile schema: validation messages, path resolution, name lookup."""
from __future__ import annotations

from pathlib import Path

import pytest

from sawbench.errors import LookupFailed, ValidationError
from sawbench.sim.profile import load_profile, resolve_path, resolve_profile, shipped_profiles

MINIMAL = """\
schema_version: 1
name: tiny
model: {mjcf: tiny.xml}
base_body: base
feet:
  - {name: left, bodies: [lfoot]}
  - {name: right, bodies: [rfoot]}
rope: {site: rope}
actuation:
  mode: torque
standing_pose:
  base_position_m: [0, 0, 0.5]
fall:
  base_height_min_m: 0.2
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "profile.yaml"
    path.write_text(text)
    return path


def test_minimal_profile_loads_with_defaults(tmp_path):
    p = load_profile(write(tmp_path, MINIMAL))
    assert p.name == "tiny"
    assert p.actuation.mode == "torque" and p.actuation.delay_steps == 0
    assert p.fall.non_foot_contact is True and p.fall.tilt_max_deg is None
    assert p.source == (tmp_path / "profile.yaml").resolve()
    assert [f.name for f in p.feet] == ["left", "right"]


def test_unknown_field_names_file_line_and_field(tmp_path):
    text = MINIMAL.replace("  base_height_min_m: 0.2", "  base_height_min_m: 0.2\n  tilt_max_degrees: 40")
    with pytest.raises(ValidationError) as err:
        load_profile(write(tmp_path, text))
    problem = err.value.problems[0]
    assert "profile.yaml:15" in problem and "fall.tilt_max_degrees" in problem and "unknown field" in problem


@pytest.mark.parametrize("rope, expected", [
    ("{site: rope, body: base}", "not both"),
    ("{body: base}", "both body and height_m"),
    ("{}", "give site"),
])
def test_rope_needs_site_or_body_and_height(tmp_path, rope, expected):
    with pytest.raises(ValidationError) as err:
        load_profile(write(tmp_path, MINIMAL.replace("{site: rope}", rope)))
    assert expected in str(err.value)


def test_pd_needs_gains_and_torque_takes_none(tmp_path):
    with pytest.raises(ValidationError, match="mode pd needs kp and kd"):
        load_profile(write(tmp_path, MINIMAL.replace("mode: torque", "mode: pd\n  kp: 10")))
    with pytest.raises(ValidationError, match="mode torque takes no kp"):
        load_profile(write(tmp_path, MINIMAL.replace("mode: torque", "mode: torque\n  kp: 10\n  kd: 1")))


def test_default_controller_must_be_listed(tmp_path):
    with pytest.raises(ValidationError, match="default_controller 'walk' is not in controllers"):
        load_profile(write(tmp_path, MINIMAL + "default_controller: walk\n"))


def test_newer_schema_is_refused(tmp_path):
    with pytest.raises(ValidationError, match="newer than this sawbench"):
        load_profile(write(tmp_path, MINIMAL.replace("schema_version: 1", "schema_version: 7")))


def test_paths_relative_to_profile_env_vars_and_candidates(tmp_path, monkeypatch):
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "m.xml").write_text("<mujoco/>")
    # relative to the base folder, not the working directory
    monkeypatch.chdir("/")
    assert resolve_path("b/m.xml", tmp_path, "x") == tmp_path / "b" / "m.xml"
    monkeypatch.setenv("SAWBENCH_TEST_DIR", str(tmp_path))
    # first candidate missing, second exists
    got = resolve_path(["${SAWBENCH_TEST_DIR}/a/m.xml", "${SAWBENCH_TEST_DIR}/b/m.xml"], Path("/"), "x")
    assert got == tmp_path / "b" / "m.xml"
    monkeypatch.delenv("SAWBENCH_TEST_DIR")
    with pytest.raises(ValidationError) as err:
        resolve_path(["${SAWBENCH_TEST_DIR}/b/m.xml"], tmp_path, "robot model")
    assert "set SAWBENCH_TEST_DIR" in str(err.value) and "unset: SAWBENCH_TEST_DIR" in str(err.value)


def test_shipped_profiles_validate():
    shipped = shipped_profiles()
    assert {"digit", "booster_t1"} <= set(shipped)
    for name, path in shipped.items():
        profile = load_profile(path)
        assert profile.name.replace("-", "_") == name or profile.name == name
        for controller in profile.controllers.values():
            if isinstance(controller, str) and controller.endswith(".yaml"):
                assert (path.parent / controller).is_file(), controller


def test_digit_profile_matches_interface_facts():
    # 20 motors with the gains of the interface table; 61-long reset pose; 1.22 m rope.
    p = resolve_profile("digit")
    assert len(p.actuation.kp) == len(p.actuation.kd) == 20
    assert p.actuation.kp[:6] == [80, 80, 110, 140, 40, 40] and p.actuation.kd[:6] == [8, 8, 10, 12, 6, 6]
    assert p.actuation.delay_steps == 6 and p.actuation.kd_as_joint_damping and p.actuation.speed_torque_limit
    assert len(p.standing_pose.qpos) == 61 and p.standing_pose.qpos[2] == 1.0
    assert p.rope.height_m == 1.22
    # the clock policy steps in place at ~0.74 m torso height: that must not be a fall
    assert p.fall.base_height_min_m < 0.7


def test_unknown_robot_lists_available():
    with pytest.raises(LookupFailed) as err:
        resolve_profile("no-such-robot")
    assert "digit" in str(err.value) and "booster_t1" in str(err.value)
