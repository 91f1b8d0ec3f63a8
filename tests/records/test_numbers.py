"""One number rule for every entry path (``--set``, the walk, the import, the form): ASCII digits,
one decimal separator, grouped digits refused naming both readings unless the field's limits
leave only one, over-long numbers refused without being echoed."""
from __future__ import annotations

import pytest

from sawbench.errors import ValidationError
from sawbench.records import import_results, record_trial
from sawbench.records.outcome import parse_number


@pytest.mark.parametrize("text, value", [("0,25", 0.25), ("1,5", 1.5), ("0.250", 0.25), ("1.2000", 1.2),
                                         ("-3,75", -3.75), ("12", 12.0), ("1e3", 1000.0), (".5", 0.5),
                                         ("2,", 2.0), ("0,001", 0.001)])
def test_one_decimal_separator_is_read_as_one(text, value):
    assert parse_number(text, "x") == value


@pytest.mark.parametrize("text, readings", [("1.200", "type 1.2 or 1200"), ("1,200", "type 1.2 or 1200"),
                                            ("12,500", "type 12.5 or 12500"), ("-1.000", "type -1 or -1000"),
                                            ("999.999", "type 999.999 or 999999")])
def test_digits_grouped_in_threes_are_ambiguous_and_both_readings_are_named(text, readings):
    with pytest.raises(ValueError, match="ambiguous") as err:
        parse_number(text, "measured_force_n")
    assert readings in str(err.value)


@pytest.mark.parametrize("text, typed", [("1 200", "1200"), ("1\u00a0200", "1200"), ("1\u202f200", "1200"),
                                         ("12.500.000", "12500000"), ("1,200,000", "1200000"),
                                         ("1.200,5", "1200.5"), ("1,200.5", "1200.5"), ("1 200,5", "1200.5")])
def test_a_grouping_separator_is_refused_with_the_number_to_type(text, typed):
    with pytest.raises(ValueError, match=f"grouping separator; type {typed}$"):
        parse_number(text, "x")


@pytest.mark.parametrize("text, kwargs, value", [
    ("1.200", {"maximum": 1000}, 1.2),            # 1200 is beyond the field's limit
    ("1.200", {"minimum": 0, "maximum": 100, "integer": True}, None),  # 1.2 is no whole number, 1200 too big
    ("1.200", {"integer": True}, 1200),           # 1.2 is no whole number
    ("-1,200", {"minimum": -1000, "maximum": 1000}, -1.2),
])
def test_the_field_decides_when_only_one_reading_is_valid(text, kwargs, value):
    if value is None:
        with pytest.raises(ValueError, match="ambiguous"):
            parse_number(text, "x", **kwargs)
    else:
        assert parse_number(text, "x", **kwargs) == value


@pytest.mark.parametrize("text", ["١٢", "１２", "۱۲", "१२", "1٫5"])
def test_only_ascii_digits_are_read(text):
    with pytest.raises(ValueError):
        parse_number(text, "x")
    assert float("١٢") == 12  # what Python alone would have accepted


def test_an_over_long_number_is_refused_without_echoing_it():
    with pytest.raises(ValueError, match=r"is too long for a number \(more than 40 characters\)") as err:
        parse_number("1" * 5000, "steps_taken", integer=True)
    assert len(str(err.value)) < 200 and "5,000 characters" in str(err.value)
    with pytest.raises(ValueError, match="too small to be stored"):
        parse_number("1e-400", "x")
    with pytest.raises(ValueError, match="finite"):
        parse_number("1e400", "x")


def test_every_entry_path_reads_numbers_the_same_way(small_campaign, tmp_path):
    tid = "push-a-+x-79N-200ms-r1"
    with pytest.raises(ValidationError, match="type 1.2 or 1200"):
        record_trial(small_campaign, tid, {"fell": "no", "measured_force_n": "1.200"})
    csv = tmp_path / "r.csv"
    csv.write_text(f"trial_id,fell,measured_force_n\n{tid},no,1.200\n")
    with pytest.raises(ValidationError, match="type 1.2 or 1200"):
        import_results(small_campaign, csv)
    csv.write_text(f"trial_id,fell,measured_force_n\n{tid},no,\"78,5\"\n")
    assert import_results(small_campaign, csv).stored[0].measured_force_n == 78.5


def test_a_walk_distance_of_three_decimals_is_read_as_metres(tmp_path):
    from paths import PROTOCOLS
    from sawbench.campaign import plan_campaign

    c = plan_campaign([PROTOCOLS / "velocity.yaml"], ["a"], tmp_path / "c")
    rec = record_trial(c, "velocity-a-1mps-0mps-10s-r1", {"distance_m": "9.620"})[0]
    assert rec.distance_m == 9.62  # 9620 m is beyond the field's limit of 1000 m
