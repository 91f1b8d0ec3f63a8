"""Hand-written verdict rows with the contract of ``sawbench.report.verdict.rows.verdict_rows`` (v3).

They cover what the presentation must handle: a finding with a ratio and a finite interval, a
finding whose ratio is a bound (one-sided: ``ci_high`` inf), a difference that is not
significant, and a row that cannot be told (null p with a reason).
"""
import math

SINGLE = "single_contact (sim)"
CLOCK = "clock (sim)"


def _row(**kw):
    base = {"metric": None, "group": None, "a": SINGLE, "b": CLOCK, "n_a": 20, "n_b": 20, "value_a": None,
            "value_b": None, "unit": "", "effect": "difference", "estimate": None, "ci_low": None, "ci_high": None,
            "ci_level": 0.95, "test": "", "p_value": None, "p_value_holm": None, "in_family": True,
            "claim": "no_difference", "better": None, "detectable": None, "statement": "", "reason": None,
            "kind": "controllers", "method": "", "bound_a": None, "bound_b": None, "value_a_high": None,
            "value_b_high": None, "effect_bound": None, "command_m_s": None, "speed_a_m_s": None,
            "speed_b_m_s": None}
    base.update(kw)
    return base


ROWS = [
    _row(metric="push_impulse_tolerance", group="+y", value_a=62.0, value_b=34.0, unit="N·s", effect="ratio",
         estimate=62.0 / 34.0, ci_low=1.6, ci_high=2.0, ci_level=0.9875, p_value=1e-5, p_value_holm=4e-5,
         test="penalised likelihood-ratio test of the side term (1 df, Firth)", claim="finding", better=SINGLE,
         detectable=1.3,
         statement="single_contact withstands 1.82x the sideways (+y) impulse of clock (J50 62.0 vs 34.0 N·s; "
                   "98.8 % CI 1.60-2.00x; Holm p < 0.001)"),
    _row(metric="push_impulse_tolerance", group="+x", value_a=107.0, value_b=40.0, unit="N·s", effect="ratio",
         estimate=math.nan, ci_low=1.1, ci_high=math.inf, ci_level=0.9833, p_value=0.004, p_value_holm=0.012,
         test="penalised likelihood-ratio test of the side term (1 df, Firth)", claim="finding", better=SINGLE,
         bound_a="more_than", effect_bound="at_least", detectable=1.4,
         statement="single_contact withstands at least 1.10x the forward (+x) impulse of clock (J50 more than 107 "
                   "vs 40.0 N·s; one-sided 99.2 % bound; Holm p = 0.012)",
         reason="a side's J50 is a bound, so the ratio is one too"),
    _row(metric="velocity_abs_error_m_s", group="all", value_a=0.02, value_b=0.03, unit="m/s", estimate=-0.01,
         ci_low=-0.04, ci_high=0.02, ci_level=0.975, test="Welch's t-test (two-sided)", p_value=0.41,
         p_value_holm=0.82, detectable=0.05,
         statement="no detectable difference in |velocity error| (mean |error| 0.0200 vs 0.0300 m/s; difference "
                   "-0.010 m/s, 97.5 % CI -0.040 to 0.020 m/s; could detect 0.050 m/s or more; p = 0.41)"),
    _row(metric="rotation_drift_m", group="5 s", value_a=0.10, value_b=0.11, unit="m", estimate=-0.01,
         test="Welch's t-test (two-sided)", in_family=False, claim="cannot_tell",
         statement="cannot tell drift (5 s): both sides constant (no variance to judge the difference by)",
         reason="both sides constant (no variance to judge the difference by)"),
]
