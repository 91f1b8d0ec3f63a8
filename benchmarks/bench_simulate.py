"""Speed of ``sawbench simulate``, measured side by side in one run.

1. Throughput per core against a bare ``mj_step`` loop of the same model for the same
   motion (the loop replays the controls of a trial, so both integrate the same contacts):
   the one-trial engine (``--batch 1``) and the lock-step engine (16 trials advanced
   together, one batched policy call per control tick), both with the policy and traces
   on; targets with the policy: Digit >= 0.9 (0.5 ms step, single-contact LSTM), Booster T1
   >= 0.7 (2 ms, MLP), a recurrent TorchScript policy on a 2 ms model >= 0.45 (the T1 with
   an LSTM policy, ``recurrent_policy.py``). For each lock-step run, where its time goes:
   microseconds per physics step by stage (``lockstep_measure.py``).
2. Memory of a worker running 64 Digit trials in lock step (target < 1 GB).
3. Levers: one batched policy call against one call per trial
   (``bench_policy_batching.py``), the start-up of a pool's workers with ``spawn`` and with
   ``fork``, a worker switching between two controllers with one pair cached and with four.
4. Two local workers against one on a 40-trial Digit push campaign, warm and cold
   (target >= 1.9x).
5. The full paper campaign (protocols/push, rotation, velocity, energy) for Digit with
   both policies on 2 workers, against its bare-physics floor (its physics steps at the
   bare ``mj_step`` cost, on 2 cores; target within 1.15x), and the same with the adaptive
   push search (protocols/push-search.yaml) in place of the grid (target 2 minutes);
   skipped with --quick.

Digit is read from ``../shared/third_party/roadrunner-digit`` (or $SAWBENCH_DIGIT_DIR),
the T1 from ``../shared/third_party/booster-t1`` (or $SAWBENCH_T1_DIR; its rows are
skipped when neither exists).

Other processes on the machine show in the worker scaling; the header prints the load
average so a result can be judged.

Usage: python benchmarks/bench_simulate.py [--quick] [--workers N] [--repeats N] [--levers]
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


def throughput_rows(label: str, robot: str, controller: str, seconds: float, repeats: int, target: float,
                    batch: int = 16) -> tuple[list, float]:
    """Rows of section 1 for one robot and controller, and the bare mj_step cost (us/step)."""
    import lockstep_measure as lm

    # the loops alternate, so that a busy moment of the machine slows all of them alike; the best run counts
    ph, ls = None, None
    for _ in range(repeats):
        p = physics_ratio(robot, controller, seconds=seconds, repeats=1)
        if ph is None:
            ph = p
        else:
            for clock in ("cpu", "wall"):
                ph[clock] = {k: min(ph[clock][k], p[clock][k]) for k in ph[clock]}
            ph["same_trajectory"] = ph["same_trajectory"] and p["same_trajectory"]
        bare_now = p["cpu"]["bare_s"] / p["steps"] * 1e6
        run = lm.lockstep_throughput(robot, controller, seconds, batch, bare_now, repeats=1)
        if ls is None or run["cpu_s"] / run["steps"] < ls["cpu_s"] / ls["steps"]:
            ls = run
    cpu = ph["cpu"]
    bare = cpu["bare_s"] / ph["steps"] * 1e6
    one = cpu["loop_s"] / ph["steps"] * 1e6
    per = ls["cpu_s"] / max(ls["steps"], 1) * 1e6
    same = "same trajectory" if ph["same_trajectory"] else "TRAJECTORIES DIFFER"
    batched = f"{ls['rows']}-row policy calls" if ls["rows"] > 1 else f"policy per trial ({ls['not_batched']})"
    rows = [(f"{label}: bare mj_step loop", f"{bare:.1f} us/step", f"{ph['steps']} steps replayed, {same}"),
            (f"{label}: one-trial engine (--batch 1)", f"{bare / one:.2f}", f"{one:.1f} us/step with the policy; "
             f"targets replayed {cpu['bare_s'] / cpu['replay_s']:.2f}"),
            (f"{label}: lock-step, {batch} trials", f"{bare / per:.2f}",
             f"{per:.1f} us/step with the policy, {batched}; {bare * (1 / per - 1 / one) * 100:+.0f} points, "
             f"{one / per:.1f}x the one-trial engine; target >= {target}"
             + (f"; {ls['aborted']} trial(s) aborted" if ls["aborted"] else ""))]
    stages = ", ".join(f"{k} {v:.2f}" for k, v in ls["stages_us"].items())
    rows.append((f"{label}: lock-step, us per step", f"{per - bare:.2f}", f"above bare: {stages}"))
    return rows, bare


def section_throughput(args, t1_dir, tmp) -> tuple[list, float]:
    rows = []
    seconds = 2.0 if args.quick else 5.0
    r, digit_bare = throughput_rows("Digit", "digit", "single-contact", seconds, args.repeats, 0.9)
    rows += r
    if t1_dir:
        rows += throughput_rows("T1", "booster_t1", "walk", seconds, args.repeats, 0.7)[0]
        from recurrent_policy import write_recurrent_policy
        t1_policy = Path(t1_dir) / "policy" / "T1.pt"
        if not t1_policy.is_file():
            t1_policy = Path(t1_dir) / "deploy" / "models" / "T1.pt"
        spec = write_recurrent_policy(tmp / "recurrent", t1_policy)
        rows += throughput_rows("recurrent TorchScript, 2 ms", "booster_t1", str(spec), seconds, args.repeats, 0.45)[0]
    return rows, digit_bare


def section_memory() -> list:
    import lockstep_measure as lm

    mem = lm.worker_memory("digit", "single-contact", 64)
    p, w = mem["parent"], mem["worker"]
    return [("memory: Digit + policy loaded (a pool's parent)", f"{p['rss']:.0f} MB",
             f"resident (peak {p['hwm']:.0f} MB, while compiling the model)"),
            ("memory: worker running 64 Digit trials", f"{w['rss']:.0f} MB",
             f"resident, of which {w['private']:.0f} MB its own (the rest shared with the parent it was "
             f"forked from); {mem['done']} of 64 done; target < 1024 MB")]


def section_levers(args, robot, controller) -> list:
    import bench_policy_batching

    rows = [(f"policy batching, {name}", value, note)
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
    if args.levers and os.environ.get("SAWBENCH_T1_DIR"):
        lever = actuator_pd_lever("booster_t1", "walk", 2.0 if args.quick else 10.0, args.repeats)
        if lever is not None:
            per = 1e6 / lever["steps"]
            rows.append(("T1 lever: drive law in Python per step", f"{lever['python_law_s']:.2f} s",
                         f"{lever['python_law_s'] * per:.1f} us/step, policy targets replayed open-loop"))
            rows.append(("T1 lever: PD in MuJoCo actuators", f"{lever['actuator_pd_s']:.2f} s",
                         f"{lever['actuator_pd_s'] * per:.1f} us/step; final state differs by "
                         f"{lever['max_joint_diff_rad']:.1e} rad, {lever['base_diff_m']:.1e} m"))
    return rows


def section_workers(args, robot, controller, tmp) -> list:
    from sawbench.sim import worker
    from sawbench.sim.runner import simulate_campaign
    from sawbench.sim.services import LockstepPool

    rows, cold, warm = [], {}, {}
    settle, recovery = (0.5, 0.5) if args.quick else (1.0, 1.5)
    for n in (1, args.workers):
        # Cold: as `sawbench simulate --workers n` runs it, start-up included (one worker runs in
        # this process and builds its own robot and batch, as a worker process does).
        worker._CACHE.clear()
        camp = push_campaign(tmp / f"w{n}", 40, settle, recovery)
        s = simulate_campaign(camp, robot=robot, controller=controller, workers=n, progress=False)
        cold[n] = s.wall_time_s
        rows.append((f"40 push trials, {n} worker(s), cold", f"{s.wall_time_s:.1f} s",
                     f"{s.done} done, batch {s.batch}, {s.simulated_time_s:.0f} simulated s, start-up included"))
        # Warm: workers that already ran a few trials, as in any campaign longer than a few dozen
        # trials: the scaling of the simulation itself.
        prime = push_campaign(tmp / f"warm{n}", 2 * n, settle, recovery)
        camp = push_campaign(tmp / f"w{n}b", 40, settle, recovery)
        if n == 1:
            simulate_campaign(prime, robot=robot, controller=controller, progress=False)
            s = simulate_campaign(camp, robot=robot, controller=controller, progress=False)
        else:
            with LockstepPool(n, 16, 16, warm=[(robot, controller)]) as pool:
                simulate_campaign(prime, robot=robot, controller=controller, progress=False, executor=pool)
                s = simulate_campaign(camp, robot=robot, controller=controller, progress=False, executor=pool)
        warm[n] = s.wall_time_s
        rows.append((f"40 push trials, {n} worker(s), warm", f"{s.wall_time_s:.1f} s", f"{s.done} done"))
    rows.append((f"scaling {args.workers} vs 1 workers, warm", f"{warm[1] / warm[args.workers]:.2f}x", "target >= 1.9x"))
    rows.append((f"scaling {args.workers} vs 1 workers, cold", f"{cold[1] / cold[args.workers]:.2f}x",
                 "includes each worker's start-up (imports, model compile); target >= 1.9x"))
    return rows


def section_campaigns(args, robot, tmp, bare_us: float) -> list:
    import lockstep_measure as lm
    from sawbench.campaign import plan_campaign
    from sawbench.sim.runner import simulate_campaign

    rows = []
    controllers = {"single_contact": "single-contact", "clock": "clock"}
    for label, push in (("grid", "push"), ("adaptive search", "push-search")):
        protocols = [REPO / "protocols" / f"{n}.yaml" for n in (push, "rotation", "velocity", "energy")]
        camp = plan_campaign(protocols, list(controllers), tmp / f"paper-{push}", seed=0, robot=robot,
                             simulation=True).path
        s = simulate_campaign(camp, robot=robot, controller=controllers, workers=args.workers, progress=False)
        floor = lm.campaign_floor(s, bare_us, args.workers)
        target = "target 2 min" if push == "push-search" else f"target within 1.15x of the floor"
        rows.append((f"full paper campaign ({label}), both policies, {args.workers} workers",
                     f"{s.wall_time_s / 60:.2f} min",
                     f"{s.trials_run} run, {s.not_run} not run, {s.aborted} aborted, {s.simulated_time_s:.0f} "
                     f"simulated s, {s.physics_steps / 1e6:.2f} M steps; bare-physics floor {floor / 60:.2f} min "
                     f"({s.wall_time_s / floor:.2f}x); {target}"))
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="Shorter runs; skip the full paper campaigns.")
    parser.add_argument("--workers", type=int, default=2, help="Workers for the scaling and paper runs.")
    parser.add_argument("--repeats", type=int, default=4, help="Alternating runs of each physics loop (best counts).")
    parser.add_argument("--levers", action="store_true", help="Also the T1's PD-in-actuators lever (not kept).")
    args = parser.parse_args()
    digit_dir = os.environ.get("SAWBENCH_DIGIT_DIR") or (str(SHARED_DIGIT) if SHARED_DIGIT.is_dir() else None)
    if digit_dir is None:
        print("Digit model not found: set SAWBENCH_DIGIT_DIR (see docs/simulate.md)")
        return 1
    os.environ["SAWBENCH_DIGIT_DIR"] = digit_dir
    t1_dir = os.environ.get("SAWBENCH_T1_DIR") or (str(SHARED_T1) if SHARED_T1.is_dir() else None)
    if t1_dir is not None:
        os.environ["SAWBENCH_T1_DIR"] = t1_dir
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    robot, controller = "digit", "single-contact"
    tmp = Path(tempfile.mkdtemp(prefix="bench_simulate."))
    load_before = os.getloadavg()[0]
    rows = []
    try:
        r, digit_bare = section_throughput(args, t1_dir, tmp)
        rows += r
        rows += section_memory()
        rows += section_levers(args, robot, controller)
        rows += section_workers(args, robot, controller, tmp)
        if not args.quick:
            rows += section_campaigns(args, robot, tmp, digit_bare)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    width = max(len(r[0]) for r in rows)
    load = f"load average {load_before:.1f} before, {os.getloadavg()[0]:.1f} after"
    print(f"\nsawbench simulate benchmark (Digit {controller} and clock, T1 walk; traces on; "
          f"{os.cpu_count()} cores, {load})")
    print("  (throughput: CPU time of this process, ratio to bare mj_step; the rest: wall time)")
    for name, value, note in rows:
        print(f"  {name:<{width}}  {value:>14}  {note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
