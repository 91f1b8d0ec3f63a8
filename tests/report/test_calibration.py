"""A CI-sized run of the verdict's calibration benchmark (benchmarks/calibrate_verdict.py), with loose bounds.

The full benchmark (200 replicates per truth) is what docs/report.md quotes; here a few
dozen replicates check that nothing has broken the calibration grossly: claims where
nothing differs stay rare, known effects are found, intervals cover the truth.
"""
import sys

import pytest

from paths import REPO

sys.path.insert(0, str(REPO / "benchmarks"))
import calibrate_verdict  # noqa: E402


@pytest.fixture(scope="module")
def result():
    return calibrate_verdict.calibrate(replicates=24, seed=900, workers=1, truths=["no_difference", "effects"])


@pytest.mark.slow
def test_no_difference_campaigns_rarely_claim_anything(result):
    claims, n = result["familywise"]["no_difference"]
    assert n == 24 and claims <= 4  # 5 % expected; 4 of 24 has probability < 3 % at a true rate of 6 %


def test_known_effects_are_found_on_the_right_side(result):
    claims, n = result["familywise"]["effects"]
    assert claims >= 18
    for metric in ("push_impulse_tolerance", "velocity_abs_error_m_s"):
        k, total = result["per_metric"][("effects", metric)]["power"]
        assert k >= 0.3 * total, metric
    for (truth, metric), m in result["per_metric"].items():
        wrong, total = m["wrong_side"]
        assert wrong <= max(1, 0.05 * total), (truth, metric)


def test_stated_intervals_cover_the_truth(result):
    for (truth, metric), m in result["per_metric"].items():
        covered, total = m["coverage"]
        if total:
            assert covered >= 0.85 * total, (truth, metric, covered, total)
