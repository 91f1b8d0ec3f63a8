"""The embedded default biped and its model-based controller.

Short simulations on a SimRobot through the procedures' episode loop, with the robot
profile's drive and fall criteria (``biped_runs.run``; the full protocol runs live in
``sawbench simulate``); each asserts a physical outcome measured from MuJoCo's state,
not from the controller's own bookkeeping.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sawbench.robots.default_biped import MODEL_PATH, make_controller
from sawbench.robots.default_biped.controller import dcm
from sawbench.robots.default_biped.controller.gait import bump, min_jerk
from sawbench.robots.default_biped.controller.wbc import WholeBodyController
from sawbench.sim.controller import Command

sys.path.insert(0, str(Path(__file__).resolve().parent))  # biped_runs
from biped_runs import Push, run  # noqa: E402


def _model():
    return mujoco.MjModel.from_xml_path(str(MODEL_PATH))


# ---------------------------------------------------------------- model and profile
def test_model_dimensions_match_the_issue():
    m = _model()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stand"))
    mujoco.mj_forward(m, d)
    assert 45.0 <= m.body_subtreemass[1] <= 50.0
    assert d.site("rope").xpos[2] == pytest.approx(1.22, abs=0.005)
    head = d.geom("head")
    assert head.xpos[2] + m.geom("head").size[0] == pytest.approx(1.62, abs=0.03)
    assert m.opt.timestep == 0.001 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # 6 joints per leg, torque motors on all of them
    assert m.nu == 12 and m.nv == 18
    # standing: both soles on the floor, nothing else touching it (after settling into contact)
    for _ in range(20):
        mujoco.mj_step(m, d)
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    feet = {m.geom("left_foot").id, m.geom("right_foot").id}
    touching = {c.geom2 if c.geom1 == floor else c.geom1 for c in d.contact[: d.ncon]}
    assert touching == feet


def test_profile_passes_the_checker():
    from sawbench.sim.checker import check_profile

    assert check_profile("default_biped") == []


# ---------------------------------------------------------------- building blocks
def test_periodic_dcm_offset_repeats_after_two_steps():
    omega, T = 3.3, 0.4
    d1, d2 = np.array([0.4, -0.2]), np.array([0.4, 0.2])
    beta = dcm.periodic_offset(d1, d2, omega, T)
    # DCM runs away from the foot for T, then the next foot is d2 further on
    beta_next = beta * math.exp(omega * T) - d2
    beta_again = beta_next * math.exp(omega * T) - d1
    np.testing.assert_allclose(beta_again, beta, atol=1e-12)
    # straight walking: the classic L / (e^{wT} - 1)
    assert dcm.periodic_offset(np.array([0.4, 0]), np.array([0.4, 0]), omega, T)[0] == pytest.approx(
        0.4 / (math.exp(omega * T) - 1))


def test_swing_profiles_start_and_end_at_rest():
    assert min_jerk(0.0) == (0.0, 0.0, 0.0) and min_jerk(1.0) == (1.0, 0.0, 0.0)
    val, d1, _ = min_jerk(0.5)
    assert val == pytest.approx(0.5) and d1 == pytest.approx(1.875)
    assert bump(0.5)[0] == pytest.approx(1.0) and bump(0.5)[1] == pytest.approx(0.0)
    h = 1e-6
    assert bump(0.3)[1] == pytest.approx((bump(0.3 + h)[0] - bump(0.3 - h)[0]) / (2 * h), rel=1e-5)


def test_whole_body_solution_carries_the_weight_at_rest():
    m = _model()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    wbc = WholeBodyController(m)
    wbc.update(d.qpos, d.qvel)
    tau = wbc.solve(("left", "right"), [])
    total = wbc.last_contact_force["left"] + wbc.last_contact_force["right"]
    assert total[2] == pytest.approx(m.body_subtreemass[1] * 9.81, rel=0.01)
    assert np.all(np.abs(tau) <= m.actuator_ctrlrange[:, 1])
    # symmetric pose: symmetric sagittal torques
    assert tau[3] == pytest.approx(tau[9], abs=1e-6)


# ---------------------------------------------------------------- behaviour
def test_stands_still():
    r = run(make_controller(), seconds=3.0)
    assert not r["fell"]
    com = r["com"]
    settled = np.searchsorted(r["time_s"], 0.5)
    assert r["time_s"][-1] == pytest.approx(3.0)  # the whole run, at the controller rate
    assert len(r["time_s"]) == 1501
    drift = np.linalg.norm(com[-1, :2] - com[settled, :2])  # from 0.5 s on
    assert drift < 0.005
    assert abs(com[-1, 2] - 0.92) < 0.02


def test_walks_forward_at_the_commanded_speed():
    r = run(make_controller(), [(0.5, Command(vx_m_s=1.0))], seconds=5.0)
    assert not r["fell"]
    t, com = r["time_s"], r["com"]
    window = (t >= 4.0) & (t <= 5.0)
    v = (com[window][-1, 0] - com[window][0, 0]) / (t[window][-1] - t[window][0])
    assert 0.75 <= v <= 1.25
    assert abs(com[-1, 1]) < 0.3


def test_turns_in_place_by_the_commanded_angle():
    omega, dt = 0.5, 2.0
    r = run(make_controller(), [(0.5, Command(yaw_rate_rad_s=omega)), (0.5 + dt, Command())],
            seconds=4.5)
    assert not r["fell"]
    turned = r["yaw"][-1] - r["yaw"][0]
    assert math.degrees(turned) == pytest.approx(math.degrees(omega * dt), abs=5.0)
    assert np.linalg.norm(r["base_xy"][-1] - r["base_xy"][0]) < 0.25


def test_survives_the_smallest_paper_push_by_stepping():
    ctl = make_controller()
    r = run(ctl, push=Push((79.0, 0.0), onset_s=1.0, duration_s=0.2), seconds=3.5)
    assert not r["fell"]
    assert len(ctl.step_log) >= 1  # the DCM left the feet: it had to step
    assert r["com"][-1, 0] > r["com"][0, 0] + 0.05  # and it moved with the push


def test_falls_under_a_push_far_beyond_the_grid():
    r = run(make_controller(), push=Push((400.0, 0.0), onset_s=1.0, duration_s=0.5), seconds=3.0)
    assert r["fell"]


def test_controller_centre_of_mass_is_right_on_a_mass_scaled_model():
    # The runner scales link masses in place; MuJoCo's compile-time subtree masses then
    # no longer match, so the controller must recompute them on its own copy.
    m = _model()
    m.body_mass[1:] *= 0.97
    m.body_inertia[1:] *= 0.97
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.qpos[0] = 5.0  # far from the origin, where a wrong total mass shows most
    mujoco.mj_forward(m, d)
    expected = (m.body_mass[1:, None] * d.xipos[1:]).sum(axis=0) / m.body_mass[1:].sum()
    ctl = make_controller()
    ctl.reset(m, 0)
    st = ctl.wbc.update(d.qpos, d.qvel)
    np.testing.assert_allclose(st.com, expected, atol=1e-9)
    assert m.body_subtreemass[1] == pytest.approx(47.2)  # the given model is left untouched


# ---------------------------------------------------------------- the demo, end to end
@pytest.mark.slow
def test_reduced_demo_campaign_plans_simulates_and_reports(tmp_path, monkeypatch):
    import json

    import yaml
    from typer.testing import CliRunner

    import sawbench.demo as demo
    from sawbench.cli.main import app

    reduced = []
    for path in demo.demo_protocols():
        data = yaml.safe_load(path.read_text())
        if data["test"] == "rotation":
            data.update(durations_s=[1], trials=1, settle_after_s=1.0)
        elif data["test"] == "velocity":
            data.update(duration_s=3, trials=1, settle_after_s=2.0)
        elif data["test"] == "push":
            # far beyond what either variant withstands: the first trial falls and the stop
            # rule (first_failure) skips the second, once per controller
            data.update(directions=["+x"], forces=[{"force_n": 180}], durations_ms=[400], trials_per_condition=2)
        else:
            continue
        out = tmp_path / "protocols" / path.name
        out.parent.mkdir(exist_ok=True)
        out.write_text(yaml.safe_dump(data))
        reduced.append(out)
    monkeypatch.setattr(demo, "demo_protocols", lambda: reduced)

    result = demo.run_demo(tmp_path / "demo", workers=1, progress=False, tests=("push", "rotation", "velocity"))
    # two controllers x (rotation 1 + velocity 1 + the first push trial)
    assert result.controllers == {"base": "default", "quick": "default-quick-ankle"}
    assert result.trials_run == 6
    assert result.trials_not_run == 2
    assert result.report_html.is_file()
    summary = json.loads((result.report_dir / "summary.json").read_text())
    (campaign,) = summary["campaigns"]
    assert campaign["controllers"] == ["base", "quick"]
    assert campaign["counts"]["done"] == 6 and campaign["counts"]["not_run"] == 2
    rotation = {r["controller"]: r for r in summary["rotation"]}
    assert set(rotation) == {"base", "quick"}
    for row in rotation.values():
        assert row["commanded_rotation_deg"] == pytest.approx(math.degrees(0.5 * 1.0))
        assert row["angle_error_deg_mean_abs"] < 10.0
    velocity = {r["controller"]: r for r in summary["velocity"]}
    # the ramps are symmetric, so a 3 s walk at 1 m/s covers about 3 m
    for row in velocity.values():
        assert row["distance_m_mean"] == pytest.approx(3.0, rel=0.25)
    # the controllers are compared with each other
    pairs = {(r["controller_a"], r["controller_b"]) for r in summary["comparisons"] if r["kind"] == "controllers"}
    assert pairs == {("base", "quick")}

    # the command resumes the campaign (nothing left to simulate) and says what the stop rule skipped
    monkeypatch.setenv("COLUMNS", "160")
    cli = CliRunner().invoke(app, ["demo", "--out", str(tmp_path / "demo"), "--workers", "1"])
    assert cli.exit_code == 0, cli.output
    assert "(0 trials simulated; controllers base = default, quick = default-quick-ankle)" in cli.output
    assert "2 trials not run by the stop rule" in cli.output
    assert str(result.report_html) in cli.output
