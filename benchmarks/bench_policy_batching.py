"""Benchmark: one policy call per trial against one call for a batch of lock-step trials.

Batching the policy calls of several trials run in lock step in one worker is the lever
that would amortize the policy's own cost (issue 14 names it). This measures, for Digit's
single-contact LSTM and the Booster T1's MLP (the real networks, loaded as ``sawbench
simulate`` loads them), with observations recorded from a simulated walk:

- CPU microseconds per call with 1, 4, 8 and 16 trials' observations in one call, and per
  trial;
- whether each trial's action from the batched call equals, bit for bit, the action
  ``sawbench simulate`` computes for that trial alone (the adapter's own call, from the
  trial's observation and, for the LSTM, the memory it held at that moment of the walk),
  and the largest difference;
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
    """Stands in for a controller's network: records each observation vector and the network's
    memory before the call (a roadrunner LSTM's (h, c); None for a network without one), then calls it."""

    def __init__(self, net):
        self.net, self.seen, self.states = net, [], []

    def __call__(self, obs):
        self.seen.append(np.array(obs, dtype=np.float64))
        state = getattr(self.net, "state", None)
        self.states.append(None if state is None else tuple(t.clone() for t in state))
        return self.net(obs)

    def __getattr__(self, name):
        return getattr(self.net, name)


def _network(controller):
    """(attribute name, network) of a loaded controller: a roadrunner LSTM or a policy's runner."""
    for name in ("net", "runner"):
        if hasattr(controller, name):
            return name, getattr(controller, name)
    raise SystemExit(f"{type(controller).__name__}: no network found to batch")


def observations(robot_spec: str, controller_spec: str, n: int) -> tuple[object, np.ndarray, list]:
    """The controller's network, ``n`` observation vectors it was given in a 2 s walk and its
    memory before each of those calls (what ``n`` trials at those moments would hold)."""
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
    picks = np.linspace(len(rec.seen) // 4, len(rec.seen) - 1, n).astype(int)  # spread over the walk
    return net, np.array(rec.seen)[picks], [rec.states[i] for i in picks]


def batch_functions(net):
    """(alone, many): the network as ``sawbench simulate`` calls it for one trial (from that
    trial's memory), and one call for a batch of trials, each from its own memory."""
    import torch

    if hasattr(net, "lstm"):  # roadrunner LSTM: sequence length 1, the trials in the batch dimension
        def alone(x, state):
            net.state = state
            return net(x)

        def many(x, states):
            h = torch.cat([s[0] for s in states], dim=1)
            c = torch.cat([s[1] for s in states], dim=1)
            y, _ = net.lstm(torch.from_numpy(x.astype(np.float32)).view(1, len(x), -1), (h, c))
            return net.head(y[0]).numpy().astype(np.float64)
    elif getattr(net, "format", None) == "torchscript" and not net.hidden:
        def alone(x, state):
            return net(x)

        def many(x, states):
            return net.module(torch.from_numpy(x.astype(np.float32))).numpy().astype(np.float64)
    else:
        return None
    return alone, many


def _zero_state(state):
    return None if state is None else tuple(t.new_zeros(t.shape) for t in state)


def measure(net, obs: np.ndarray, states: list, calls: int) -> list[dict] | None:
    """Per batch size: CPU us per call and per trial; batched actions equal to one call per trial?"""
    import torch

    fns = batch_functions(net)
    if fns is None:
        return None
    alone, many = fns
    if states[0] is None and hasattr(net, "lstm"):
        states = [_zero_state(s) for s in states]
    rows = []
    with torch.no_grad():
        ref = np.array([alone(x, st) for x, st in zip(obs, states)])
        for n in SIZES:
            x, st = obs[:n], states[:n]
            many(x, st)
            t = time.process_time()
            for _ in range(calls):
                out = many(x, st)
            per_call = (time.process_time() - t) / calls * 1e6
            diff = float(np.max(np.abs(out - ref[:n])))
            rows.append({"n": n, "us_call": per_call, "us_trial": per_call / n,
                         "identical": bool(np.array_equal(out, ref[:n])), "max_diff": diff})
    return rows


def slot_invariance(net, obs: np.ndarray, states: list, shuffles: int, seed: int = 0) -> tuple[int, bool]:
    """With the batch size fixed at ``len(obs)``: (calls whose rows changed when the rows were
    shuffled or the other rows perturbed, out of ``2 * shuffles``; a lone trial padded with
    zero rows, and zero memory, gets the action it gets among the others)."""
    import torch

    _, many = batch_functions(net)
    rng = np.random.default_rng(seed)
    changed = 0
    with torch.no_grad():
        ref = many(obs, states)
        for _ in range(shuffles):
            perm = rng.permutation(len(obs))
            changed += not np.array_equal(many(obs[perm], [states[i] for i in perm]), ref[perm])
            others = obs.copy()
            others[1:] += rng.normal(0.0, 0.1, others[1:].shape)
            changed += not np.array_equal(many(others, states)[0], ref[0])
        padded = np.zeros_like(obs)
        padded[0] = obs[0]
        pad_states = states[:1] + [_zero_state(s) for s in states[1:]]
        lone = bool(np.array_equal(many(padded, pad_states)[0], ref[0]))
    return changed, lone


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
        net, obs, states = observations(robot, controller, max(SIZES))
        measured = measure(net, obs, states, calls)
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
        changed, alone = slot_invariance(net, obs, states, shuffles)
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
