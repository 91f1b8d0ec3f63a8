"""Benchmark: one policy call per trial against one call for a batch of lock-step trials.

Batching the policy calls of several trials run in lock step in one worker is the lever
that would amortize the policy's own cost (issue 14 names it). This measures, for Digit's
single-contact LSTM and the Booster T1's MLP (the real networks, loaded as ``sawbench
simulate`` loads them), with observations recorded from a simulated walk:

- CPU microseconds per call with 1, 4, 8 and 16 trials' observations in one call, and per
  trial;
- whether each trial's action from the batched call equals, bit for bit, the action the
  same network gives that trial's observation alone (what a trial run by itself, as
  ``sawbench simulate`` runs it, computes), and the largest difference;
- with the batch size fixed (16 rows, unused rows zero), whether a trial's action depends
  on its row in the batch or on the other trials' observations (shuffled rows and
  perturbed partners, ``--shuffles`` times): if it does not, a worker that always calls
  with 16 rows gives each trial actions that depend on that trial alone, whatever runs
  beside it, which the independence of trials needs.

One policy thread (as in a worker). Digit is read from ``../shared/third_party/roadrunner-digit``
(or $SAWBENCH_DIGIT_DIR), the T1 from ``../shared/third_party/booster-t1`` (or
$SAWBENCH_T1_DIR); a robot that is not found is skipped.

Usage: python benchmarks/bench_policy_batching.py [--calls N] [--shuffles N]
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "third_party"
PAIRS = (("Digit single-contact (LSTM)", "digit", "single-contact", "SAWBENCH_DIGIT_DIR", "roadrunner-digit"),
         ("T1 walk (MLP)", "booster_t1", "walk", "SAWBENCH_T1_DIR", "booster-t1"))
SIZES = (1, 4, 8, 16)


class _Recording:
    """Stands in for a controller's network: records each observation vector, then calls it."""

    def __init__(self, net):
        self.net, self.seen = net, []

    def __call__(self, obs):
        self.seen.append(np.array(obs, dtype=np.float64))
        return self.net(obs)

    def __getattr__(self, name):
        return getattr(self.net, name)


def _network(controller):
    """(attribute name, network) of a loaded controller: a roadrunner LSTM or a policy's runner."""
    for name in ("net", "runner"):
        if hasattr(controller, name):
            return name, getattr(controller, name)
    raise SystemExit(f"{type(controller).__name__}: no network found to batch")


def observations(robot_spec: str, controller_spec: str, n: int) -> tuple[object, np.ndarray]:
    """The controller's network and ``n`` observation vectors it was given in a 2 s walk."""
    from sawbench.sim.controller import Command
    from sawbench.sim.episode import Episode
    from sawbench.sim.worker import _load

    loaded = _load(robot_spec, controller_spec)
    name, net = _network(loaded.controller)
    rec = _Recording(net)
    setattr(loaded.controller, name, rec)
    try:
        ep = Episode(loaded.robot, loaded.controller, seed=1)
        ep.command = Command(vx_m_s=0.5)
        ep.run(ep.steps_for(2.0))
    finally:
        setattr(loaded.controller, name, net)
    seen = np.array(rec.seen)
    picks = np.linspace(len(seen) // 4, len(seen) - 1, n).astype(int)  # spread over the walk: states differ
    return net, seen[picks]


def batch_functions(net):
    """(one, many): the network on one observation (from a fresh memory) and on a batch of them."""
    import torch

    if hasattr(net, "lstm"):  # roadrunner LSTM: sequence length 1, the batch in the second dimension
        def many(x):
            y, _ = net.lstm(torch.from_numpy(x.astype(np.float32)).view(1, len(x), -1), None)
            return net.head(y[0]).numpy().astype(np.float64)
    elif getattr(net, "format", None) == "torchscript" and not net.hidden:
        def many(x):
            return net.module(torch.from_numpy(x.astype(np.float32))).numpy().astype(np.float64)
    else:
        return None

    def one(x):
        return many(x[None, :])[0]

    return one, many


def measure(net, obs: np.ndarray, calls: int) -> list[dict] | None:
    """Per batch size: CPU us per call and per trial; batched actions equal to single calls?"""
    import torch

    fns = batch_functions(net)
    if fns is None:
        return None
    one, many = fns
    rows = []
    with torch.no_grad():
        alone = np.array([one(x) for x in obs])
        for n in SIZES:
            x = obs[:n]
            many(x)
            t = time.process_time()
            for _ in range(calls):
                out = many(x)
            per_call = (time.process_time() - t) / calls * 1e6
            diff = float(np.max(np.abs(out - alone[:n])))
            rows.append({"n": n, "us_call": per_call, "us_trial": per_call / n,
                         "identical": bool(np.array_equal(out, alone[:n])), "max_diff": diff})
    return rows


def slot_invariance(net, obs: np.ndarray, shuffles: int, seed: int = 0) -> tuple[int, bool]:
    """With the batch size fixed at ``len(obs)``: (calls whose rows changed when the rows were
    shuffled or the other rows perturbed, out of ``2 * shuffles``; a lone trial padded with
    zero rows gets the action it gets among the others)."""
    import torch

    _, many = batch_functions(net)
    rng = np.random.default_rng(seed)
    changed = 0
    with torch.no_grad():
        ref = many(obs)
        for _ in range(shuffles):
            perm = rng.permutation(len(obs))
            changed += not np.array_equal(many(obs[perm]), ref[perm])
            others = obs.copy()
            others[1:] += rng.normal(0.0, 0.1, others[1:].shape)
            changed += not np.array_equal(many(others)[0], ref[0])
        padded = np.zeros_like(obs)
        padded[0] = obs[0]
        alone = bool(np.array_equal(many(padded)[0], ref[0]))
    return changed, alone


def report(calls: int = 2000, shuffles: int = 50) -> list[tuple[str, str, str]]:
    """The benchmark's rows: (what, value, note)."""
    import torch

    torch.set_num_threads(1)
    rows = []
    for label, robot, controller, env, folder in PAIRS:
        found = os.environ.get(env) or (str(SHARED / folder) if (SHARED / folder).is_dir() else None)
        if found is None:
            rows.append((f"{label}", "skipped", f"model not found (set {env})"))
            continue
        os.environ[env] = found
        net, obs = observations(robot, controller, max(SIZES))
        measured = measure(net, obs, calls)
        if measured is None:
            rows.append((f"{label}", "skipped", "not a network this benchmark can batch"))
            continue
        single = measured[0]["us_call"]
        for r in measured:
            same = "identical to one call per trial" if r["identical"] else \
                f"NOT identical to one call per trial (largest difference {r['max_diff']:.1e})"
            rows.append((f"{label}, {r['n']:2d} trial(s) a call", f"{r['us_call']:.0f} us",
                         f"{r['us_trial']:.1f} us a trial ({single / r['us_trial']:.1f}x less than alone); "
                         f"actions {same}"))
        changed, alone = slot_invariance(net, obs, shuffles)
        rows.append((f"{label}, fixed batch of {max(SIZES)}", f"{changed}/{2 * shuffles}",
                     "calls where a trial's action changed with its row or with the other trials; a lone trial "
                     f"padded with zero rows gets {'the same' if alone else 'ANOTHER'} action"))
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000, help="Calls timed per batch size.")
    parser.add_argument("--shuffles", type=int, default=50, help="Shuffled and perturbed batches checked.")
    args = parser.parse_args()
    load = os.getloadavg()[0]
    rows = report(args.calls, args.shuffles)
    width = max(len(r[0]) for r in rows)
    print(f"\npolicy batching (CPU time, one thread; {os.cpu_count()} cores, load average {load:.1f} before, "
          f"{os.getloadavg()[0]:.1f} after)")
    for name, value, note in rows:
        print(f"  {name:<{width}}  {value:>8}  {note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
