"""Throughput of the lock-step engine, and where its time goes, for ``bench_simulate.py``.

:func:`lockstep_throughput` runs ``batch`` rotation trials of a robot and controller together
in one :class:`~sawbench.sim.lockstep.LockstepEngine` in this process (CPU time of this
process) and splits that time into stages by timing, around the engine's own functions:

- ``physics``: the MuJoCo steps, counted at the bare ``mj_step`` cost of the same motion
  (the bare loop of ``physics_ratio`` in bench_simulate.py, which replays a trial's
  controls);
- ``drive law``: the rest of the time inside ``SimRobot.step`` (the law, writing the
  controls, recording the states, the blow-up check);
- ``policy network``: the batched network calls;
- ``observation, action``: the rest of the per-tick targets (building each trial's
  observation and turning the network's output into targets);
- ``variation swap``: putting each trial's varied model arrays back before it steps;
- ``trace compression``: the Parquet bytes of the traces, once per trial;
- ``procedure``: everything else (the episode loop, fall checks, measurements, trace rows,
  starting trials).
"""
from __future__ import annotations

import os
import time
from contextlib import contextmanager

STAGES = ("physics", "drive law", "policy network", "observation, action", "variation swap",
          "trace compression", "procedure")


class _Clock:
    def __init__(self):
        self.spent: dict[str, float] = {}

    def wrap(self, owner, name: str, stage: str):
        original = getattr(owner, name)
        spent = self.spent
        spent.setdefault(stage, 0.0)

        def timed(*args, **kwargs):
            t = time.process_time()
            try:
                return original(*args, **kwargs)
            finally:
                spent[stage] += time.process_time() - t
        setattr(owner, name, timed)
        return original


@contextmanager
def _timed(clock: _Clock, patches):
    saved = [(owner, name, clock.wrap(owner, name, stage)) for owner, name, stage in patches]
    try:
        yield
    finally:
        for owner, name, original in saved:
            setattr(owner, name, original)


def rotation_tasks(robot: str, controller: str, n: int, seconds: float, policy_rows: int, first_seed: int = 1):
    """``n`` rotation trials of ``seconds`` (no settling; joint noise only, so the trials differ a little)."""
    from sawbench.protocols import parse_protocol
    from sawbench.sim.worker import TrialTask
    from sawbench.trials.trial import Trial

    proto = parse_protocol(f"test: rotation\ndurations_s: [{seconds}]\nsettle_s: 0\nsettle_after_s: 0\n"
                           "sim: {init_qpos_noise: 0.002}")
    row = Trial.standalone("rotation", omega_rad_s=0.5, duration_s=seconds)
    data = proto.model_dump(mode="json")
    return [TrialTask(f"rotation-{first_seed + i}", row, data, robot, controller, seed=first_seed + i,
                      campaign_seed=0, traces=True, policy_rows=policy_rows) for i in range(n)]


def lockstep_throughput(robot: str, controller: str, seconds: float, batch: int, bare_us: float,
                        repeats: int = 2) -> dict:
    """CPU seconds per physics step of ``batch`` lock-step trials, and per stage (best of ``repeats``).

    ``bare_us`` is the bare ``mj_step`` cost of a step of this motion (µs).
    """
    from sawbench.sim import lockstep, robot as robot_mod, trace as trace_mod
    from sawbench.sim.backend import MujocoBatch
    from sawbench.sim.batching import POLICY_ROWS

    engine = lockstep.LockstepEngine(batch, POLICY_ROWS)
    engine.run(rotation_tasks(robot, controller, 1, 0.1, POLICY_ROWS, first_seed=1000))  # builds the group
    group = next(iter(engine.groups.values()))
    best = None
    for rep in range(repeats):
        clock = _Clock()
        tasks = rotation_tasks(robot, controller, batch, seconds, POLICY_ROWS, first_seed=1 + rep * batch)
        batch_type = type(group.batches[0]) if group.batches else None
        patches = [(robot_mod.SimRobot, "step", "drive law"), (MujocoBatch, "select", "variation swap"),
                   (trace_mod.TraceRecorder, "to_parquet_bytes", "trace compression"),
                   (lockstep._Group, "_batched_targets", "targets")]
        if batch_type is not None:
            patches.append((batch_type, "__call__", "policy network"))
        with _timed(clock, patches):
            t = time.process_time()
            results = engine.run(tasks)
            total = time.process_time() - t
        errors = [r for r in results if "error" in r]
        if errors:
            raise errors[0]["error"]
        steps = sum(r["sim"].get("details", {}).get("physics_steps", 0) for r in results)
        aborted = sum(r.get("status") != "done" for r in results)
        s = clock.spent
        physics = steps * bare_us * 1e-6
        stages = {"physics": physics, "drive law": s["drive law"] - physics, "policy network": s.get("policy network", 0.0),
                  "observation, action": s["targets"] - s.get("policy network", 0.0),
                  "variation swap": s["variation swap"], "trace compression": s["trace compression"]}
        stages["procedure"] = total - sum(stages.values())
        run = {"cpu_s": total, "steps": steps, "aborted": aborted, "rows": group.rows,
               "not_batched": group.not_batched, "stages_us": {k: v / max(steps, 1) * 1e6 for k, v in stages.items()}}
        if best is None or total / max(steps, 1) < best["cpu_s"] / max(best["steps"], 1):
            best = run
    return best


MEMORY_SNIPPET = """
import multiprocessing, sys
sys.path.insert(0, {bench!r})
import lockstep_measure as lm
from sawbench.sim.executors import warm_up
warm_up([({robot!r}, {controller!r})])        # as a worker pool's parent does before it forks
parent = lm.memory_now()

def child(out):
    from sawbench.sim.lockstep import LockstepEngine
    results = LockstepEngine({batch}, 16).run(lm.rotation_tasks({robot!r}, {controller!r}, {batch}, {seconds}, 16))
    out.put((lm.memory_now(), sum(r.get("status") == "done" for r in results)))

q = multiprocessing.get_context("fork").Queue()
p = multiprocessing.get_context("fork").Process(target=child, args=(q,))
p.start()
worker, done = q.get()
p.join()
print(repr((parent, worker, done)))
"""


def memory_now() -> dict:
    """This process's resident memory (MB): ``rss``, its peak ``hwm`` and ``private`` (pages no other
    process shares, e.g. with the parent it was forked from)."""
    status = {k: int(v.split()[0]) / 1024 for k, v in
              (line.split(":", 1) for line in open("/proc/self/status") if line.startswith(("VmRSS", "VmHWM")))}
    private = 0.0
    with open("/proc/self/smaps_rollup") as fh:
        for line in fh:
            if line.startswith(("Private_Clean", "Private_Dirty")):
                private += int(line.split()[1]) / 1024
    return {"rss": status["VmRSS"], "hwm": status["VmHWM"], "private": private}


def worker_memory(robot: str, controller: str, batch: int, seconds: float = 1.0) -> dict:
    """Memory (MB) of a lock-step worker running ``batch`` trials: a fresh process loads the pair
    (as a pool's parent does), then forks a worker that runs the batch (see :func:`memory_now`)."""
    import ast
    import subprocess
    import sys
    from pathlib import Path

    code = MEMORY_SNIPPET.format(bench=str(Path(__file__).resolve().parent), robot=robot, controller=controller,
                                 batch=batch, seconds=seconds)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    parent, worker, done = ast.literal_eval(out.stdout.strip().splitlines()[-1])
    return {"parent": parent, "worker": worker, "done": done}


def campaign_floor(summary, bare_us: float, cores: int) -> float:
    """Seconds the campaign's physics steps take at the bare ``mj_step`` cost, spread over ``cores``."""
    return summary.physics_steps * bare_us * 1e-6 / cores
