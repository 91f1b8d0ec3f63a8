"""Speed of ``sawbench simulate``, measured side by side in one run.

1. Physics throughput of the simulate loop against a bare ``mj_step`` loop of the same
   model for the same number of steps (target >= 0.85), with and without the time
   spent in the policy.
2. Two local workers against one on a 40-trial push campaign (target >= 1.8x).
3. Wall time of the full paper campaign (protocols/push, rotation, velocity, energy)
   for Digit with the single-contact policy (skipped with --quick).

Digit is read from ``../shared/third_party/roadrunner-digit`` (or $SAWBENCH_DIGIT_DIR).

Usage: python benchmarks/bench_simulate.py [--quick] [--workers N]
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SHARED_DIGIT = REPO.parent / "shared" / "third_party" / "roadrunner-digit"


class TimedController:
    """Wraps a controller and adds up the time spent in ``act`` (policy inference)."""

    def __init__(self, inner):
        self.inner, self.rate_hz, self.act_s = inner, inner.rate_hz, 0.0

    def reset(self, model, seed):
        self.inner.reset(model, seed)

    def act(self, obs, command):
        t0 = time.perf_counter()
        out = self.inner.act(obs, command)
        self.act_s += time.perf_counter() - t0
        return out


def physics_ratio(robot_spec: str, controller_spec: str, seconds: float) -> dict:
    """Simulate loop vs a bare mj_step loop replaying the same controls on the same model.

    An untimed pass records the actuator controls of every physics step; the bare loop
    then steps the same model from the same state with those controls, so both loops
    integrate the same trajectory (same contacts, same cost per step).
    """
    import mujoco

    from sawbench.protocols import parse_protocol
    from sawbench.sim import procedures
    from sawbench.sim.controller import Command
    from sawbench.sim.runner import _load, apply_variation
    from sawbench.sim.variation import Variation

    loaded = _load(robot_spec, controller_spec)
    robot = loaded.robot
    apply_variation(loaded, Variation())
    protocol = parse_protocol(f"test: rotation\ndurations_s: [{seconds}]\nsettle_after_s: 0\n"
                              "sim: {settle_s: 0, init_qpos_noise: 0}")
    timed = TimedController(loaded.controller)
    t0 = time.perf_counter()
    result = procedures.run_rotation_trial(robot, timed, protocol, {"omega_rad_s": 0.5, "duration_s": seconds}, seed=1)
    loop_s = time.perf_counter() - t0
    steps = result["details"]["physics_steps"]

    controls = []

    class ControlLog(list):
        def append(self, item):
            controls.append(robot.data.ctrl.copy())

    ep = procedures.Episode(robot, loaded.controller, seed=1)
    ep.command = Command(yaw_rate_rad_s=0.5)
    ep.run(steps, work_log=ControlLog())
    robot.reset(1)
    model, data = robot.model, robot.data
    t0 = time.perf_counter()
    for u in controls:
        data.ctrl[:] = u
        mujoco.mj_step(model, data)
    bare_s = time.perf_counter() - t0
    return {"loop_s": loop_s, "act_s": timed.act_s, "bare_s": bare_s, "steps": steps}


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
        f"recovery_window_s: {recovery_s}\nsim: {{settle_s: 1.0, push_onset_jitter_s: 0.1}}\n")
    return plan_campaign([proto], ["policy"], folder / "camp40", seed=1).path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="Shorter runs; skip the full paper campaign.")
    parser.add_argument("--workers", type=int, default=2, help="Workers for the scaling and paper runs.")
    args = parser.parse_args()
    digit_dir = os.environ.get("SAWBENCH_DIGIT_DIR") or (str(SHARED_DIGIT) if SHARED_DIGIT.is_dir() else None)
    if digit_dir is None:
        print("Digit model not found: set SAWBENCH_DIGIT_DIR (see docs/simulate.md)")
        return 1
    os.environ["SAWBENCH_DIGIT_DIR"] = digit_dir
    from sawbench.sim.runner import simulate_campaign

    robot, controller = "digit", "single-contact"
    tmp = Path(tempfile.mkdtemp(prefix="bench_simulate."))
    rows = []
    try:
        ph = physics_ratio(robot, controller, seconds=2.0 if args.quick else 10.0)
        rows.append(("physics: bare mj_step loop", f"{ph['bare_s']:.2f} s", f"{ph['steps']} steps"))
        rows.append(("physics: simulate loop", f"{ph['loop_s']:.2f} s",
                     f"throughput ratio {ph['bare_s'] / ph['loop_s']:.2f} (target >= 0.85)"))
        no_policy = ph["loop_s"] - ph["act_s"]
        rows.append(("physics: simulate loop minus policy", f"{no_policy:.2f} s",
                     f"throughput ratio {ph['bare_s'] / no_policy:.2f} (policy inference {ph['act_s']:.2f} s)"))

        settle, recovery = (0.5, 0.5) if args.quick else (1.0, 1.5)
        times = {}
        for n in (1, args.workers):
            camp = push_campaign(tmp / f"w{n}", 40, settle, recovery)
            s = simulate_campaign(camp, robot=robot, controller=controller, workers=n, progress=False)
            times[n] = s.wall_time_s
            rows.append((f"40 push trials, {n} worker(s)", f"{s.wall_time_s:.1f} s",
                         f"{s.done} done, {s.simulated_time_s:.0f} simulated s"))
        rows.append((f"scaling {args.workers} vs 1 workers", f"{times[1] / times[args.workers]:.2f}x",
                     "target >= 1.8x"))

        if not args.quick:
            from sawbench.campaign import plan_campaign
            protocols = [REPO / "protocols" / f"{n}.yaml" for n in ("push", "rotation", "velocity", "energy")]
            camp = plan_campaign(protocols, ["single_contact"], tmp / "paper", seed=0, robot=robot).path
            s = simulate_campaign(camp, robot=robot, controller=controller, workers=args.workers, progress=True)
            rows.append((f"full paper campaign, {args.workers} workers", f"{s.wall_time_s / 60:.1f} min",
                         f"{s.trials_run} run, {s.not_run} not run (stop rule), {s.aborted} aborted, "
                         f"{s.simulated_time_s:.0f} simulated s"))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    width = max(len(r[0]) for r in rows)
    print(f"\nsawbench simulate benchmark (Digit, {controller}; {os.cpu_count()} cores)")
    for name, value, note in rows:
        print(f"  {name:<{width}}  {value:>10}  {note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
