"""The virtual procedures: measurement math on hand-made data, then whole trials on toy
robots whose outcomes follow from first principles (see toy_robots.py)."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from sawbench.protocols import parse_protocol
from sawbench.sim import procedures as P
from sawbench.sim.robot import SimRobot
from sawbench.trials.trial import Trial

sys.path.insert(0, str(Path(__file__).resolve().parent))  # toy_robots, also for worker processes
import toy_robots as toys  # noqa: E402

# -- measurement math ------------------------------------------------------------------

@pytest.mark.parametrize("direction, expected", [
    ("+x", (math.cos(0.7), math.sin(0.7))), ("-x", (-math.cos(0.7), -math.sin(0.7))),
    ("+y", (-math.sin(0.7), math.cos(0.7))), ("-y", (math.sin(0.7), -math.cos(0.7))),
])
def test_heading_unit_is_in_the_heading_frame(direction, expected):
    assert P.heading_unit(0.7, direction) == pytest.approx(expected, abs=1e-12)


def test_heading_unit_refuses_unknown_direction():
    with pytest.raises(P.SimulationError, match="expected one of"):
        P.heading_unit(0.0, "x")


def test_walk_displacement_projects_on_the_commanded_direction():
    # Facing +y (yaw 90 deg), commanded forward: the tape runs along world +y; ending
    # 0.2 m towards world +x is 0.2 m to the robot's right (negative lateral).
    d, lat = P.walk_displacement(np.array([1.0, 1.0]), np.array([1.2, 4.0]), math.pi / 2, 1.0, 0.0)
    assert d == pytest.approx(3.0) and lat == pytest.approx(-0.2)
    # Commanded sideways to the left while facing +x: along world +y.
    d, lat = P.walk_displacement(np.zeros(2), np.array([0.5, 2.0]), 0.0, 0.0, 0.3)
    assert d == pytest.approx(2.0) and lat == pytest.approx(-0.5)
    # Backwards against the command: a negative distance.
    d, _ = P.walk_displacement(np.zeros(2), np.array([-1.0, 0.0]), 0.0, 1.0, 0.0)
    assert d == pytest.approx(-1.0)


def test_unwrapped_rotation_counts_whole_turns():
    t = np.linspace(0.0, 1.0, 200)
    true = 3 * math.pi * t                         # 540 deg, wraps twice
    wrapped = np.arctan2(np.sin(true), np.cos(true))
    assert P.unwrapped_rotation_deg(wrapped) == pytest.approx(540.0)
    assert P.unwrapped_rotation_deg(-wrapped) == pytest.approx(-540.0)


def test_drift_is_distance_of_furthest_point_outside_the_circle():
    centre = np.array([1.0, 2.0])
    inside = np.array([[1.1, 2.0, 0.0], [1.0, 2.2, 0.05]])
    assert P.drift_outside_circle(inside, centre, 0.3048) == 0.0
    pts = np.array([[1.0, 2.5, 0.0], [1.0 - 0.6, 2.0 - 0.8, 0.0]])  # 0.5 m and 1.0 m from the centre
    assert P.drift_outside_circle(pts, centre, 0.3048) == pytest.approx(1.0 - 0.3048)


def test_step_counter_counts_lift_and_touchdown():
    def feet(left_z, right_z):
        return {"left": np.array([[0, 0, left_z], [0.1, 0, left_z + 0.01]]),
                "right": np.array([[0, 0, right_z]])}
    counter = P.StepCounter(feet(0.0, 0.0))
    for lz, rz in [(0.01, 0.0), (0.0, 0.0),        # a shuffle below the lift height: no step
                   (0.05, 0.0), (0.03, 0.0), (0.002, 0.0),   # left step
                   (0.0, 0.04), (0.0, 0.0)]:        # right step
        counter.update(feet(lz, rz))
    assert counter.steps == 2


# -- whole trials on the toy robots ------------------------------------------------------

#: No variation; ``SIM`` also stands 0.5 s before the command (push strings set their own ``settle_s``).
VARIATION = "sim: {init_qpos_noise: 0.0, push_onset_jitter_s: 0.0}"
SIM = "settle_s: 0.5\n" + VARIATION


@pytest.fixture(scope="module")
def glider(tmp_path_factory):
    return SimRobot.from_profile(toys.write_glider(tmp_path_factory.mktemp("glider"), yaw_rad=0.7))


@pytest.fixture(scope="module")
def post(tmp_path_factory):
    return SimRobot.from_profile(toys.write_post(tmp_path_factory.mktemp("post")))


def test_velocity_trial_distance_and_energy(glider):
    protocol = parse_protocol(f"test: energy\nvelocity_x_m_s: 0.5\nvelocity_y_m_s: 0.2\nduration_s: 4\n"
                              f"settle_after_s: 2\n{SIM}")
    row = Trial.standalone("energy", velocity_x_m_s=0.5, velocity_y_m_s=0.2, duration_s=4)
    out = P.run_energy_trial(glider, toys.GliderController(), protocol, row, seed=3)
    speed = math.hypot(0.5, 0.2)
    # First-order tracking: the start-up lag is recovered after the stop, d_r = v·Δt.
    assert out["distance_m"] == pytest.approx(speed * 4, abs=2e-3)
    assert abs(out["lateral_offset_m"]) < 2e-3
    # Positive work in the walking window = kinetic energy gained (no losses).
    assert out["positive_work_j"] == pytest.approx(0.5 * toys.GLIDER_MASS_KG * speed ** 2, rel=0.02)
    assert out["window_s"] == pytest.approx([0.5, 4.5])
    assert out["work_definition"] == "positive_per_joint"
    # The world displacement is the commanded direction rotated by the start heading.
    end = np.array(out["details"]["end_xy_m"]) - np.array(out["details"]["start_xy_m"])
    c, s = math.cos(0.7), math.sin(0.7)
    assert end == pytest.approx([4 * (c * 0.5 - s * 0.2), 4 * (s * 0.5 + c * 0.2)], abs=3e-3)


def test_velocity_trial_without_energy_has_no_work(glider):
    protocol = parse_protocol(f"test: velocity\nvelocity_x_m_s: -0.4\nduration_s: 2\nsettle_after_s: 1\n{SIM}")
    out = P.run_velocity_trial(glider, toys.GliderController(), protocol,
                               Trial.standalone("velocity", {"velocity_x_m_s": -0.4, "velocity_y_m_s": 0.0, "duration_s": 2,
                                "measures_energy": "false"}), seed=1)
    assert out["distance_m"] == pytest.approx(0.8, abs=3e-3)   # signed along the (backward) command
    assert "positive_work_j" not in out


def test_rotation_trial_error_and_drift(glider):
    protocol = parse_protocol(f"test: rotation\nomega_rad_s: 0.5\ndurations_s: [2]\nsettle_after_s: 2\n{SIM}")
    out = P.run_rotation_trial(glider, toys.GliderController(), protocol,
                               Trial.standalone("rotation", {"omega_rad_s": 0.5, "duration_s": 2}), seed=1)
    assert out["actual_rotation_deg"] == pytest.approx(math.degrees(1.0), abs=0.1)
    assert out["angle_error_deg"] == pytest.approx(out["actual_rotation_deg"] - math.degrees(1.0))
    # The feet reach beyond the 0.3048 m circle by the same amount whatever the heading.
    assert out["drift_m"] == pytest.approx(toys.GLIDER_FOOT_REACH_M - 0.3048, abs=1e-4)


def test_push_trial_pulls_along_heading_frame_at_onset(glider):
    protocol = parse_protocol("test: push\ndirections: ['+y']\nforces: [{force_n: 60}]\ndurations_ms: [200]\n"
                              "settle_s: 0.5\nrecovery_window_s: 1.0\n" + VARIATION)
    row = Trial.standalone("push", direction="+y", force_n=60, duration_ms=200)
    start = None

    def remember(robot):
        nonlocal start
        if start is None:
            start = robot.base_position()[:2].copy()

    out = P.run_push_trial(glider, toys.GliderController(), protocol, row, seed=1,
                           variation={"push_onset_jitter_s": 0.1}, observer=remember)
    assert out["fell"] is False
    assert out["measured_duration_ms"] == pytest.approx(200.0)
    assert out["details"]["push_onset_s"] == pytest.approx(0.6)
    left = np.array([-math.sin(0.7), math.cos(0.7)])
    assert np.array(out["details"]["force_world_n"][:2]) == pytest.approx(60 * left, abs=1e-9)
    moved = glider.base_position()[:2] - start
    assert moved / np.linalg.norm(moved) == pytest.approx(left, abs=1e-3)


def test_push_trial_fall_by_profile_criteria(post):
    protocol = parse_protocol("test: push\ndirections: ['-x']\nforces: [{force_n: 5}, {force_n: 200}]\n"
                              "durations_ms: [300]\nsettle_s: 0.5\nrecovery_window_s: 3\n" + VARIATION)
    weak = P.run_push_trial(post, toys.ZeroController(), protocol,
                            Trial.standalone("push", {"direction": "-x", "force_n": 5, "duration_ms": 300}), seed=1)
    # 5 N at 1 m is below the static tipping force m·g·a/h = 10·9.81·0.1/1.0 = 9.8 N.
    assert weak["fell"] is False and weak["details"]["fall_reason"] is None
    strong = P.run_push_trial(post, toys.ZeroController(), protocol,
                              Trial.standalone("push", {"direction": "-x", "force_n": 200, "duration_ms": 300}), seed=1)
    assert strong["fell"] is True
    assert "tilt" in strong["details"]["fall_reason"]
    # It tipped backwards (-x of a robot facing +x).
    assert post.base_position()[0] < -0.1


def test_numerical_blowup_is_a_trial_error_not_a_fall(glider):
    protocol = parse_protocol("test: push\ndirections: ['+x']\nforces: [{force_n: 50}]\ndurations_ms: [200]\n"
                              "settle_s: 1\n" + VARIATION)
    with pytest.raises(P.TrialError) as info:
        P.run_push_trial(glider, toys.ExplodingController(), protocol,
                         Trial.standalone("push", {"direction": "+x", "force_n": 50, "duration_ms": 200}), seed=1)
    assert info.value.kind == "numerical"


def test_fall_outside_a_push_is_a_trial_error(post):
    protocol = parse_protocol(f"test: rotation\ndurations_s: [1]\n{SIM}")
    post.set_external_force(None)

    class Shove(toys.ZeroController):
        def act(self, obs, command):
            post.set_external_force(np.array([300.0, 0, 0]))   # a hand knocks it over while it stands
            return np.zeros(1)

    with pytest.raises(P.TrialError) as info:
        P.run_rotation_trial(post, Shove(), protocol, Trial.standalone("rotation", {"omega_rad_s": 0.5, "duration_s": 1}), seed=1)
    post.set_external_force(None)
    assert info.value.kind == "fell" and "before the rotation" in str(info.value)


@pytest.mark.shared
@pytest.mark.slow
def test_digit_single_contact_turns_as_commanded(shared, monkeypatch):
    """Digit with the roadrunner single-contact policy (../shared): a 2 s turn at 0.5 rad/s."""
    monkeypatch.setenv("SAWBENCH_DIGIT_DIR", str(shared / "third_party" / "roadrunner-digit"))
    from sawbench.sim.registry import resolve_controller
    robot = SimRobot.from_profile("digit")
    controller = resolve_controller("single-contact", robot)
    protocol = parse_protocol("test: rotation\ndurations_s: [2]\nsettle_s: 1\nsettle_after_s: 1\n"
                              "sim: {init_qpos_noise: 0}")
    out = P.run_rotation_trial(robot, controller, protocol, Trial.standalone("rotation", {"omega_rad_s": 0.5, "duration_s": 2}), seed=0)
    # The policy tracks a rotating heading: within a few degrees of the commanded 57.3 deg.
    assert abs(out["angle_error_deg"]) < 5.0
    assert 0.0 <= out["drift_m"] < 0.15
