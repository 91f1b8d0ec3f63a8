"""Hand-written verdict rows with the contract of ``sawbench.report.verdict.rows.verdict_rows``.

They cover what the presentation must handle: a ratio with a finite interval, a ratio whose
interval is unbounded above (inf), a difference that is not significant, and a row whose
test is undefined (null p with a reason).
"""
import math

SINGLE = "single_contact (sim)"
CLOCK = "clock (sim)"

ROWS = [
    {"metric": "push_impulse_tolerance", "group": "+y", "a": SINGLE, "b": CLOCK, "value_a": 62.0,
     "value_b": 34.0, "unit": "N·s", "effect": "ratio", "estimate": 62.0 / 34.0, "ci_low": 1.6, "ci_high": 2.0,
     "test": "likelihood-ratio test", "p_value": 1e-5, "p_value_holm": 4e-5, "better": SINGLE,
     "statement": "single_contact withstands 1.8x the sideways impulse of clock (J50 62 vs 34 N·s, "
                  "ratio 1.6-2.0, likelihood-ratio p < 0.001)"},
    {"metric": "push_impulse_tolerance", "group": "+x", "a": SINGLE, "b": CLOCK, "value_a": 80.0,
     "value_b": 40.0, "unit": "N·s", "effect": "ratio", "estimate": 2.0, "ci_low": 1.1, "ci_high": math.inf,
     "test": "likelihood-ratio test", "p_value": 0.004, "p_value_holm": 0.012, "better": SINGLE,
     "statement": "single_contact withstands 2x the forward impulse of clock (J50 80 vs 40 N·s, "
                  "ratio at least 1.1, likelihood-ratio p = 0.004)"},
    {"metric": "velocity_m_s", "group": "1 m/s", "a": SINGLE, "b": CLOCK, "value_a": 1.0, "value_b": 1.01,
     "unit": "m/s", "effect": "difference", "estimate": -0.01, "ci_low": -0.04, "ci_high": 0.02,
     "test": "Welch's t-test (two-sided)", "p_value": 0.41, "p_value_holm": 0.82, "better": None,
     "statement": "no detectable difference in velocity (difference -0.01 m/s, -0.04 to 0.02)"},
    {"metric": "rotation_drift_m", "group": "5 s", "a": SINGLE, "b": CLOCK, "value_a": 0.10, "value_b": 0.11,
     "unit": "m", "effect": "difference", "estimate": -0.01, "ci_low": math.nan, "ci_high": math.nan,
     "test": "Welch's t-test (two-sided)", "p_value": math.nan, "p_value_holm": math.nan, "better": None,
     "statement": "drift cannot be compared at 5 s: both groups are constant",
     "reason": "both groups constant: Welch's test and interval undefined"},
]
