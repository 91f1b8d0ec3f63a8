"""The adaptive push search: where it pushes, when it stops, and what its posterior is."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sawbench.errors import ValidationError
from sawbench.protocols import PushSearch, parse_protocol
from sawbench.search import SearchDesign, search_force_range, search_forces, weighted_quantiles

RANGE = (79.0, 214.0)


def _search(**kw) -> PushSearch:
    return PushSearch(**{"budget": 7, "stop_width_ns": 0.5, **kw})


def _run(design: SearchDesign, f50: float, seed: int = 0) -> SearchDesign:
    """Drive a design with a step-shaped robot (stands below f50) plus a seeded coin near it."""
    rng = np.random.default_rng(seed)
    while (force := design.next_force()) is not None:
        design.update(force, bool(force < f50 or (abs(force - f50) < 3 and rng.random() < 0.5)))
    return design


def _brute_posterior(history, f50, spread, lapse):
    """Bayes' rule over the grid written out independently: flat prior over the grid points."""
    post = np.ones((len(f50), len(spread)))
    for force, success in history:
        p_stand = lapse + (1 - 2 * lapse) / (1 + np.exp((force - f50[:, None]) / spread[None, :]))
        post *= p_stand if success else 1 - p_stand
    return post / post.sum()


# -- where it pushes ----------------------------------------------------------------------

def test_pushes_stay_in_the_range_on_the_force_grid():
    design = _run(SearchDesign(_search(budget=12), 300, RANGE), f50=150.0)
    forces = [f for f, _ in design.history]
    assert len(forces) == 12
    assert all(79.0 <= f <= 214.0 for f in forces)
    # the grid: 79, 81, ..., 213 and the top of the range
    grid = list(design.forces_n)
    assert grid[:3] == [79.0, 81.0, 83.0] and grid[-2:] == [213.0, 214.0] and len(grid) == 69
    assert set(forces) <= set(grid)
    # a step robot is bracketed: the last pushes straddle its boundary
    assert min(f for f, ok in design.history if not ok) > 140 and max(f for f, ok in design.history if ok) < 160


def test_the_safety_limit_caps_the_range_per_duration():
    protocol = parse_protocol("test: push\nforces: [{force_n: 79}, {force_n: 214}]\ndurations_ms: [200, 500]\n"
                              "max_impulse_ns: 130\nsearch: {budget: 7, stop_width_ns: 1}\n")
    assert search_force_range(protocol, 200) == (79.0, 214.0)       # 214 N x 0.2 s = 42.8 N·s < 130
    lo, hi = search_force_range(protocol, 800)                        # 130 N·s / 0.8 s = 162.5 N
    assert (lo, hi) == (79.0, pytest.approx(162.5))
    design = _run(SearchDesign(protocol.search, 800, (lo, hi)), f50=1000.0)  # stands everything: pushes climb
    assert max(f for f, _ in design.history) * 0.8 <= 130 + 1e-9
    assert max(search_forces(protocol, 800)) == pytest.approx(162.5)
    with pytest.raises(ValidationError, match="caps the force at 65.0 N, not above the lowest force 79 N"):
        search_force_range(protocol, 2000)


def test_a_force_given_as_a_mass_is_in_the_range_as_it_is_pushed():
    # 8.2 kg is 80.41453 N; a run pushes with four decimals (80.4145 N), as the grid plans it
    protocol = parse_protocol("test: push\nforces: [{mass_kg: 8.2}, {force_n: 214}]\ndurations_ms: [200]\n"
                              "max_impulse_ns: 130\nsearch: {budget: 30, force_step_n: 10, stop_width_ns: 1}\n")
    lo, hi = search_force_range(protocol, 200)
    assert (lo, hi) == (80.4145, 214.0)
    design = SearchDesign(protocol.search, 200, (lo, hi))
    for force in search_forces(protocol, 200):  # every force the search may choose, as a slot carries it
        design.update(round(force, 4), False)
    assert len(design.history) == len(search_forces(protocol, 200))
    # a cap is rounded down: 130 N·s / 0.3 s = 433.33... N
    capped = parse_protocol("test: push\nforces: [{force_n: 79}, {force_n: 500}]\ndurations_ms: [200]\n"
                            "max_impulse_ns: 130\nsearch: {budget: 7, stop_width_ns: 1}\n")
    assert search_force_range(capped, 300)[1] == 433.3333


def test_the_first_push_is_questplus_minimum_expected_entropy():
    # Expected posterior entropy after one push, computed here by hand for every force.
    design = SearchDesign(_search(), 300, RANGE)
    f50, spread, lapse = design.f50_grid_n, design.spread_grid_n, 0.02
    prior = np.full((len(f50), len(spread)), 1.0 / (len(f50) * len(spread)))
    expected = []
    for force in design.forces_n:
        p = lapse + (1 - 2 * lapse) / (1 + np.exp((force - f50[:, None]) / spread[None, :]))
        h = 0.0
        for like in (p, 1 - p):
            joint = prior * like
            pk = joint.sum()
            post = joint / pk
            h += pk * -(post * np.log(post)).sum()
        expected.append(h)
    assert design.next_force() == design.forces_n[int(np.argmin(expected))]
    # by symmetry of the flat prior the most informative first push is mid-range
    assert abs(design.next_force() - sum(RANGE) / 2) <= 2.0


# -- when it stops ------------------------------------------------------------------------

def test_stops_at_the_budget():
    design = _run(SearchDesign(_search(budget=5, min_trials=2), 300, RANGE), f50=140.0)
    assert design.stopped == "budget" and len(design.history) == 5 and design.next_force() is None
    assert design.estimate().stopped == "budget" and design.estimate().trials == 5


def test_stops_when_the_interval_is_narrow_enough():
    wide = 1000.0  # any interval is narrower: stops as soon as min_trials are in
    design = _run(SearchDesign(_search(budget=20, min_trials=3, stop_width_ns=wide), 300, RANGE), f50=140.0)
    assert design.stopped == "converged" and len(design.history) == 3
    # a realistic width: it stops before the budget, and the interval is then narrower than asked
    design = _run(SearchDesign(_search(budget=60, min_trials=4, stop_width_ns=4.0), 300, RANGE), f50=140.0)
    est = design.estimate()
    assert design.stopped == "converged" and 4 <= est.trials < 60
    assert est.ci_high_ns - est.ci_low_ns < 4.0
    # one trial earlier it had not stopped: the interval was still as wide, or min_trials not reached
    before = SearchDesign.replay(design.search, 300, RANGE, design.history[:-1])
    assert before.stopped is None
    assert before.estimate_j50_width() >= 4.0 or len(before.history) < 4


# -- replay -------------------------------------------------------------------------------

def test_replay_equals_the_incremental_run():
    search = _search(budget=9)
    design = _run(SearchDesign(search, 400, RANGE), f50=120.0, seed=3)
    for k in range(len(design.history) + 1):
        replayed = SearchDesign.replay(search, 400, RANGE, design.history[:k])
        incremental = SearchDesign(search, 400, RANGE)
        for force, ok in design.history[:k]:
            assert incremental.next_force() == force  # the run chose exactly these forces
            incremental.update(force, ok)
        assert replayed.next_force() == incremental.next_force()
        assert np.array_equal(replayed.posterior(), incremental.posterior())
    assert SearchDesign.replay(search, 400, RANGE, design.history).estimate() == design.estimate()


def test_off_grid_force_is_used_as_recorded_and_outside_forces_are_refused():
    design = SearchDesign(_search(), 300, RANGE)
    design.update(150.3, False)
    design.update(100.0, True)
    truth = _brute_posterior([(150.3, False), (100.0, True)], design.f50_grid_n, design.spread_grid_n, 0.02)
    np.testing.assert_allclose(design.posterior(), truth, rtol=1e-10, atol=1e-15)
    with pytest.raises(ValueError, match="outside the search range 79 to 214 N"):
        design.update(230.0, True)
    assert len(design.history) == 2


# -- the posterior and the estimate -------------------------------------------------------

def test_posterior_matches_bayes_rule_computed_independently():
    history = [(147.0, False), (115.0, True), (131.0, True), (139.0, False), (135.0, True)]
    design = SearchDesign.replay(_search(lapse=0.05), 250, RANGE, history)
    f50, spread = design.f50_grid_n, design.spread_grid_n
    # the grids: F50 evenly over the range, spreads log-evenly (constant ratio)
    assert f50[0] == 79.0 and f50[-1] == 214.0 and np.allclose(np.diff(f50), np.diff(f50)[0])
    assert np.allclose(spread[1:] / spread[:-1], spread[1] / spread[0])
    assert spread[0] == pytest.approx(0.5) and spread[-1] == pytest.approx(0.25 * 135)
    post = design.posterior()
    np.testing.assert_allclose(post, _brute_posterior(history, f50, spread, 0.05), rtol=1e-10, atol=1e-15)
    # J50: the median of the F50 marginal times the duration, by a cumulative sum written out here
    marginal = post.sum(axis=1)
    cdf_mid = np.cumsum(marginal) - marginal / 2
    est = design.estimate()
    assert est.f50_n == pytest.approx(np.interp(0.5, cdf_mid, f50))
    assert est.j50_ns == pytest.approx(0.25 * np.interp(0.5, cdf_mid, f50))
    assert est.ci_low_ns == pytest.approx(0.25 * np.interp(0.025, cdf_mid, f50))
    assert est.ci_high_ns == pytest.approx(0.25 * np.interp(0.975, cdf_mid, f50))
    # the data put the boundary between the last success below and the fall above it
    assert 131 < est.f50_n < 147 and est.ci_low_ns < est.j50_ns < est.ci_high_ns
    # J90 on the core curve: F50 - s ln 9, below J50
    f90 = np.maximum(f50[:, None] - spread[None, :] * math.log(9), 0) * 0.25
    assert est.j90_ns == pytest.approx(weighted_quantiles(f90, post, 0.5)) and est.j90_ns < est.j50_ns
    assert (est.trials, est.successes, est.stopped) == (5, 3, None)
    assert [t.probability for t in est.targets] == [0.5, 0.9] and est.targets[0].impulse_ns == est.j50_ns
    row = est.to_dict()
    assert row["j50_ns"] == est.j50_ns and row["force_range_n"] == [79.0, 214.0] and row["method"] == est.method
    assert row["targets"][1] == {"probability": 0.9, "impulse_ns": est.j90_ns, "low_ns": est.ci90_low_ns,
                                 "high_ns": est.ci90_high_ns}


def test_weighted_quantiles_of_known_distributions():
    # equal weights on 0, 1, ..., 100: value i carries the cumulative probability (i + 1/2) / 101
    v = np.arange(101.0)
    assert weighted_quantiles(v, np.ones(101), 0.5) == pytest.approx(50.0)
    assert weighted_quantiles(v, np.ones(101), 0.25) == pytest.approx(0.25 * 101 - 0.5)
    assert weighted_quantiles(v[::-1], np.ones(101), 0.975) == pytest.approx(0.975 * 101 - 0.5)  # order-free
    # equal values pool: two halves of the weight on 10 are one weight on 10
    assert weighted_quantiles([10.0, 10.0, 20.0], [1, 1, 2], 0.5) == weighted_quantiles([10.0, 20.0], [2, 2], 0.5) == 15.0
    # all the mass on one value: every quantile is that value
    w = np.zeros(101)
    w[37] = 1
    assert list(weighted_quantiles(v, w, [0.025, 0.5, 0.975])) == [37.0, 37.0, 37.0]


def test_boundary_beyond_the_range_is_flagged():
    est = _run(SearchDesign(_search(budget=7), 300, RANGE), f50=1000.0).estimate()
    assert est.successes == 7 and est.at_range_end == "high" and est.ci_high_ns == pytest.approx(214 * 0.3, rel=0.01)
    est = _run(SearchDesign(_search(budget=7), 300, RANGE), f50=10.0).estimate()
    assert est.successes == 0 and est.at_range_end == "low"
    est = _run(SearchDesign(_search(budget=7), 300, RANGE), f50=140.0).estimate()
    assert est.at_range_end is None


def test_design_refuses_a_range_it_cannot_search():
    with pytest.raises(ValueError, match="0 < low < high"):
        SearchDesign(_search(), 300, (100.0, 100.0))
    with pytest.raises(ValueError, match="not smaller than the range"):
        SearchDesign(_search(force_step_n=50), 300, (100.0, 140.0))


# -- any outcomes -------------------------------------------------------------------------

@settings(max_examples=20, deadline=None)
@given(outcomes=st.lists(st.booleans(), min_size=1, max_size=7),
       duration=st.sampled_from([200.0, 350.0, 500.0, 900.0]))
def test_whatever_the_outcomes_pushes_stay_inside_the_range_and_the_safety_limit(outcomes, duration):
    protocol = parse_protocol("test: push\nforces: [{force_n: 79}, {force_n: 214}]\ndurations_ms: [200, 500]\n"
                              "max_impulse_ns: 130\nsearch: {budget: 7, stop_width_ns: 0.1}\n")
    lo, hi = search_force_range(protocol, duration)
    design = SearchDesign(protocol.search, duration, (lo, hi))
    for ok in outcomes:
        force = design.next_force()
        assert lo <= force <= hi and force * duration / 1000 <= 130 + 1e-9
        design.update(force, ok)
    est = design.estimate()
    lo_ns, hi_ns = lo * duration / 1000 - 1e-9, hi * duration / 1000 + 1e-9  # rounding of F x duration
    assert lo_ns <= est.ci_low_ns <= est.j50_ns <= est.ci_high_ns <= hi_ns
    assert 0 <= est.ci90_low_ns <= est.j90_ns <= est.ci90_high_ns <= hi_ns
