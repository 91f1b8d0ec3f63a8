"""``bench_train.py --learn``: train the default biped's Single Contact recipe (pushes off) for a
wall-time budget and test its curve for a rising trend (see bench_train.py's docstring).

The run: ``recipes/sc.yaml`` as the default biped trains with it (the recipe's ``robots``
ranges for the biped), with the changes of :data:`RECIPE_CHANGES` and the hyper-parameters of
:data:`HYPERPARAMETERS`, each with its reason (printed at the start; docs/train.md lists them).

The series, one value per rollout (reward_log.csv):

- the mean length of the episodes that ended in the rollout;
- the x and y velocity terms (weighted, summed) per step under a walking command (``c_x`` or
  ``c_y`` not 0): how well the robot follows the walking commands;
- the same per step under the standing command ``[0, 0, 0]`` (reported beside them; the
  reward's standing branch ``e^{-5|v|}`` measures standing still, not command following).

The trend test of each: Kendall's tau of the series against the rollout's step count over
the whole run, one-sided (H1: the series rises), from scipy.stats. The benchmark passes when
the episode length and the walking commands' velocity terms both rise at the 5 % level (each
tested at 5 %: the claim is that both rise, an intersection-union test, so no correction for
two tests is due). When a series does not rise significantly, the budget its rise would need is
estimated from a least-squares line through the rollouts: the line's t statistic grows as
(number of rollouts)^1.5, so ``n·(1.645/t)^(2/3)`` rollouts of the measured length reach it (no
estimate when the slope is not positive).

Beside the walking commands' velocity terms the printout gives what a robot that stands
perfectly still would score under the same commands (``w·e^{-s·c²}`` per term, averaged over
the walking steps of episodes drawn from the recipe): above it the robot moves with the
commands, below it its motion works against them.
"""
from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
#: (label, column of the rows, whether the benchmark needs it to rise)
SERIES = (("episode length (steps)", "episode_length_mean", True),
          ("x + y velocity terms per walking step", "walking_velocity", True),
          ("x + y velocity terms per standing step", "standing_velocity", False))
#: What the run changes in the Single Contact recipe (as the default biped trains with it):
#: (field, value, reason).
RECIPE_CHANGES = (
    ("pushes.probability_per_step", 0.0, "the run of the issue: pushes off"),
)
#: The run's hyper-parameters beside sawbench's defaults: field -> (value, reason).
HYPERPARAMETERS = {
    "n_steps": (128, "rollouts of 16 x 128 steps"),
    "batch_size": (1024, "two minibatches per rollout"),
    "n_epochs": (4, "sawbench's default"),
    "torch_threads": (2, "the run has the machine's two cores to itself"),
}
#: Robots stepped as one batch.
N_ENVS = 16


def learn_recipe(folder: Path) -> Path:
    """``recipes/sc.yaml`` with :data:`RECIPE_CHANGES`, written into ``folder``."""
    doc = yaml.safe_load((REPO / "recipes" / "sc.yaml").read_text(encoding="utf-8"))
    doc["name"] = "sc_learn"
    doc["description"] = "Single Contact for the 30-minute learning benchmark (benchmarks/learn_curve.py)."
    for field, value, _ in RECIPE_CHANGES:
        *parents, leaf = field.split(".")
        node = doc
        for key in parents:
            node = node[key]
        assert leaf in node, field
        node[leaf] = value
    path = folder / "sc_learn.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


def read_log(path: Path) -> list[dict]:
    """The reward log's rows, numbers as floats, with ``walking_velocity`` and ``standing_velocity``
    the x + y velocity terms per step of those command phases (None where a rollout had none)."""
    from sawbench.train.curve import read_reward_log, velocity_tracking

    rows = read_reward_log(path)
    for r in rows:
        for phase in ("walking", "standing"):
            r[f"{phase}_velocity"] = velocity_tracking(r, phase)
    return rows


def trend(steps: np.ndarray, values: np.ndarray) -> dict:
    """Kendall's tau (one-sided, rising) and the least-squares line's slope and t statistic."""
    from scipy import stats

    tau = stats.kendalltau(steps, values, alternative="greater")
    fit = stats.linregress(steps, values)
    t = fit.slope / fit.stderr if fit.stderr > 0 else math.inf
    return {"n": int(len(values)), "tau": float(tau.statistic), "p": float(tau.pvalue), "slope": float(fit.slope),
            "t": float(t)}


def standing_still(recipe_path: Path, episodes: int = 2000, seed: int = 0) -> float:
    """The x + y velocity terms per walking step of a robot that does not move (module docstring)."""
    from sawbench.envs.batch import resolve_recipe, resolve_reward
    from sawbench.reward import sample_commands
    from sawbench.train.vecenv import command_phase

    recipe, path = resolve_recipe(recipe_path)
    spec = resolve_reward(None, recipe, path)
    rng = np.random.default_rng(seed)
    c = np.concatenate([sample_commands(recipe, rng).command for _ in range(episodes)])
    c = c[command_phase(c) == 2]
    total = np.zeros(len(c))
    for axis, name in ((0, "x_velocity"), (1, "y_velocity")):
        term = getattr(spec.terms, name)
        total += term.weight * np.exp(-term.scale * c[:, axis] ** 2)
    return float(total.mean())


def learn(minutes: float, out: Path | None, n_envs: int | None) -> int:
    """Train for ``minutes`` of wall time (:data:`RECIPE_CHANGES`, :data:`HYPERPARAMETERS`) and
    print the curve and its trend tests."""
    from sawbench.cli.train import training_progress
    from sawbench.train import train_policy

    n_envs = n_envs or N_ENVS
    with tempfile.TemporaryDirectory() as tmp:
        recipe = learn_recipe(Path(tmp))
        out = out or Path(tmp) / "learn"
        print("the run: the default biped, recipes/sc.yaml as the biped trains with it, and")
        for field, value, why in RECIPE_CHANGES:
            print(f"  {field} = {value}: {why}")
        for field, (value, why) in HYPERPARAMETERS.items():
            print(f"  {field} = {value}: {why}")
        print(f"  {n_envs} robots in one batch, {minutes:g} minutes of wall time")
        print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
        options = {k: v for k, (v, _) in HYPERPARAMETERS.items()}
        with training_progress(True, 50_000_000) as progress:
            result = train_policy("default-biped", str(recipe), 50_000_000, out, seed=0, n_envs=n_envs,
                                  progress=progress, force=True, time_limit_s=60.0 * minutes, **options)
        print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        rows = read_log(result.reward_log)
        still = standing_still(recipe)
    return report(rows, result.curve, minutes, still)


def _tenths(rows: list[dict]) -> None:
    print("\nthe curve (mean of each tenth of the rollouts; velocity terms: x + y, per step of the phase):")
    print(f"  {'steps':>9}  {'episode length':>14}  {'walking':>8}  {'standing':>8}  {'walking share':>13}  "
          f"{'reward per step':>15}")
    for c in np.array_split(np.arange(len(rows)), min(10, len(rows))):
        part = [rows[i] for i in c]

        def mean(key):
            v = [r[key] for r in part if r.get(key) is not None]
            return float(np.mean(v)) if v else float("nan")
        print(f"  {int(part[-1]['step']):>9}  {mean('episode_length_mean'):>14.1f}  {mean('walking_velocity'):>8.4f}  "
              f"{mean('standing_velocity'):>8.4f}  {mean('share_walking'):>13.3f}  {mean('reward_mean'):>15.4f}")


def report(rows: list[dict], curve: Path, minutes: float, still: float | None = None) -> int:
    """Print the curve, the stages, the trend tests and (when not significant) the budget; 0 when
    every required series rises significantly, else 1."""
    last = rows[-1]
    steps = last["step"]
    print(f"\ntrained {int(steps)} steps in {last['elapsed_s']:.0f} s ({len(rows)} rollouts, "
          f"{steps / last['elapsed_s']:.0f} steps/s overall)")
    env, policy, update = last["env_s"], last["policy_s"], last["update_s"]
    print(f"  by stage: environment {env:.0f} s ({steps / env:.0f} steps/s), policy in the rollouts {policy:.0f} s "
          f"({steps / policy:.0f} steps/s), updates {update:.0f} s ({steps / update:.0f} steps/s)")
    _tenths(rows)
    if still is not None:
        print(f"  a robot standing still would score {still:.4f} per walking step under these commands")
    ok = True
    per_rollout = last["elapsed_s"] / len(rows)
    print("\ntrend tests (Kendall's tau against steps over the whole run, one-sided: rising):")
    for label, key, required in SERIES:
        pts = [(r["step"], r[key]) for r in rows if r.get(key) is not None]
        if len(pts) < 3:
            print(f"  {label}: fewer than 3 rollouts have it")
            ok = ok and not required
            continue
        s, v = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
        t = trend(s, v)
        verdict = "significant rise" if t["p"] < 0.05 else "no significant rise"
        print(f"  {label}: tau {t['tau']:.3f}, p = {t['p']:.2g} over {t['n']} rollouts ({verdict}); "
              f"least squares slope {t['slope'] * 1e5:.4g} per 100k steps, t = {t['t']:.2f}"
              + ("" if required else " [reported, not required]"))
        if t["p"] >= 0.05 and required:
            ok = False
            if t["slope"] > 0 and t["t"] > 0:
                need = t["n"] * (1.645 / t["t"]) ** (2 / 3)
                print(f"    at this slope about {need:.0f} rollouts ({need * per_rollout / 60:.0f} min at "
                      f"{per_rollout:.1f} s per rollout) would reach p < 0.05")
            else:
                print("    the slope is not positive: no budget follows from this run")
    print(f"\nwithin {minutes:g} minutes: "
          f"{'both required series rise significantly' if ok else 'not both required series rise significantly'}")
    print(f"curve: {curve}")
    return 0 if ok else 1
