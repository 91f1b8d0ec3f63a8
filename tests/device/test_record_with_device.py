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
        # no load cell: commanded and MCU values are kept as such, nothing is "measured"
        assert r.commanded_duration_ms == 300
        assert r.mcu_edge_interval_ms == pytest.approx(300, abs=0.02)
        assert r.measured_duration_ms is None and r.measured_force_n is None
        assert "load cell" in r.not_measured_reason


def test_measured_fields_from_a_direct_fire_validate_like_typed_ones(push_campaign, emulated_device):
    with ImpulseApplicator.open(emulated_device) as dev:
        result = dev.fire(300, arm=True)
    stored = record_trial(push_campaign, "push-a-+x-78.45N-300ms-r1", {"fell": "yes"}, measured=result.record_fields())
    assert stored[0].mcu_edge_interval_ms == pytest.approx(300, abs=0.02)
    assert stored[0].measured_duration_ms is None
    # the fall stops the condition: the second repeat is not run
    assert [r.status for r in stored] == ["done", "not_run"]


def test_session_with_a_calibrated_load_cell_stores_what_it_measured(push_campaign, emulator_hx711):
    emulator_hx711.load(78.45)  # 8 kg · 9.80665 m/s², what the bridge's load cell reads while pulling
    answers = iter(["", "no", "", "", "", "no", "", ""])
    with ImpulseApplicator.open(emulator_hx711.port) as dev:
        dev.set_load_cell_calibration(1000)
        hook = device_hook(emulator_hx711.port, ask=lambda q: next(answers), applicator=dev)
        n = run_session(push_campaign, lambda q: next(answers), device_hook=hook)
    assert n == 2
    with Store.open(push_campaign.path) as st:
        recs = sorted(st.current().values(), key=lambda r: r.trial_id)
    for r in recs:
        assert r.not_measured_reason is None
        assert r.measured_force_n == pytest.approx(78.45, abs=0.05)
        assert r.mean_force_n == pytest.approx(78.45, abs=0.05)
        assert r.measured_duration_ms == pytest.approx(300, abs=12.5)  # 80 samples/s
        assert r.measured_impulse_ns == pytest.approx(78.45 * 0.3, rel=0.06)
        assert r.commanded_duration_ms == 300 and r.mcu_edge_interval_ms == pytest.approx(300, abs=0.02)
