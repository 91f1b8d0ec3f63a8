"""A push fired through the real firmware (simavr) and its measured timing recorded."""
from __future__ import annotations

import pytest

from sawbench.campaign import plan_campaign
from sawbench.device import ImpulseApplicator
from sawbench.device.record_hook import device_hook
from sawbench.records import Store, record_trial
from sawbench.records.session import run_session


@pytest.fixture
def push_campaign(tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text('test: push\ndirections: ["+x"]\nforces: [{mass_kg: 8}]\ndurations_ms: [300]\n'
                 "trials_per_condition: 2\n")
    return plan_campaign([p], ["a"], tmp_path / "c")


def test_interactive_session_fires_and_stores_the_measured_duration(push_campaign, emulated_device):
    answers = iter(["", "no", "", "first push", "", "no", "2", ""])
    with ImpulseApplicator.open(emulated_device) as dev:
        hook = device_hook(emulated_device, ask=lambda q: next(answers), applicator=dev)
        n = run_session(push_campaign, lambda q: next(answers), device_hook=hook)
    assert n == 2
    with Store.open(push_campaign.path) as st:
        recs = sorted(st.current().values(), key=lambda r: r.trial_id)
    assert [r.fell for r in recs] == [False, False]
    assert [r.steps_taken for r in recs] == [None, 2]
    for r in recs:
        # timed by the firmware's 1 kHz timer: exactly the set duration, within its 1 ms resolution
        assert r.measured_duration_ms == pytest.approx(300, abs=1.0)


def test_measured_fields_from_a_direct_fire_validate_like_typed_ones(push_campaign, emulated_device):
    with ImpulseApplicator.open(emulated_device) as dev:
        result = dev.fire(300, arm=True)
    stored = record_trial(push_campaign, "push-a-+x-78.45N-300ms-r1", {"fell": "yes"}, extra=result.record_fields())
    assert stored[0].measured_duration_ms == pytest.approx(300, abs=1.0)
    # the fall stops the condition: the second repeat is not run
    assert [r.status for r in stored] == ["done", "not_run"]
