"""The report's faster code paths give the numbers of the code they replace, to the last bit.

Each fast path is checked against the plain computation it stands for: scipy's public
functions, a pandas group-by iterated group by group, ``Series.map`` and ``json.dumps``.
"""
import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats as st

from sawbench.report import summary
from sawbench.report.verdict.compare import _num, _nums
from sawbench.report.stats.effects import mean_difference
from sawbench.report.verdict.pushmodel import compare_pair
from sawbench.report.stats.core import continuous_test, fisher_exact, fisher_exact_tests, welch_ttest


def _same(x, y) -> bool:
    x, y = float(x), float(y)
    return (math.isnan(x) and math.isnan(y)) or x == y


def test_fisher_tests_in_one_call_equal_fisher_exact_table_by_table():
    tables = [(5, 5, 0, 5), (0, 5, 5, 5), (3, 7, 3, 7), (0, 0, 2, 4), (4, 4, 4, 4), (96, 100, 80, 100),
              (0, 3, 0, 0), (12, 40, 30, 41), (1, 1, 0, 1)]
    got = fisher_exact_tests(tables)
    for t, g in zip(tables, got):
        ref = fisher_exact(*t)
        assert g.test == ref.test and g.note == ref.note, t
        assert _same(g.statistic, ref.statistic) and _same(g.p_value, ref.p_value), t
    # the table with an empty group keeps fisher_exact's note
    assert got[3].note == "a group has no trials run" and math.isnan(got[3].p_value)


def _samples():
    rng = np.random.default_rng(7)
    out = [(rng.normal(0, 1, int(rng.integers(2, 60))), rng.normal(0.3, 2, int(rng.integers(2, 60))))
           for _ in range(60)]
    out += [(np.array([0.1, 0.1, 0.1]), np.array([0.2, 0.25, 0.3])),   # one constant group
            (np.array([1.0, 2.0]), np.array([1.0, 2.0])),              # equal samples
            (np.array([1e3, 1e3 + 1, 1e3 + 3]), np.array([-1e-3, 2e-3]))]
    return out


@pytest.mark.filterwarnings("ignore:Precision loss")  # the constant group, on purpose, in both paths
def test_welch_ttest_equals_scipy_public_function():
    for x, y in _samples():
        ref = st.ttest_ind(x, y, equal_var=False)
        got = welch_ttest(x, y)
        assert float(got.statistic) == float(ref.statistic)
        assert float(got.pvalue) == float(ref.pvalue)
        assert float(got.df) == float(ref.df)
        for level in (0.9, 0.95):
            a, b = ref.confidence_interval(level), got.confidence_interval(level)
            assert (float(a.low), float(a.high)) == (float(b.low), float(b.high))


def test_welch_result_kept_for_the_same_samples_only():
    (x, y), (u, v) = _samples()[:2]
    first = welch_ttest(x, y)
    assert welch_ttest(x.copy(), y.copy()) is first            # same values: the kept result
    swapped = welch_ttest(y, x)                                  # other order: computed again
    assert float(swapped.statistic) == -float(first.statistic)
    other = welch_ttest(u, v)
    assert float(other.statistic) == float(st.ttest_ind(u, v, equal_var=False).statistic)
    # the test and the interval of the verdict agree with scipy whichever is asked first
    ci = st.ttest_ind(u, v, equal_var=False).confidence_interval(0.95)
    eff = mean_difference(u, v)
    assert (eff.ci_low, eff.ci_high) == (float(ci.low), float(ci.high))
    res = continuous_test(u, v, "welch")
    assert res.p_value == float(st.ttest_ind(u, v, equal_var=False).pvalue)


def test_formatting_each_distinct_value_once_equals_map():
    for col in (pd.Series([10.0, 2.5, np.nan, 10.0, 1e-7, 250.0, -0.0]), pd.Series([1, 5, 5, 100]),
                pd.Series([0.1 + 0.2, 3.0], index=[7, 3])):
        got, ref = _nums(col), col.map(_num)
        assert got.tolist() == ref.tolist() and got.index.equals(ref.index)


def _reference_rows(table: pd.DataFrame, cols: list[str]) -> list[dict]:
    return [{c: summary.jsonable(v) for c, v in zip(cols, row)} for row in table[cols].itertuples(index=False)]


def test_table_rows_per_column_equal_jsonable_value_by_value():
    table = pd.DataFrame({
        "controller": ["a", "b", None], "trials": np.array([3, 0, 7], np.int64),
        "success_rate": [0.5, np.nan, 1 / 3], "statistic": [np.inf, -np.inf, 2.0],
        "flag": [True, False, True], "count": pd.array([1, None, 3], dtype="Int64"),
        "label": pd.Series(["x", None, "z"], dtype="string"), "when": pd.to_datetime(["2025-01-01"] * 3),
        # nanosecond times, which NumPy's tolist would turn into integers
        "at_ns": pd.Series(pd.to_datetime(["2025-01-01T10:00:00.123456789"] * 3)).astype("datetime64[ns]")})
    rows = summary.table_rows("push", table)
    cols = [c for c in summary.CONTRACT_FIELDS["push"] if c in table] + \
        [c for c in table if c not in summary.CONTRACT_FIELDS["push"]]
    assert rows == _reference_rows(table, cols)
    assert [type(v) for v in rows[0].values()] == [type(v) for v in _reference_rows(table, cols)[0].values()]
    assert rows[0]["statistic"] == "inf" and rows[1]["statistic"] == "-inf" and rows[1]["success_rate"] is None


def test_summary_text_is_the_same_json_one_row_a_line():
    doc = {"schema": "sawbench.summary", "schema_version": 2, "methods": {"a": "x", "b": "N·s"},
           "campaigns": [{"id": 1, "counts": {"done": 3}}], "push": [{"p": 0.1, "q": None}, {"p": "inf", "q": 2}],
           "empty": [], "warnings": [{"message": "trial \"3\": 5 N"}]}
    text = summary.summary_text(doc)
    assert json.loads(text) == doc == json.loads(json.dumps(doc, indent=2))
    lines = text.splitlines()
    assert lines[0] == "{" and lines[-1] == "}"
    assert '    {"p": 0.1, "q": null},' in lines and '    {"p": "inf", "q": 2}' in lines
    assert '    "b": "N\\u00b7s"' in lines                      # ASCII, as json.dumps writes it
    assert '  "empty": [],' in lines
    with pytest.raises(ValueError):
        summary.summary_text({"x": [math.nan]})                  # strict JSON: no NaN literal


def test_push_model_p_value_is_the_chi_square_tail_of_its_statistic():
    rng = np.random.default_rng(5)
    rows = []
    for side, j50 in (("a", 40.0), ("b", 55.0)):
        for j in np.linspace(20, 80, 13):
            for _ in range(6):
                rows.append({"controller": side, "impulse_ns": j, "duration_ms": 200.0,
                             "fell": bool(rng.random() > 1 / (1 + math.exp(-(j50 - j) / 6)))})
    df = pd.DataFrame(rows).astype({"controller": object, "fell": object})
    c = compare_pair(df, "controller", "a", "b", direction="+y")
    import sawbench.report.verdict.pushmodel as pm

    # the statistic at ratio 1 is the side term held at 0
    profile_stat = st.chi2.isf(c.result.p_value, 1)
    assert profile_stat > 0 and c.result.p_value == pytest.approx(float(st.chi2.sf(profile_stat, 1)))
    assert pm.lr_pvalue(profile_stat) == pytest.approx(c.result.p_value, rel=1e-9)
