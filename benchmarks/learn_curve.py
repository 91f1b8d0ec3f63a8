"""``bench_train.py --learn``: train the default biped's Single Contact recipe (pushes off) for a
wall-time budget and test its curve for a rising trend (see bench_train.py's docstring).

The trend test per series (the mean episode length of the episodes that ended in each
rollout, and the x and y velocity terms per step, weighted, summed, over each rollout's
steps): Kendall's tau of the series against the rollout's step count, one-sided (H1: the
series rises), from scipy.stats. When it is not significant at 5 %, the budget its rise
would need is estimated from a least-squares line through the rollouts: the line's t
statistic grows as (number of rollouts)^1.5, so ``n·(1.645/t)^(2/3)`` rollouts of the
measured length reach it (no estimate when the slope is not positive).
"""
from __future__ import annotations

import csv
import math
import os
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SERIES = (("episode length (steps)", "episode_length_mean"), ("x + y velocity terms per step", "velocity"))


def _recipe(folder: Path) -> Path:
    text = (REPO / "recipes" / "sc.yaml").read_text(encoding="utf-8")
    assert "probability_per_step: 0.01" in text
    path = folder / "sc_no_pushes.yaml"
    path.write_text(text.replace("name: sc\n", "name: sc_no_pushes\n")
                    .replace("probability_per_step: 0.01", "probability_per_step: 0.0"), encoding="utf-8")
    return path


def read_log(path: Path) -> list[dict]:
    """The reward log's rows, numbers as floats, with ``velocity`` = x + y velocity terms."""
    with path.open(newline="", encoding="utf-8") as f:
        rows = [{k: (float(v) if v not in ("", None) else None) for k, v in r.items()} for r in csv.DictReader(f)]
    for r in rows:
        x, y = r.get("term_x_velocity"), r.get("term_y_velocity")
        r["velocity"] = None if x is None or y is None else x + y
    return rows


def trend(steps: np.ndarray, values: np.ndarray) -> dict:
    """Kendall's tau (one-sided, rising) and the least-squares line's slope and t statistic."""
    from scipy import stats

    tau = stats.kendalltau(steps, values, alternative="greater")
    fit = stats.linregress(steps, values)
    t = fit.slope / fit.stderr if fit.stderr > 0 else math.inf
    return {"n": int(len(values)), "tau": float(tau.statistic), "p": float(tau.pvalue), "slope": float(fit.slope),
            "t": float(t)}


def learn(minutes: float, out: Path | None, n_envs: int) -> int:
    """Train for ``minutes`` of wall time and print the curve and its trend tests: ``n_envs``
    robots, rollouts of 128 steps each, minibatches of 1024 steps, 4 epochs, torch on 2
    threads for the updates (the run has the machine's two cores to itself)."""
    from sawbench.cli.train import training_progress
    from sawbench.train import train_policy

    with tempfile.TemporaryDirectory() as tmp:
        recipe = _recipe(Path(tmp))
        out = out or Path(tmp) / "learn"
        print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        with training_progress(True, 50_000_000) as progress:
            result = train_policy("default-biped", str(recipe), 50_000_000, out, seed=0, n_envs=n_envs,
                                  progress=progress, force=True, time_limit_s=60.0 * minutes, n_steps=128,
                                  batch_size=1024, n_epochs=4, torch_threads=2)
        print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        rows = read_log(result.reward_log)
    return report(rows, result, minutes)


def report(rows: list[dict], result, minutes: float) -> int:
    """Print the curve, the stages, the trend tests and (when not significant) the budget."""
    last = rows[-1]
    steps = last["step"]
    print(f"\ntrained {int(steps)} steps in {last['elapsed_s']:.0f} s ({len(rows)} rollouts, "
          f"{steps / last['elapsed_s']:.0f} steps/s overall)")
    env, policy, update = last["env_s"], last["policy_s"], last["update_s"]
    print(f"  by stage: environment {env:.0f} s ({steps / env:.0f} steps/s), policy in the rollouts {policy:.0f} s "
          f"({steps / policy:.0f} steps/s), updates {update:.0f} s ({steps / update:.0f} steps/s)")
    print("\nthe curve (mean of each tenth of the rollouts):")
    print(f"  {'steps':>9}  {'episode length':>14}  {'x+y velocity terms':>18}  {'reward per step':>15}")
    chunks = np.array_split(np.arange(len(rows)), min(10, len(rows)))
    for c in chunks:
        part = [rows[i] for i in c]
        def mean(key):
            v = [r[key] for r in part if r.get(key) is not None]
            return float(np.mean(v)) if v else float("nan")
        print(f"  {int(part[-1]['step']):>9}  {mean('episode_length_mean'):>14.1f}  {mean('velocity'):>18.4f}  "
              f"{mean('reward_mean'):>15.4f}")
    ok = True
    per_rollout = last["elapsed_s"] / len(rows)
    print("\ntrend tests (Kendall's tau against steps, one-sided: rising):")
    for label, key in SERIES:
        pts = [(r["step"], r[key]) for r in rows if r.get(key) is not None]
        s, v = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
        t = trend(s, v)
        verdict = "significant rise" if t["p"] < 0.05 else "no significant rise"
        print(f"  {label}: tau {t['tau']:.3f}, p = {t['p']:.2g} over {t['n']} rollouts ({verdict}); "
              f"least squares slope {t['slope'] * 1e5:.4g} per 100k steps, t = {t['t']:.2f}")
        if t["p"] >= 0.05:
            ok = False
            if t["slope"] > 0 and t["t"] > 0:
                need = t["n"] * (1.645 / t["t"]) ** (2 / 3)
                print(f"    at this slope about {need:.0f} rollouts ({need * per_rollout / 60:.0f} min at "
                      f"{per_rollout:.1f} s per rollout) would reach p < 0.05")
            else:
                print("    the slope is not positive: no budget follows from this run")
    print(f"\nwithin {minutes:g} minutes: {'both series rise significantly' if ok else 'not both significant'}")
    print(f"curve: {result.curve}")
    return 0 if ok else 1
