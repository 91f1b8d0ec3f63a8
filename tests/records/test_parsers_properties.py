"""Property-based tests of every parser: bad input gives a clear sawbench error, never a traceback."""
from __future__ import annotations

import csv

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sawbench.errors import SawbenchError, ValidationError
from sawbench.protocols import parse_protocol
from sawbench.records import Store, import_results, record_trial
from sawbench.records.outcome import parse_outcome

FIELDS = ["fell", "steps_taken", "measured_force_n", "measured_duration_ms", "angle_error_deg",
          "actual_rotation_deg", "drift_m", "distance_m", "lateral_offset_m", "positive_work_j", "status",
          "notes", "bogus"]
values = st.one_of(st.text(max_size=12), st.floats(allow_nan=True, allow_infinity=True).map(str),
                   st.integers(-10**6, 10**6).map(str), st.sampled_from(["yes", "no", "nan", "1e400", "", " "]))


@given(st.sampled_from(["push", "rotation", "velocity", "energy"]), st.dictionaries(st.sampled_from(FIELDS), values))
def test_parse_outcome_only_value_errors(test, given_values):
    try:
        out = parse_outcome(test, given_values)
    except ValueError as exc:
        assert str(exc)
        return
    for v in out.values():
        assert v == v  # no NaN gets through


yaml_docs = st.one_of(
    st.text(max_size=200),
    st.builds(lambda kind, body: f"test: {kind}\n{body}", st.sampled_from(["push", "rotation", "velocity",
                                                                          "energy", "jump"]),
              st.text(alphabet="abcdefghijklmnopqrstuvwxyz_:[]{}-, 0123456789.\n", max_size=150)))


@settings(max_examples=300)
@given(yaml_docs)
def test_protocol_parser_never_crashes(text):
    try:
        parse_protocol(text, "fuzz.yaml")
    except ValidationError as exc:
        assert "fuzz.yaml" in str(exc)


@settings(max_examples=60, suppress_health_check=[HealthCheck.function_scoped_fixture], deadline=None)
@given(st.dictionaries(st.sampled_from(FIELDS), values, max_size=4))
def test_record_refuses_cleanly_and_stores_only_valid(small_campaign, given_values):
    tid = "push-b--y-117.68N-400ms-r3"
    with Store.open(small_campaign.path) as s:
        before = s.count()
        current = s.latest(tid)
    try:
        stored = record_trial(small_campaign, tid, given_values, reason="fuzz" if current else None)
    except SawbenchError as exc:
        assert str(exc)
        with Store.open(small_campaign.path) as s:
            assert s.count() == before
        return
    assert stored[0].trial_id == tid and stored[0].version == (current.version + 1 if current else 1)


@settings(max_examples=40, suppress_health_check=[HealthCheck.function_scoped_fixture], deadline=None)
@given(st.lists(st.lists(st.one_of(values, st.sampled_from(["push-a-+x-79N-200ms-r1", "push-a--y-79N-200ms-r2"])),
                         min_size=1, max_size=5), max_size=6),
       st.lists(st.sampled_from(["trial_id", "fell", "drift_m", "notes", "status", "wat"]), min_size=1, max_size=5))
def test_import_never_crashes(small_campaign, tmp_path_factory, rows, header):
    path = tmp_path_factory.mktemp("imp") / "r.csv"
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    with Store.open(small_campaign.path) as s:
        before = s.count()
    try:
        import_results(small_campaign, path, reason="fuzz")
    except SawbenchError as exc:
        assert str(exc)
        with Store.open(small_campaign.path) as s:
            assert s.count() == before
