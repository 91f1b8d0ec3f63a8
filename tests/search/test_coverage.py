"""Issue 15's acceptance test: on a synthetic robot with a known logistic boundary, the
search's 95 % J50 interval covers the true J50 in at least 90 % of seeded repeats, with the
shipped protocol's budget."""
from __future__ import annotations

import numpy as np

from sawbench.protocols import load_protocol
from sawbench.search import SearchDesign, search_force_range

from paths import PROTOCOLS

#: True boundaries (F50 N, spread N), spread across the paper's range [79, 214] N and from a
#: near-step boundary to a gradual one.
TRUTHS = [(95.0, 2.0), (110.0, 8.0), (125.0, 0.5), (140.0, 4.0), (150.0, 15.0), (165.0, 1.0),
          (180.0, 6.0), (200.0, 3.0)]
SEEDS = range(13)  # 8 truths x 13 seeds = 104 repeats


def synthetic_robot(f50_n: float, spread_n: float, seed: int):
    """A Bernoulli responder: stands through force F with probability 1 - logistic((F - F50) / s)."""
    rng = np.random.default_rng(seed)
    return lambda force_n: bool(rng.random() < 1.0 / (1.0 + np.exp((force_n - f50_n) / spread_n)))


def run_search(search, duration_ms, force_range, robot) -> SearchDesign:
    design = SearchDesign(search, duration_ms, force_range)
    while (force := design.next_force()) is not None:
        design.update(force, robot(force))
    return design


def test_the_j50_interval_covers_the_true_boundary_in_at_least_90_percent_of_repeats():
    protocol = load_protocol(PROTOCOLS / "push-search.yaml")
    covered, trials, widths, repeats = 0, [], [], 0
    for k, (f50, spread) in enumerate(TRUTHS):
        for seed in SEEDS:
            duration = protocol.durations_ms[(k + seed) % len(protocol.durations_ms)]
            lo, hi = search_force_range(protocol, duration)
            design = run_search(protocol.search, duration, (lo, hi), synthetic_robot(f50, spread, 1000 * k + seed))
            est = design.estimate()
            true_j50 = f50 * duration / 1000.0
            covered += est.ci_low_ns <= true_j50 <= est.ci_high_ns
            trials.append(est.trials)
            widths.append((est.ci_high_ns - est.ci_low_ns) / (duration / 1000.0) / (hi - lo))
            repeats += 1
    coverage = covered / repeats
    print(f"\ncoverage {coverage:.3f} of {repeats} repeats; mean trials {np.mean(trials):.2f} "
          f"(budget {protocol.search.budget}); median J50 interval {np.median(widths):.1%} of the force range")
    assert repeats >= 100
    assert coverage >= 0.90
    assert max(trials) <= protocol.search.budget
    # the coverage is not bought by intervals spanning the whole range
    assert np.median(widths) < 0.4
