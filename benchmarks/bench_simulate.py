"""Speed of ``sawbench simulate``, measured side by side in one run.

1. Physics throughput of the simulate loop (traces on) against a bare ``mj_step`` loop
   of the same model for the same number of steps, with the policy included (target
   >= 0.9), without the time spent in the policy and with its targets replayed; on
   Digit (0.5 ms step, single-contact policy) and on the Booster T1 (2 ms step, walk).
2. Two local workers against one on a 40-trial Digit push campaign, warm and cold
   (target >= 1.9x).
3. Levers: on the T1, the PD law inside MuJoCo's actuators (one ``mj_step(model, data,
   n)`` per policy period) against the drive law in Python; one batched policy call for
   several lock-step trials against one call each (``bench_policy_batching.py``); the
   start-up of a pool's workers with ``spawn`` and with ``fork`` after one build here; the
   cost of a worker switching between two controllers with one pair cached and with four.
4. Wall time of the full paper campaign (protocols/push, rotation, velocity, energy)
   for Digit with both policies (single-contact and clock; skipped with --quick).

Digit is read from ``../shared/third_party/roadrunner-digit`` (or $SAWBENCH_DIGIT_DIR),
the T1 from ``../shared/third_party/booster-t1`` (or $SAWBENCH_T1_DIR; its rows are
skipped when neither exists).

Other processes on the machine show in the worker scaling; the header prints the load
average so a result can be judged.

Usage: python benchmarks/bench_simulate.py [--quick] [--workers N] [--repeats N]
"""
from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SHARED_DIGIT = REPO.parent / "shared" / "third_party" / "roadrunner-digit"
SHARED_T1 = REPO.parent / "shared" / "third_party" / "booster-t1"


def clocks() -> tuple[float, float]:
    """(wall, CPU) seconds. CPU time is this process's own, so it measures throughput per
    core even when other processes share the machine; wall time is what a user waits."""
    return time.perf_counter(), time.process_time()


class TimedController:
    """Wraps a controller and adds up the time spent in ``act`` (policy inference)."""

    def __init__(self, inner):
        self.inner, self.rate_hz, self.spent = inner, inner.rate_hz, [0.0, 0.0]

    def reset(self, model, seed):
        self.inner.reset(model, seed)

    def act(self, obs, command):
        w0, c0 = clocks()
        out = self.inner.act(obs, command)
        w1, c1 = clocks()
        self.spent[0] += w1 - w0
        self.spent[1] += c1 - c0
        return out


class RecordingController(TimedController):
    """Wraps a controller and keeps every target it returns."""

    def __init__(self, inner):
        super().__init__(inner)
        self.targets = []

    def act(self, obs, command):
        out = super().act(obs, command)
        self.targets.append(np.array(out, dtype=float))   # a copy: controllers may reuse buffers
        return out


class ReplayController:
    """Returns recorded targets in order: the simulate loop without the controller's compute."""

    def __init__(self, rate_hz, targets):
        self.rate_hz, self.targets, self.i = rate_hz, targets, 0

    def reset(self, model, seed):
        self.i = 0

    def act(self, obs, command):
        self.i += 1
        return self.targets[self.i - 1]


def physics_ratio(robot_spec: str, controller_spec: str, seconds: float, repeats: int) -> dict:
    """Simulate loop vs a bare mj_step loop replaying the same controls on the same model.

    An untimed pass records the actuator controls of every physics step; the bare loop
    then steps the same model from the same state with those controls, so both loops
    integrate the same trajectory (same contacts, same cost per step; checked: the final
    states must be identical). The simulate loop runs with the policy, and with the
    policy's recorded targets replayed (the loop without the controller's compute, also
    without its effect on the caches). The loops alternate ``repeats`` times and the
    fastest run of each counts. Returns per clock ("wall", "cpu") the seconds of the bare
    loop (``bare_s``), the simulate loop (``loop_s``), the same minus the time inside the
    policy (``no_policy_s``) and the loop with replayed targets (``replay_s``).
    """
    import mujoco

    from sawbench.protocols import parse_protocol
    from sawbench.sim import procedures
    from sawbench.trials.trial import Trial
    from sawbench.sim.controller import Command
    from sawbench.sim.runner import _load
    from sawbench.sim.variation import Variation

    loaded = _load(robot_spec, controller_spec)
    robot = loaded.robot
    robot.set_variation(Variation())
    protocol = parse_protocol(f"test: rotation\ndurations_s: [{seconds}]\nsettle_s: 0\nsettle_after_s: 0\n"
                              "sim: {init_qpos_noise: 0}")
    row = Trial.standalone("rotation", omega_rad_s=0.5, duration_s=seconds)

    controls = []

    class ControlLog(list):
        def append(self, item):
            controls.append(robot.data.ctrl.copy())

    recorder = RecordingController(loaded.controller)
    ep = procedures.Episode(robot, recorder, seed=1)
    ep.command = Command(yaw_rate_rad_s=0.5)
    ep.run(ep.steps_for(seconds), work_log=ControlLog())
    controls = np.array(controls)   # one contiguous block: replaying it stays cache-friendly
    model, data = robot.model, robot.data
    keys = ("loop_s", "no_policy_s", "replay_s", "bare_s")
    best = {clock: dict.fromkeys(keys, math.inf) for clock in ("wall", "cpu")}
    same = True
    for _ in range(repeats):
        timed = TimedController(loaded.controller)
        start = clocks()
        result = procedures.run_rotation_trial(robot, timed, protocol, row, seed=1)
        end = clocks()
        loop_end = data.qpos.copy()
        replay_start = clocks()
        procedures.run_rotation_trial(robot, ReplayController(timed.rate_hz, recorder.targets), protocol, row, seed=1)
        replay_end = clocks()
        same = same and np.array_equal(loop_end, data.qpos)
        robot.reset(1)
        bare_start = clocks()
        for u in controls:
            data.ctrl[:] = u
            mujoco.mj_step(model, data)
        bare_end = clocks()
        same = same and np.array_equal(loop_end, data.qpos)
        for k, clock in enumerate(("wall", "cpu")):
            b = best[clock]
            b["loop_s"] = min(b["loop_s"], end[k] - start[k])
            b["no_policy_s"] = min(b["no_policy_s"], end[k] - start[k] - timed.spent[k])
            b["replay_s"] = min(b["replay_s"], replay_end[k] - replay_start[k])
            b["bare_s"] = min(b["bare_s"], bare_end[k] - bare_start[k])
    return {**best, "steps": result["details"]["physics_steps"], "same_trajectory": same}


def actuator_pd_lever(robot_spec: str, controller_spec: str, seconds: float, repeats: int) -> dict | None:
    """The PD law inside MuJoCo's actuators against the drive law in Python, same targets.

    The policy's targets of a ``seconds`` rotation are recorded once, then replayed
    open-loop twice from the same start state: through :meth:`SimRobot.step` (the drive
    law in Python before every physics step) and on a copy of the model whose actuators
    compute the same law, u = (kp/g)·s − (kp/g²)·(g·q) − (kd/g²)·(g·q̇) clamped to the
    actuator limits (``gainprm``/``biasprm``/``forcerange``), one ``mj_step(model, data,
    n)`` call per policy period. Returns the best CPU seconds of each, the largest
    difference of the final joint positions, and None when the drive model does not
    allow it (a delay line, a speed-torque curve or the damper as joint damping).
    """
    import copy

    import mujoco

    from sawbench.sim import procedures
    from sawbench.sim.controller import Command
    from sawbench.sim.drives import PDDrive
    from sawbench.sim.runner import _load
    from sawbench.sim.variation import Variation

    loaded = _load(robot_spec, controller_spec)
    robot = loaded.robot
    robot.set_variation(Variation())
    drive = robot.drive
    if (not isinstance(drive, PDDrive) or drive.delay_steps or drive.max_motor_speed is not None
            or drive.kd_as_joint_damping or robot.n_actuators != robot.model.nu):
        return None
    recorder = RecordingController(loaded.controller)
    ep = procedures.Episode(robot, recorder, seed=1)
    ep.command = Command(yaw_rate_rad_s=0.5)
    ep.run(ep.steps_for(seconds))
    n, targets = ep.substeps, recorder.targets
    pd_model = copy.deepcopy(robot.model)
    g = pd_model.actuator_gear[:, 0].copy()
    pd_model.actuator_gaintype[:] = mujoco.mjtGain.mjGAIN_FIXED
    pd_model.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_AFFINE
    pd_model.actuator_gainprm[:] = 0.0
    pd_model.actuator_biasprm[:] = 0.0
    pd_model.actuator_gainprm[:, 0] = drive.kp / g
    pd_model.actuator_biasprm[:, 1] = -drive.kp / g ** 2
    pd_model.actuator_biasprm[:, 2] = -drive.kd / g ** 2
    pd_model.actuator_ctrllimited[:] = 0
    pd_model.actuator_forcelimited[:] = 1
    pd_model.actuator_forcerange[:, 0] = drive.ctrl_low
    pd_model.actuator_forcerange[:, 1] = drive.ctrl_high
    pd_data = mujoco.MjData(pd_model)
    best = {"python_law_s": math.inf, "actuator_pd_s": math.inf}
    for _ in range(repeats):
        robot.reset(1)
        pd_data.qpos[:], pd_data.qvel[:], pd_data.time = robot.data.qpos, robot.data.qvel, robot.data.time
        mujoco.mj_forward(pd_model, pd_data)
        c0 = time.process_time()
        for t in targets:
            robot.step(t, n)
        c1 = time.process_time()
        for t in targets:
            pd_data.ctrl[:] = t
            mujoco.mj_step(pd_model, pd_data, n)
        c2 = time.process_time()
        best["python_law_s"] = min(best["python_law_s"], c1 - c0)
        best["actuator_pd_s"] = min(best["actuator_pd_s"], c2 - c1)
    q = robot.qpos_idx
    return {**best, "steps": n * len(targets),
            "max_joint_diff_rad": float(np.max(np.abs(robot.data.qpos[q] - pd_data.qpos[q]))),
            "base_diff_m": float(np.max(np.abs(robot.data.qpos[:3] - pd_data.qpos[:3])))}


def torch_threads_lever(robot_spec: str, controller_spec: str, calls: int) -> dict:
    """CPU seconds per policy call with torch's default intra-op threads and with one."""
    import torch

    from sawbench.sim.controller import Command
    from sawbench.sim.runner import _load

    loaded = _load(robot_spec, controller_spec)
    robot, controller = loaded.robot, loaded.controller
    default = torch.get_num_threads()
    out = {}
    try:
        for threads in sorted({default, 1}, reverse=True):
            torch.set_num_threads(threads)
            robot.reset(1)
            controller.reset(robot.model, 1)
            obs, command = robot.observation(), Command(yaw_rate_rad_s=0.5)
            w0, c0 = clocks()
            for _ in range(calls):
                controller.act(obs, command)
            w1, c1 = clocks()
            out[threads] = ((w1 - w0) / calls, (c1 - c0) / calls)
    finally:
        torch.set_num_threads(default)
    return out


def worker_startup(robot_spec: str, controller_spec: str, workers: int) -> dict:
    """Seconds until every worker of a new pool holds the (robot, controller) pair.

    Per start method: ``spawn`` (each worker imports sawbench and torch and builds the
    pair itself) and ``fork`` after this process built the pair once (the workers start
    as copies of it; ``build_s`` is that build). Nothing is cached before either.
    """
    from sawbench.sim import executors, worker

    out = {}
    saved = os.environ.get("SAWBENCH_START_METHOD")
    try:
        for method in ("spawn", "fork"):
            os.environ["SAWBENCH_START_METHOD"] = method
            worker._CACHE.clear()
            start = time.perf_counter()
            with executors.make_executor(workers, warm=[(robot_spec, controller_spec)]) as (pool, _):
                built = time.perf_counter()
                # one answer per worker: each sleeps a little so that no worker answers twice
                ready = [pool.submit(_pairs_after, 0.2) for _ in range(workers)]
                ok = all(r.result() == [(robot_spec, controller_spec)] for r in ready)
                end = time.perf_counter() - 0.2
            out[method] = {"build_s": built - start, "ready_s": end - built, "ok": ok}
    finally:
        worker._CACHE.clear()
        if saved is None:
            os.environ.pop("SAWBENCH_START_METHOD", None)
        else:
            os.environ["SAWBENCH_START_METHOD"] = saved
    return out


def _pairs_after(seconds: float) -> list:
    from sawbench.sim.worker import cached_pairs
    time.sleep(seconds)
    return cached_pairs()


def controller_switch(robot_spec: str, specs: list[str], cached: int) -> float:
    """Seconds per trial-to-trial switch between controllers with ``cached`` pairs kept."""
    from sawbench.sim import worker

    saved = worker.CACHED_PAIRS
    worker.CACHED_PAIRS = cached
    worker._CACHE.clear()
    try:
        for spec in specs:
            worker._load(robot_spec, spec)
        start = time.perf_counter()
        for _ in range(2):
            for spec in specs:
                worker._load(robot_spec, spec)
        return (time.perf_counter() - start) / (2 * len(specs))
    finally:
        worker.CACHED_PAIRS = saved
        worker._CACHE.clear()


def push_campaign(folder: Path, trials: int, settle_s: float, recovery_s: float) -> Path:
    """A push campaign of exactly ``trials`` trials (no stop rule, so all run)."""
    from sawbench.campaign import plan_campaign
    forces = [{"force_n": f} for f in (20, 30, 40, 50, 60)]
    per = max(1, trials // (2 * len(forces)))
    folder.mkdir(parents=True, exist_ok=True)
    proto = folder / "push40.yaml"
    proto.write_text(
        "test: push\ndirections: ['+x', '-y']\nforces: " + str(forces).replace("'", "") + "\n"
        f"durations_ms: [200]\ntrials_per_condition: {per}\nstop_rule: none\nsettle_s: {settle_s}\n"
        f"recovery_window_s: {recovery_s}\nsim: {{push_onset_jitter_s: 0.1}}\n")
    return plan_campaign([proto], ["policy"], folder / "camp40", seed=1).path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="Shorter runs; skip the full paper campaign.")
    parser.add_argument("--workers", type=int, default=2, help="Workers for the scaling and paper runs.")
    parser.add_argument("--repeats", type=int, default=5, help="Alternating runs of each physics loop (best counts).")
    args = parser.parse_args()
    digit_dir = os.environ.get("SAWBENCH_DIGIT_DIR") or (str(SHARED_DIGIT) if SHARED_DIGIT.is_dir() else None)
    if digit_dir is None:
        print("Digit model not found: set SAWBENCH_DIGIT_DIR (see docs/simulate.md)")
        return 1
    os.environ["SAWBENCH_DIGIT_DIR"] = digit_dir
    from sawbench.sim import runner
    from sawbench.sim.runner import simulate_campaign
    from sawbench.sim.executors import make_executor

    t1_dir = os.environ.get("SAWBENCH_T1_DIR") or (str(SHARED_T1) if SHARED_T1.is_dir() else None)
    if t1_dir is not None:
        os.environ["SAWBENCH_T1_DIR"] = t1_dir
    robot, controller = "digit", "single-contact"
    tmp = Path(tempfile.mkdtemp(prefix="bench_simulate."))
    load_before = os.getloadavg()[0]
    rows = []
    try:
        pairs = [("Digit", robot, controller)] + ([("T1", "booster_t1", "walk")] if t1_dir else [])
        for label, robot_spec, controller_spec in pairs:
            ph = physics_ratio(robot_spec, controller_spec, seconds=2.0 if args.quick else 10.0,
                               repeats=args.repeats)
            per_step = 1e6 / ph["steps"]
            cpu, wall = ph["cpu"], ph["wall"]
            same = "same trajectory" if ph["same_trajectory"] else "TRAJECTORIES DIFFER"
            rows.append((f"{label} physics: bare mj_step loop", f"{cpu['bare_s']:.2f} s",
                         f"{ph['steps']} steps, {cpu['bare_s'] * per_step:.0f} us/step, {same}"))
            for name, key, extra in ((", targets replayed", "replay_s", ""),
                                     (" minus policy time", "no_policy_s", ""),
                                     (" with policy", "loop_s", " (target >= 0.9)")):
                rows.append((f"{label} physics: simulate loop{name}", f"{cpu[key]:.2f} s",
                             f"{cpu[key] * per_step:.0f} us/step, throughput ratio "
                             f"{cpu['bare_s'] / cpu[key]:.2f}{extra}; by wall time {wall['bare_s'] / wall[key]:.2f}"))

        if t1_dir:
            lever = actuator_pd_lever("booster_t1", "walk", 2.0 if args.quick else 10.0, args.repeats)
            per = 1e6 / lever["steps"]
            rows.append(("T1 lever: drive law in Python per step", f"{lever['python_law_s']:.2f} s",
                         f"{lever['python_law_s'] * per:.1f} us/step, policy targets replayed open-loop"))
            rows.append(("T1 lever: PD in MuJoCo actuators", f"{lever['actuator_pd_s']:.2f} s",
                         f"{lever['actuator_pd_s'] * per:.1f} us/step, one mj_step(m, d, n) per period; "
                         f"final state differs by {lever['max_joint_diff_rad']:.1e} rad, {lever['base_diff_m']:.1e} m"))
        # lock-step batches of trials: what one batched policy call would save, and whether it keeps
        # each trial's actions its own (benchmarks/bench_policy_batching.py)
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import bench_policy_batching
        rows += [(f"policy batching, {name}", value, note)
                 for name, value, note in bench_policy_batching.report(500 if args.quick else 2000)]
        up = worker_startup(robot, controller, args.workers)
        for method, r in up.items():
            rows.append((f"worker start-up, {method}", f"{r['ready_s']:.2f} s",
                         f"{args.workers} workers holding Digit + policy after the pool starts"
                         + (f"; built once beforehand in this process in {r['build_s']:.2f} s" if method == "fork" else "")
                         + ("" if r["ok"] else "; NOT READY")))
        for cached in (1, 4):
            rows.append((f"controller switch, {cached} pair(s) cached", f"{controller_switch(robot, [controller, 'clock'], cached):.2f} s",
                         "per trial when a worker alternates single-contact and clock"))

        settle, recovery = (0.5, 0.5) if args.quick else (1.0, 1.5)
        times, warm = {}, {}
        for n in (1, args.workers):
            # Cold: as `sawbench simulate --workers n` runs it, start-up included (the one
            # worker runs in this process and builds its own robot, as pool workers do).
            runner._CACHE.clear()
            camp = push_campaign(tmp / f"w{n}", 40, settle, recovery)
            s = simulate_campaign(camp, robot=robot, controller=controller, workers=n, progress=False)
            times[n] = s.wall_time_s
            rows.append((f"40 push trials, {n} worker(s), cold", f"{s.wall_time_s:.1f} s",
                         f"{s.done} done, {s.simulated_time_s:.0f} simulated s, start-up included"))
            # Warm: the same pool already ran a few trials (robots built, torch imported), as in
            # any campaign longer than a few dozen trials: the scaling of the simulation itself.
            with make_executor(n) as pool:
                simulate_campaign(push_campaign(tmp / f"warm{n}", 2 * n, settle, recovery), robot=robot,
                                  controller=controller, progress=False, executor=pool)
                camp = push_campaign(tmp / f"w{n}b", 40, settle, recovery)
                s = simulate_campaign(camp, robot=robot, controller=controller, progress=False, executor=pool)
            warm[n] = s.wall_time_s
            rows.append((f"40 push trials, {n} worker(s), warm", f"{s.wall_time_s:.1f} s", f"{s.done} done"))
        rows.append((f"scaling {args.workers} vs 1 workers, warm", f"{warm[1] / warm[args.workers]:.2f}x",
                     "target >= 1.9x"))
        rows.append((f"scaling {args.workers} vs 1 workers, cold", f"{times[1] / times[args.workers]:.2f}x",
                     "includes each worker's start-up (imports, model compile)"))

        if not args.quick:
            from sawbench.campaign import plan_campaign
            protocols = [REPO / "protocols" / f"{n}.yaml" for n in ("push", "rotation", "velocity", "energy")]
            camp = plan_campaign(protocols, ["single_contact", "clock"], tmp / "paper", seed=0, robot=robot).path
            s = simulate_campaign(camp, robot=robot, controller={"single_contact": "single-contact", "clock": "clock"},
                                  workers=args.workers, progress=False)
            rows.append((f"full paper campaign, both policies, {args.workers} workers", f"{s.wall_time_s / 60:.1f} min",
                         f"{s.trials_run} run, {s.not_run} not run (stop rule), {s.aborted} aborted, "
                         f"{s.simulated_time_s:.0f} simulated s; target 4 min"))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    width = max(len(r[0]) for r in rows)
    load = f"load average {load_before:.1f} before, {os.getloadavg()[0]:.1f} after"
    print(f"\nsawbench simulate benchmark (Digit {controller} and clock, T1 walk; traces on; "
          f"{os.cpu_count()} cores, {load})")
    print("  (physics: CPU seconds of this process, best of --repeats; the rest: wall time)")
    for name, value, note in rows:
        print(f"  {name:<{width}}  {value:>10}  {note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
