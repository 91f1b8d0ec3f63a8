"""Benchmark: the training environment against bare MuJoCo, and (``--learn``) a policy that learns.

Default (the speed of ``sawbench/SaW-v0``: at least half the speed of bare physics):
the default biped under the Single Contact recipe, ``--envs`` robots in one
``SaWVectorEnv`` (what ``sawbench train`` steps), actions drawn like an untrained policy's
(Gaussian, standard deviation e^-1, clipped), episodes reset as they end. Side by side in
one run, in alternating blocks (``--repeats``), on the same states:

- **bare**: the physics states the environment passed through (recorded at control-step
  starts), each restored with ``mj_setState`` and advanced by the control period's
  ``mj_step`` calls in a Python loop with the control held: MuJoCo alone, nothing else;
- **env**: ``SaWVectorEnv.step`` for all robots (drive law and delay line at every physics
  step, readings, reward, observation, noise, resets).

Printed: microseconds per control step of each (medians over the blocks), their ratio
(bare / env: the share of bare speed the environment reaches), environment steps per
second, the environment's time by stage, and the 1-minute load average. Run it on an
otherwise idle machine.

``--learn``: ``sawbench train`` on the default biped with the Single Contact recipe, pushes
off, for ``--minutes`` of wall time, then the curve per rollout (mean episode length, the
x and y velocity terms per step) and a one-sided Kendall trend test of each against the
steps (H1: rising), the compute by stage (environment, policy during the rollouts,
updates), and, when a trend is not significant, the budget its slope would need.

``--zero-action``: how long a zero action holds the default pose under each randomization
of the Single Contact recipe alone (docs/train.md).

``--mass-spread``: how much the recipe's per-body mass and centre-of-mass draws move the
whole body of each robot, and the default biped's ranges that move it as much as Digit's
(the recipes' ``robots`` ranges, docs/train.md).

Usage: python benchmarks/bench_train.py [--envs 32] [--steps 400] [--repeats 5]
       python benchmarks/bench_train.py --learn [--minutes 30] [--out DIR]
       python benchmarks/bench_train.py --zero-action
       python benchmarks/bench_train.py --mass-spread
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def _load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def _vector(n: int, recipe: str = "sc"):
    import gymnasium

    import sawbench.envs  # noqa: F401
    return gymnasium.make_vec("sawbench/SaW-v0", num_envs=n, robot="default-biped", recipe=recipe)


def _actions(rng, n: int, k: int) -> np.ndarray:
    return np.clip(rng.normal(0.0, np.exp(-1.0), (n, k)), -1, 1).astype(np.float32)


def _env_block(vec, steps: int, rng, record: list | None) -> float:
    """Seconds per control step (per robot) of ``steps`` vector steps; records robot 0's states."""
    import mujoco
    n, k = vec.num_envs, vec.single_action_space.shape[0]
    sim = vec.batch.robots[0].sim
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    size = mujoco.mj_stateSize(sim.model, kind)
    total = 0.0
    for _ in range(steps):
        if record is not None:
            state = np.empty(size)
            mujoco.mj_getState(sim.model, sim.data, state, kind)
            record.append((state, sim.data.ctrl.copy()))
        a = _actions(rng, n, k)
        t = time.perf_counter()
        vec.step(a)
        total += time.perf_counter() - t
    return total / (steps * n)


def _bare_block(vec, states: list) -> float:
    """Seconds per control step of bare ``mj_step`` calls from the recorded states."""
    import mujoco
    sim = vec.batch.robots[0].sim
    m, d = sim.model, sim.data
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    step, sub = mujoco.mj_step, vec.batch.decimation
    total = 0.0
    for state, ctrl in states:
        mujoco.mj_setState(m, d, state, kind)
        d.ctrl[:] = ctrl
        t = time.perf_counter()
        for _ in range(sub):
            step(m, d)
        total += time.perf_counter() - t
    return total / len(states)


def speed(n_envs: int, steps: int, repeats: int) -> dict:
    """The side-by-side measurement of the module docstring."""
    vec = _vector(n_envs)
    vec.reset(seed=0)
    rng = np.random.default_rng(0)
    states: list = []
    _env_block(vec, steps, rng, states)          # warm-up, and the states the bare loop replays
    vec.batch.timing = timing = {}
    env_s, bare_s = [], []
    for _ in range(repeats):
        env_s.append(_env_block(vec, steps, rng, None))
        bare_s.append(_bare_block(vec, states))
    vec.batch.timing = None
    vec.reset(seed=0)      # the replay left robot 0 mid-trajectory
    env, bare = float(np.median(env_s)), float(np.median(bare_s))
    robot_steps = repeats * steps * n_envs
    return {"envs": n_envs, "decimation": vec.batch.decimation, "env_us": env * 1e6, "bare_us": bare * 1e6,
            "env_mean_us": float(np.mean(env_s)) * 1e6,
            "ratio": bare / env, "env_steps_per_s": 1.0 / env, "bare_steps_per_s": 1.0 / bare,
            "stages_us": {k: v / robot_steps * 1e6 for k, v in timing.items()}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, default=None, help="robots in the batch (default 32; --learn: see learn_curve.py)")
    ap.add_argument("--steps", type=int, default=400, help="vector steps per block")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--learn", action="store_true", help="train and test the curve for a rising trend")
    ap.add_argument("--minutes", type=float, default=30.0, help="--learn: wall-time budget of the training")
    ap.add_argument("--out", type=Path, default=None, help="--learn: the training's output folder")
    ap.add_argument("--zero-action", action="store_true",
                    help="episode lengths of a zero action under each randomization of the sc recipe")
    ap.add_argument("--mass-spread", action="store_true",
                    help="the whole-body spread of the per-body mass and centre-of-mass draws of each robot")
    args = ap.parse_args(argv)
    if args.mass_spread:
        sys.path.insert(0, str(REPO / "benchmarks"))
        from zero_action import mass_spread
        return mass_spread()
    if args.zero_action:
        sys.path.insert(0, str(REPO / "benchmarks"))
        from zero_action import zero_action
        return zero_action()
    if args.learn:
        sys.path.insert(0, str(REPO / "benchmarks"))
        from learn_curve import learn
        return learn(args.minutes, args.out, args.envs)
    print(f"load average (1, 5, 15 min) before: {_load()}")
    r = speed(args.envs or 32, args.steps, args.repeats)
    print(f"default biped, recipe sc, {r['envs']} robots in one SaWVectorEnv, {r['decimation']} physics steps "
          "per control step")
    print(f"  bare mj_step loop : {r['bare_us']:8.1f} us per control step ({r['bare_steps_per_s']:7.0f} steps/s)")
    print(f"  SaWVectorEnv.step : {r['env_us']:8.1f} us per control step ({r['env_steps_per_s']:7.0f} steps/s)")
    print(f"  ratio bare / env  : {r['ratio']:.2f} (the environment runs at {100 * r['ratio']:.0f} % of bare physics)")
    stages = r["stages_us"]
    rest = r["env_mean_us"] - sum(stages.values())   # the stages are totals over every block: their mean
    print("  env time by stage (us per control step): " +
          ", ".join(f"{k} {v:.0f}" for k, v in stages.items()) + f", the rest (actions, resets, infos) {rest:.0f}")
    print(f"load average (1, 5, 15 min) after: {_load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
