"""The outcome form is generated from the record models; refusals are placed at their fields."""
from __future__ import annotations

import pytest

from sawbench.campaign import load_campaign
from sawbench.errors import ValidationError
from sawbench.records import OUTCOME_FIELDS, Entry, prepare_entry
from sawbench.serve.forms import explain, outcome_fields, record_values


def test_push_form_follows_the_record_model():
    fields = {f.name: f for f in outcome_fields("push")}
    assert list(fields) == OUTCOME_FIELDS["push"]  # the walk asks fell, steps_taken first: same order here
    assert fields["fell"].kind == "yesno" and fields["fell"].required and fields["fell"].primary
    assert fields["fell"].choices == ["yes", "no"]
    # PushRecord.steps_taken: Optional[int], ge=0, le=100
    assert fields["steps_taken"].kind == "integer" and not fields["steps_taken"].required
    assert fields["steps_taken"].hint == "blank if not counted; 0 to 100"
    assert fields["steps_taken"].input_mode == "numeric"
    # measured by the applicator, not asked by the walk: offered, but as secondary
    assert fields["measured_force_n"].kind == "number" and not fields["measured_force_n"].primary
    assert fields["measured_force_n"].hint.endswith("0 to 5000")
    assert fields["measured_duration_ms"].label == "Measured pull duration (ms)"


def test_rotation_and_walk_forms():
    rot = [f.name for f in outcome_fields("rotation")]
    assert rot == ["actual_rotation_deg", "angle_error_deg", "drift_m"]
    req = {f.name: f.required for f in outcome_fields("rotation")}
    assert req == {"actual_rotation_deg": False, "angle_error_deg": False, "drift_m": True}
    walk = {f.name: f for f in outcome_fields("velocity")}
    assert walk["distance_m"].required and walk["distance_m"].kind == "number"
    assert set(walk) == set(OUTCOME_FIELDS["velocity"])


def _refusal(campaign, tid, values, current=None):
    with pytest.raises(ValidationError) as exc:
        prepare_entry(campaign, Entry(tid, values), current)
    row = campaign.trial(tid)
    return explain(row, values, exc.value, correction=current is not None,
                   reason=values.get("reason", ""))


def test_errors_are_placed_at_their_fields(push_campaign):
    c = load_campaign(push_campaign)
    tid = "push-a-+x-79N-200ms-r1"
    e = _refusal(c, tid, {"fell": "maybe", "steps_taken": "2.5"})
    assert set(e.fields) == {"fell", "steps_taken"} and not e.general
    assert "yes/no" in e.fields["fell"][0] and "whole number" in e.fields["steps_taken"][0]
    # range of the record model
    e = _refusal(c, tid, {"fell": "no", "steps_taken": "101"})
    assert list(e.fields) == ["steps_taken"] and "100" in e.fields["steps_taken"][0]
    # required outcome missing (model validator): attached to fell
    e = _refusal(c, tid, {"steps_taken": "1"})
    assert list(e.fields) == ["fell"]
    # suspicious (seconds for milliseconds): at the field, and flagged as overridable
    e = _refusal(c, tid, {"fell": "no", "measured_duration_ms": "0.2"})
    assert list(e.fields) == ["measured_duration_ms"] and e.suspicious
    # a field that is no outcome of a push: about the form, not any field
    e = _refusal(c, tid, {"fell": "no", "drift_m": "1"})
    assert not e.fields and "drift_m" in e.general[0]


def test_rotation_disagreement_is_placed(mixed_campaign):
    c = load_campaign(mixed_campaign)
    tid = next(r.trial_id for r in c.schedule if r.test == "rotation")
    commanded = c.trial(tid).commanded_rotation_deg  # 0.5 rad/s * 5 s = 143.2 deg
    assert commanded == pytest.approx(143.239, abs=0.01)
    e = _refusal(c, tid, {"actual_rotation_deg": "140", "angle_error_deg": "10", "drift_m": "0"})
    assert "angle_error_deg" in e.fields and "disagrees" in e.fields["angle_error_deg"][0]
    e = _refusal(c, tid, {"actual_rotation_deg": "140", "drift_m": "30"})
    assert "drift_m" in e.fields  # outside the model's 0..20 m, or implausible (cm?)


def test_record_values_round_trip(push_campaign):
    c = load_campaign(push_campaign)
    rec = prepare_entry(c, Entry("push-a-+x-79N-200ms-r1", {"fell": "yes", "steps_taken": "3", "notes": "slipped"}),
                        None)
    assert record_values(rec) == {"fell": "yes", "steps_taken": "3", "status": "done", "notes": "slipped"}
    again = prepare_entry(c, Entry("push-a-+x-79N-200ms-r1", record_values(rec)), None)
    assert (again.fell, again.steps_taken, again.notes) == (True, 3, "slipped")
