"""Rotation bias in the direction of the command; pending rows labelled with their campaign."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from sawbench.report.build import label_campaigns
from sawbench.report.metrics.continuous import rotation_accuracy


def _rot(omega, errors):
    n = len(errors)
    return pd.DataFrame({
        "campaign_id": "c", "trial_id": [f"t{i}" for i in range(n)], "test": "rotation", "controller": "a",
        "source": "hardware", "status": "done", "omega_rad_s": omega, "duration_s": 5.0,
        "angle_error_deg": errors, "drift_m": 0.1, "direction": None, "force_n": np.nan, "duration_ms": np.nan,
        "impulse_ns": np.nan, "velocity_x_m_s": np.nan, "velocity_y_m_s": np.nan, "distance_m": np.nan,
        "positive_work_j": np.nan, "robot_mass_kg": np.nan, "measured_force_n": np.nan,
        "measured_duration_ms": np.nan, "fell": None})


@pytest.mark.parametrize("omega, errors, bias", [(0.5, [2.0, 4.0], 3.0), (-0.5, [-2.0, -4.0], 3.0),
                                                 (-0.5, [1.0, 3.0], -2.0)])
def test_bias_is_positive_when_the_robot_turned_too_far(omega, errors, bias):
    # turning clockwise (omega < 0) too far gives actual - commanded < 0 in the counter-clockwise convention
    row = rotation_accuracy(_rot(omega, errors)).iloc[0]
    assert row["angle_error_deg_bias"] == pytest.approx(bias)
    assert row["angle_error_deg_mean_abs"] == pytest.approx(np.mean(np.abs(errors)))


def test_pending_rows_are_labelled_with_their_campaign():
    df = pd.DataFrame({"campaign_id": ["jan", "jan", "feb", "feb"], "controller": "a", "test": "push",
                       "source": ["hardware", None, "hardware", None],
                       "status": ["done", "pending", "done", "pending"]})
    out = label_campaigns(df)
    assert list(out["controller"]) == ["a [jan]", "a [jan]", "a [feb]", "a [feb]"]


def test_different_tests_in_different_campaigns_are_one_run():
    df = pd.DataFrame({"campaign_id": ["push-c", "walk-c"], "controller": "a", "test": ["push", "velocity"],
                       "source": "sim", "status": "done"})
    assert list(label_campaigns(df)["controller"]) == ["a", "a"]
