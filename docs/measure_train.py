"""Measure a trained policy in its training environment, beside the do-nothing baseline.

For a ``sawbench train`` output folder, runs episodes of ``sawbench/SaW-v0`` (the run's
robot and recipe, from its ``training.yaml``) with the exported actor (``policy.onnx`` in
ONNX Runtime, deterministic, the LSTM state carried and zeroed at each episode start), and
the same episodes (same seeds: same commands, pushes and randomisation) with a zero action,
which holds the default pose through the PD drives. Prints, per policy, the mean and the
range of the episode length (control steps; 800 = the recipe's full 16 s) and of the
return, and writes them as JSON with ``--json FILE``.

Example (from the repository root; a few seconds per episode)::

    .venv/bin/python docs/measure_train.py out/policy --episodes 20 --json docs/train-biped/episodes.json
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import yaml


def run_episodes(env, act, seeds: list[int]) -> list[dict]:
    """One episode per seed with ``act(obs, first)`` choosing the action; length and return of each."""
    out = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        first, total, steps, fell = True, 0.0, 0, False
        while True:
            obs, reward, terminated, truncated, _ = env.step(act(obs, first))
            first = False
            total += float(reward)
            steps += 1
            if terminated or truncated:
                fell = bool(terminated)
                break
        out.append({"seed": seed, "length": steps, "return": round(total, 3), "fell": fell})
    return out


def summary(episodes: list[dict]) -> dict:
    """Mean, min and max of the length and return, and how many episodes ended in a fall."""
    lengths = np.array([e["length"] for e in episodes])
    returns = np.array([e["return"] for e in episodes])
    return {"episodes": len(episodes), "fell": sum(e["fell"] for e in episodes),
            "length_mean": round(float(lengths.mean()), 1), "length_min": int(lengths.min()),
            "length_max": int(lengths.max()), "return_mean": round(float(returns.mean()), 2),
            "return_min": round(float(returns.min()), 2), "return_max": round(float(returns.max()), 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path, help="A sawbench train output folder.")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=1000, help="Seeds first-seed .. first-seed+episodes-1.")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()

    import gymnasium

    import sawbench.envs  # noqa: F401  (registers sawbench/SaW-v0)
    from sawbench.sim.adapters.network import NetworkRunner
    from sawbench.train.spec import check_controller_spec

    run = yaml.safe_load((args.run / "training.yaml").read_text())
    spec = check_controller_spec(args.run / "controller.yaml")
    runtime = NetworkRunner(args.run / "policy.onnx", "onnx", spec.recurrent)
    env = gymnasium.make("sawbench/SaW-v0", robot=run["robot"], recipe=run["recipe"])
    seeds = list(range(args.first_seed, args.first_seed + args.episodes))

    def trained(obs, first):
        if first:
            runtime.reset()
        return runtime(obs)

    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    result = {"run": str(args.run), "robot": run["robot"], "recipe": run["recipe"], "steps": run["steps"],
              "seeds": [seeds[0], seeds[-1]],
              "trained": summary(run_episodes(env, trained, seeds)),
              "zero_action": summary(run_episodes(env, lambda obs, first: zero, seeds))}
    for name in ("trained", "zero_action"):
        s = result[name]
        print(f"{name:12s} length {s['length_mean']:6.1f} [{s['length_min']}, {s['length_max']}]  "
              f"return {s['return_mean']:7.2f} [{s['return_min']}, {s['return_max']}]  fell {s['fell']}/{s['episodes']}")
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
