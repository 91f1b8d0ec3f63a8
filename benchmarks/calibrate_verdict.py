"""Is the verdict calibrated? Replicate two-controller campaigns drawn from designed truths, judged.

For each truth of :func:`verdict_truths.truths` (one with no difference at all, and ones
with known effects on every metric), ``--replicates`` campaigns of the shipped protocols
are drawn with seeds ``seed, seed + 1, ...``, the verdict (:func:`sawbench.report.verdict
.rows.verdict_rows`) is computed for each, and every row is scored against the truth:

- **family-wise claim rate**: the share of campaigns where the verdict names any winner
  (``better``) although nothing differs (the no-difference truth); Holm's adjustment is
  meant to keep it at or under 5 %;
- **false-positive rate** per metric: claims among the rows whose truth has no difference,
  and how often each test's own p-value is below 0.05 there (the test's calibration at
  its nominal level, before any adjustment);
- **coverage** per metric: the share of rows whose interval holds the true effect, for
  the interval the row states (at its Holm level, ``ci_level``) and for the same
  analysis' 95 % interval;
- **power** per metric: claims naming the truly better side, among rows with a true
  difference; **wrong side**: claims naming the worse side.

Every rate is printed with the number of rows it counts and its 95 % Wilson interval,
and the load average of the machine. Example (about a minute on two cores)::

    .venv/bin/python benchmarks/calibrate_verdict.py --replicates 200 --seed 1 --workers 2
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import verdict_truths as vt  # noqa: E402

from sawbench.report.stats.core import wilson_interval  # noqa: E402
from sawbench.report.verdict.rows import candidates, decide, side_label  # noqa: E402

#: Metrics where a lower value is better (the rest: higher is better).
LOWER_IS_BETTER = {"rotation_abs_error_deg", "rotation_median_abs_error_deg", "rotation_drift_m",
                   "velocity_m_s", "velocity_abs_error_m_s", "energy_j_per_m", "cost_of_transport"}


def _controller(label) -> str | None:
    return None if label is None else str(label).split(" (")[0]


def score_replicate(truth_name: str, seed: int, continuous_test: str = "welch") -> list[dict]:
    """The verdict of one replicate campaign, each row scored against its truth."""
    truth = vt.truths()[truth_name]
    records = vt.campaign_records(truth, np.random.default_rng(seed))
    cands = candidates(records, continuous_test)
    # the 95 % interval of every comparison, besides the one at the row's stated level
    plain = {(c.metric.id.value, c.group, c.kind, side_label(*c.a), side_label(*c.b)): c.result.interval(0.95)
             for c in cands}
    out = []
    for row in decide(cands):
        if row.get("kind") != "controllers":
            continue
        metric, group = row["metric"], row["group"]
        true = vt.true_effect(truth, metric, group, row.get("command_m_s") or 1.0)
        better_true = vt.true_better(truth, metric, group, metric in LOWER_IS_BETTER)
        out.append({"truth": truth_name, "seed": seed, "metric": metric, "group": group,
                    "in_family": bool(row.get("in_family", True)),
                    "claim": _controller(row["better"]), "true_better": better_true,
                    "raw_reject": bool(row["p_value"] < 0.05) if row["p_value"] == row["p_value"] else None,
                    "covered": _covers(row["ci_low"], row["ci_high"], true),
                    "covered95": _covers(*plain[(metric, group, row["kind"], row["a"], row["b"])], true),
                    "level": float(row.get("ci_level") or 0.95)})
    return out


def _covers(lo, hi, true) -> bool | None:
    if any(v is None or math.isnan(v) for v in (lo, hi, true)):
        return None
    return bool(lo <= true <= hi)


def _rate(k: int, n: int) -> str:
    if n == 0:
        return "      –       (n = 0)"
    lo, hi = wilson_interval(k, n)
    return f"{100 * k / n:5.1f} % ({100 * lo:4.1f}-{100 * hi:4.1f}, n = {n})"


def calibrate(replicates: int, seed: int, workers: int = 1, truths=None, continuous_test: str = "welch") -> dict:
    """Score ``replicates`` campaigns of every truth; returns the rows and the summary rates.

    The summary: ``familywise[truth]`` = (campaigns with any claim, campaigns) over the rows in
    the Holm family; ``per_metric[(truth, metric)]`` = dict of (k, n) for ``false_positive``,
    ``coverage``, ``power`` and ``wrong_side``.
    """
    names = list(truths or vt.truths())
    jobs = [(name, seed + i, continuous_test) for name in names for i in range(replicates)]
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            results = list(pool.map(score_replicate, *zip(*jobs), chunksize=8))
    else:
        results = [score_replicate(*j) for j in jobs]
    rows = [r for res in results for r in res]
    familywise: dict[str, list[int]] = {}
    for name in names:
        by_campaign = defaultdict(bool)
        for r in rows:
            if r["truth"] == name and r["in_family"]:
                by_campaign[r["seed"]] |= r["claim"] is not None
        familywise[name] = [sum(by_campaign.values()), replicates]
    per_metric: dict = defaultdict(lambda: {k: [0, 0] for k in ("false_positive", "raw_false_positive", "coverage",
                                                                 "coverage95", "power", "wrong_side")})
    for r in rows:
        m = per_metric[(r["truth"], r["metric"])]
        if r["true_better"] is None:
            m["false_positive"][0] += r["claim"] is not None
            m["false_positive"][1] += 1
            if r["raw_reject"] is not None:
                m["raw_false_positive"][0] += r["raw_reject"]
                m["raw_false_positive"][1] += 1
        else:
            m["power"][0] += r["claim"] == r["true_better"]
            m["power"][1] += 1
            m["wrong_side"][0] += r["claim"] is not None and r["claim"] != r["true_better"]
            m["wrong_side"][1] += 1
        for key, col in (("coverage", "covered"), ("coverage95", "covered95")):
            if r[col] is not None:
                m[key][0] += r[col]
                m[key][1] += 1
    return {"rows": rows, "familywise": familywise, "per_metric": dict(per_metric)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--replicates", type=int, default=200, help="campaigns per truth (default 200)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the first replicate (default 1)")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--continuous-test", default="welch", choices=["welch", "mannwhitney"])
    ap.add_argument("--truth", action="append", help="only this truth (repeatable)")
    args = ap.parse_args(argv)
    load = os.getloadavg()
    t0 = time.perf_counter()
    res = calibrate(args.replicates, args.seed, args.workers, args.truth, args.continuous_test)
    print(f"verdict calibration: {args.replicates} replicate campaigns per truth, seeds {args.seed}-"
          f"{args.seed + args.replicates - 1}, continuous test {args.continuous_test}, "
          f"{time.perf_counter() - t0:.0f} s (load average before {load[0]:.2f} {load[1]:.2f} {load[2]:.2f})")
    print("\nfamily-wise rate of any claim (Holm family):")
    for name, (k, n) in res["familywise"].items():
        print(f"  {name:28s} {_rate(k, n)}")
    truths = vt.truths()
    for robust in (False, True):
        names = [n for n in res["familywise"] if truths[n].robustness == robust]
        if not names:
            continue
        print("\n" + ("truths of the verdict's model:" if not robust else
                      "robustness: truths the model does not assume (push curves logistic in J, not log J):"))
        print(f"{'truth':28s} {'metric':30s} {'claims (false)':26s} {'raw p < 0.05':26s} {'coverage (stated)':26s} "
              f"{'coverage (95 %)':26s} {'power':26s} wrong side")
        for (name, metric), m in sorted(res["per_metric"].items()):
            if name in names:
                print(f"{name:28s} {metric:30s} {_rate(*m['false_positive']):26s} {_rate(*m['raw_false_positive']):26s} "
                      f"{_rate(*m['coverage']):26s} {_rate(*m['coverage95']):26s} {_rate(*m['power']):26s} "
                      f"{_rate(*m['wrong_side'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
