"""Per-trial traces of simulated trials: written for every trial, the record's energy, --no-traces."""
from __future__ import annotations

import hashlib
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from sawbench.campaign import plan_campaign
from sawbench.logs import compute_energy, read_log
from sawbench.records import Store
from sawbench.sim import runner
from sawbench.sim.energy import trace_step_energy
from sawbench.sim.trace import read_trace, trace_path, write_trace_bytes

sys.path.insert(0, str(Path(__file__).resolve().parent))  # toy_robots, also for worker processes
import toy_robots as toys  # noqa: E402

from sim_campaigns import SIM, simulate_biped  # noqa: E402
PROTOCOLS = {
    "velocity.yaml": "test: velocity\nvelocity_x_m_s: 1.0\nduration_s: 2\ntrials: 1\nsettle_s: 0.5\n"
                     "settle_after_s: 1.0\n" + SIM,
    "energy.yaml": "test: energy\nvelocity_x_m_s: 1.0\nduration_s: 2\ntrials: 1\nsettle_s: 0.5\n"
                   "settle_after_s: 1.0\nshare_velocity_walk: true\n" + SIM,
    # 79 N for 200 ms stands, 400 N for 200 ms falls (checked below against the records)
    "push.yaml": "test: push\ndirections: ['+x']\nforces: [{force_n: 79}, {force_n: 400}]\ndurations_ms: [200]\n"
                 "trials_per_condition: 1\nstop_rule: none\nsettle_s: 0.6\nrecovery_window_s: 1.0\n" + SIM,
    "rotation.yaml": "test: rotation\nomega_rad_s: 0.5\ndurations_s: [1]\ntrials: 1\nsettle_s: 0.5\n"
                     "settle_after_s: 0.5\n" + SIM,
}


@pytest.fixture(scope="module")
def biped(tmp_path_factory):
    """A small default-biped campaign (velocity+energy walk, two pushes, a rotation), simulated."""
    path, summary = simulate_biped(tmp_path_factory.mktemp("traces"), PROTOCOLS, seed=5)
    with Store.open(path) as st:
        records = st.current()
    return path, summary, records


def test_every_simulated_trial_has_its_trace(biped):
    folder, summary, records = biped
    assert summary.trials_run == len(records) == 4 and summary.done == 4
    files = sorted(p.name for p in (folder / "traces").iterdir())
    assert files == sorted(f"{tid}.parquet" for tid in records)   # nothing else (no temporary files)
    for tid, rec in records.items():
        ref = rec.sim["trace"]
        path = folder / ref["file"]
        assert ref["file"] == f"traces/{tid}.parquet"
        assert ref["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
        tr = read_trace(path)
        assert ref["rows"] == tr.time_s.size and tr.meta["trial_id"] == tid and tr.meta["status"] == "done"
        # the trace covers the whole simulated trial, from reset to the last physics step
        assert tr.time_s[0] == 0.0
        assert tr.time_s[-1] == pytest.approx(rec.sim["details"]["sim_time_s"], abs=1e-12)
        assert tr.time_s[-1] == pytest.approx(rec.sim["details"]["physics_steps"] * tr.meta["physics_dt_s"])


def test_energy_from_the_trace_is_the_records(biped):
    folder, _, records = biped
    (walk,) = [r for r in records.values() if r.test == "velocity"]
    assert walk.positive_work_j > 0 and walk.sim["details"]["work_steps"] == 2000
    path = trace_path(folder, walk.trial_id)
    tr = read_trace(path)
    assert tr.meta["layout"] == 2 and tr.columns[f"{tr.motors[0]}.torque_nm"].dtype == np.float64
    # by hand: one row per physics step of the window, the step's torque times the velocity after it
    log = read_log(path)
    t = log.time_s
    inside = (t > walk.window_s[0]) & (t <= walk.window_s[1] + 1e-9)
    dt = 0.001                                          # the default biped's physics step
    assert np.allclose(np.diff(t[inside]), dt, rtol=0, atol=1e-12)   # one row per physics step
    assert inside.sum() == round((walk.window_s[1] - walk.window_s[0]) / dt)
    power = np.maximum(log.torque_nm[inside] * log.velocity_rad_s[inside], 0.0)
    assert math.fsum(power.ravel()) * dt == pytest.approx(walk.positive_work_j, rel=1e-12)
    assert trace_step_energy(tr).work_j == walk.positive_work_j     # the trace file gives the record
    # the trace read as a hardware motor log (power linear between samples): within a percent
    result = compute_energy(path, window_s=None, definition=walk.work_definition, max_gap_factor=None)
    assert result.window_s == pytest.approx(tuple(walk.window_s), abs=1e-12)
    assert result.work_j == pytest.approx(walk.positive_work_j, rel=0.01)


def test_trace_columns_agree_with_each_other_and_the_record(biped):
    folder, _, records = biped
    (walk,) = [r for r in records.values() if r.test == "velocity"]
    tr = read_trace(trace_path(folder, walk.trial_id))
    c, full = tr.columns, tr.full_rows()
    t = tr.time_s[full]
    # the base velocity column against a central difference of the base position
    x, vx = c["base.x_m"][full].astype(float), c["base.vx_m_s"][full].astype(float)
    k = slice(100, -100)
    diff = (x[2:] - x[:-2]) / (t[2:] - t[:-2])
    assert np.abs(diff[k] - vx[1:-1][k]).max() < 0.05 * max(1.0, np.abs(vx).max())
    # walking: the base moved by the recorded distance (the record measures the base too)
    start, end = walk.sim["details"]["start_xy_m"], walk.sim["details"]["end_xy_m"]
    i0 = int(np.searchsorted(t, walk.window_s[0]))
    assert t[i0] == walk.window_s[0]
    assert [x[i0], x[-1]] == pytest.approx([start[0], end[0]], abs=1e-5)
    # the command columns: 1 m/s between the walk and the stand command, zero elsewhere
    vcmd = c["command.vx_m_s"]
    walking = (tr.time_s >= walk.window_s[0]) & (tr.time_s < walk.window_s[1])
    assert np.all(vcmd[walking] == 1.0) and np.all(vcmd[~walking] == 0.0)
    # standing before the walk: both feet on the floor
    standing = full & (tr.time_s < walk.window_s[0])
    for foot in tr.feet:
        assert np.all(c[f"{foot}.contact"][standing] == 1.0)
    # rows between controller periods carry the motor columns only
    assert np.isnan(c["base.z_m"][~full]).all() and np.isfinite(tr.matrix("torque_nm")).all()


def test_push_force_in_the_trace(biped):
    folder, _, records = biped
    for rec in (r for r in records.values() if r.test == "push"):
        tr = read_trace(trace_path(folder, rec.trial_id))
        c, t = tr.columns, tr.time_s
        f = np.sqrt(c["push.fx_n"].astype(float) ** 2 + c["push.fy_n"] ** 2 + c["push.fz_n"] ** 2)
        onset = rec.sim["details"]["push_onset_s"]
        end = onset + rec.measured_duration_ms / 1000.0
        on = (t >= onset - 1e-9) & (t < end - 1e-9)
        assert f[on] == pytest.approx(np.full(on.sum(), rec.measured_force_n), rel=1e-6)
        assert np.all(f[~on] == 0.0)
        # the force holds from one row to the next: its integral is force x duration
        impulse = float(np.sum(f[:-1] * np.diff(t)))
        assert impulse == pytest.approx(rec.measured_force_n * rec.measured_duration_ms / 1000.0, rel=1e-6)
        # +x pushes along the heading at onset
        yaw = rec.sim["details"]["heading_at_onset_rad"]
        k = np.flatnonzero(on)[0]
        assert [c["push.fx_n"][k], c["push.fy_n"][k]] == pytest.approx(
            [rec.measured_force_n * math.cos(yaw), rec.measured_force_n * math.sin(yaw)], rel=1e-5, abs=1e-3)
    falls = {r.measured_force_n: r.fell for r in records.values() if r.test == "push"}
    assert falls == {79.0: False, 400.0: True}


def test_no_traces_writes_none_and_the_same_records(biped, tmp_path):
    folder, _, records = biped
    root = tmp_path
    (root / "velocity.yaml").write_text(PROTOCOLS["velocity.yaml"])
    (root / "energy.yaml").write_text(PROTOCOLS["energy.yaml"])
    camp = plan_campaign([root / "velocity.yaml", root / "energy.yaml"], ["default"], root / "camp", seed=5,
                         robot="default-biped")
    runner.simulate_campaign(camp.path, progress=False, traces=False)
    assert not (camp.path / "traces").exists()
    with Store.open(camp.path) as st:
        (rec,) = st.current().values()
    (traced,) = [r for r in records.values() if r.test == "velocity"]
    assert "trace" not in rec.sim
    assert rec.positive_work_j == traced.positive_work_j and rec.distance_m == traced.distance_m


def test_aborted_trial_keeps_its_trace(tmp_path):
    c, s = toys.simulate_exploding_glider(tmp_path)
    assert s.aborted == 1
    with Store.open(c.path) as st:
        (rec,) = st.current().values()
    tr = read_trace(c.path / rec.sim["trace"]["file"])
    assert tr.meta["status"] == "aborted" and tr.meta["error_kind"] == "numerical"
    assert tr.time_s[-1] <= rec.sim["error"]["time_s"] + 1e-9


def test_trace_write_is_atomic(tmp_path, monkeypatch):
    import os

    def broken(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError, match="disk full"):
        write_trace_bytes(tmp_path, "push-a-+x-79N-200ms-r1", b"x" * 1000)
    assert list((tmp_path / "traces").iterdir()) == []    # no partial file, no temporary left
    monkeypatch.undo()
    rel, sha = write_trace_bytes(tmp_path, "push-a-+x-79N-200ms-r1", b"abc")
    assert (tmp_path / rel).read_bytes() == b"abc" and sha == hashlib.sha256(b"abc").hexdigest()


def test_failed_worker_leaves_no_trace(tmp_path, monkeypatch):
    c = plan_campaign([_post_protocol(tmp_path)], ["zero"], tmp_path / "camp", seed=7)
    profile = str(toys.write_post(tmp_path / "post"))

    def fail(task):
        raise runner.SawbenchError(f"{task.trial_id}: the worker failed")

    monkeypatch.setattr(runner, "execute_trial", fail)
    with pytest.raises(runner.SawbenchError, match="the worker failed"):
        runner.simulate_campaign(c.path, robot=profile, controller="toy_robots:ZeroController", progress=False)
    assert not (c.path / "traces").exists() or not any((c.path / "traces").iterdir())


def _post_protocol(tmp_path: Path) -> Path:
    p = tmp_path / "push.yaml"
    p.write_text("test: push\ndirections: ['+x']\nforces: [{force_n: 5}]\ndurations_ms: [100]\n"
                 "trials_per_condition: 1\nsettle_s: 0.2\nrecovery_window_s: 0.3\n")
    return p


# -- MCAP export, read back by sawbench's own bag reader ----------------------------------------

@pytest.mark.parametrize("name", ["walk.mcap", "walk_bag"])
def test_mcap_export_round_trips_the_records_energy_and_distance(biped, tmp_path, name):
    pytest.importorskip("rosbags")
    from sawbench.logs import LogFormat, measure_walk, read_bag
    from sawbench.sim.trace import export_trace_mcap

    folder, _, records = biped
    (walk,) = [r for r in records.values() if r.test == "velocity"]
    out = export_trace_mcap(read_trace(trace_path(folder, walk.trial_id)), tmp_path / name)
    assert out.is_file() == name.endswith(".mcap") and (name.endswith(".mcap") or (out / "metadata.yaml").is_file())
    # energy by the bag path of sawbench.logs, the window from /cmd_vel: the same samples as the trace
    # file read as a motor log (integrated as a hardware log, within a percent of the per-step sum)
    result = compute_energy(out, window_s=None, definition=walk.work_definition, max_gap_factor=None)
    as_log = compute_energy(trace_path(folder, walk.trial_id), window_s=None, definition=walk.work_definition,
                            max_gap_factor=None)
    assert result.window_s == pytest.approx(tuple(walk.window_s), abs=1e-9)
    assert result.work_j == pytest.approx(as_log.work_j, rel=1e-9)
    assert result.work_j == pytest.approx(walk.positive_work_j, rel=0.01)
    # distance from /odom by the pose-log definitions equals the simulated record's
    bag = read_bag(out, LogFormat.model_validate({"pose": {"source": "odometry", "topic": "/odom"}}))
    settle_after = 1.0
    pose = measure_walk(bag.pose, tuple(walk.window_s), 1.0, 0.0, settle_after, max_gap_factor=None)
    assert pose.values["distance_m"] == pytest.approx(walk.distance_m, abs=1e-5)
    assert pose.values["lateral_offset_m"] == pytest.approx(walk.lateral_offset_m, abs=1e-5)


def test_report_links_the_traces_of_falls(biped, tmp_path):
    import re

    from sawbench.report import build_report

    folder, _, records = biped
    result = build_report([folder], tmp_path / "report")
    page = result.html.read_text(encoding="utf-8")
    (fell,) = [tid for tid, r in records.items() if r.test == "push" and r.fell]
    links = re.findall(r'<a href="([^"]+)">trace</a>', page)
    assert len(links) == 1 and (result.html.parent / links[0]).resolve() == trace_path(folder, fell).resolve()
    assert f"{len(records)} simulated trials have a trace" in page


def test_full_rows_at_most_100_a_second(biped):
    folder, _, records = biped
    (walk,) = [r for r in records.values() if r.test == "velocity"]
    tr = read_trace(trace_path(folder, walk.trial_id))
    t = tr.time_s[tr.full_rows()]
    settle = t[t <= walk.window_s[0]]
    # the default biped's controller runs at 500 Hz: every fifth period, i.e. every 10 ms
    assert tr.meta["control_rate_hz"] == 500.0 and tr.meta["full_rows_every_s"] == pytest.approx(0.01)
    assert np.allclose(np.diff(settle), 0.01, atol=1e-12)
    assert settle[-1] == walk.window_s[0]          # the walk command is an event: a row of its own


def test_tilt_from_the_quaternion_by_hand():
    from sawbench.sim.trace_summary import tilt_deg

    # 30 deg about x; 20 deg about the horizontal axis (1, 1, 0)/√2; a pure yaw tilts nothing
    h = math.radians(15)
    assert tilt_deg(math.sin(h), 0.0) == pytest.approx(30.0)
    g = math.radians(10)
    assert tilt_deg(math.sin(g) / math.sqrt(2), math.sin(g) / math.sqrt(2)) == pytest.approx(20.0)
    assert tilt_deg(0.0, 0.0) == 0.0


def test_recorder_rows_grow_and_events_replace_the_row_of_their_time(tmp_path):
    from sawbench.sim.controller import STAND, Command
    from sawbench.sim.robot import SimRobot
    from sawbench.sim.trace import TraceRecorder

    robot = SimRobot.from_profile(toys.write_hopper2(tmp_path / "h"))
    rec = TraceRecorder(robot, capacity=2)
    for k in range(5):
        rec.sample(robot, k * 0.01, STAND, None)
    rec.sample(robot, 0.04, Command(vx_m_s=0.5), np.array([1.0, 2.0, 3.0]))   # same time: replaces the row
    assert rec.n == 5 and rec.time_s.tolist() == pytest.approx([0.0, 0.01, 0.02, 0.03, 0.04])
    table = rec.table()
    assert table.column("command").to_pylist() == ["stand"] * 4 + ["walk"]
    assert table.column("push.fy_n").to_pylist() == [0.0] * 4 + [2.0]
    assert table.column("command.vx_m_s").to_pylist()[-1] == 0.5
    assert {"lhip.torque_nm", "rhip.velocity_rad_s", "lhip.position_rad", "left.contact"} <= set(table.column_names)
