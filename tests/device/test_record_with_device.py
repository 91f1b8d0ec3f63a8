"""Pushes fired through the real firmware (simavr) in the interactive session: one push per
confirmed trial, and every fired pull kept, on its trial's record or as an orphan pull."""
from __future__ import annotations

import pytest

from sawbench.campaign import plan_campaign
from sawbench.device.record_hook import device_hook
from sawbench.records import Store, record_trial
from sawbench.records.session import run_session

from .conftest import after_release, board, connect

T1, T2 = "push-a-+x-78.45N-300ms-r1", "push-a-+x-78.45N-300ms-r2"


@pytest.fixture
def push_campaign(tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text('test: push\ndirections: ["+x"]\nforces: [{mass_kg: 8}]\ndurations_ms: [300]\n'
                 "trials_per_condition: 2\n")
    return plan_campaign([p], ["a"], tmp_path / "c")


def answers(*items):
    """An ``ask`` that answers in turn, then quits (the input ended)."""
    it = iter(items)
    return lambda q: next(it, "quit")


def pulls(emu) -> int:
    return sum(1 for e in emu.edges() if e.channel == "HOLD" and e.value == 1)


def run(campaign, emu, *items, dev=None):
    ask = answers(*items)
    with connect(emu.port) as opened:
        hook = device_hook(emu.port, ask=ask, applicator=dev or opened)
        return run_session(campaign, ask, device_hook=hook)


def records(campaign):
    with Store.open(campaign.path) as st:
        return sorted(st.current().values(), key=lambda r: r.trial_id), st.orphan_pulls()


def test_blank_lines_fire_nothing(push_campaign, emulator):
    # printf '\n\n\n\n' | sawbench record DIR --device PORT
    assert run(push_campaign, emulator, "", "", "", "") == 0
    assert pulls(emulator) == 0
    assert records(push_campaign) == ([], [])


def test_one_push_per_confirmed_trial_whatever_else_is_typed(push_campaign, emulator):
    # a stray Enter before and after 'fire', a blank answer to "Did it fall?": asked again, never fired again
    n = run(push_campaign, emulator, "", "yes please", "fire", "", "", "no", "", "first push",
            "fire", "no", "2", "")
    assert n == 2 and pulls(emulator) == 2
    recs, orphans = records(push_campaign)
    assert [r.fell for r in recs] == [False, False] and [r.steps_taken for r in recs] == [None, 2]
    assert orphans == []
    for r in recs:
        # no load cell: commanded and MCU values are kept as such, nothing is "measured"
        assert r.commanded_duration_ms == 300
        assert r.mcu_edge_interval_ms == pytest.approx(300, abs=0.02)
        assert r.measured_duration_ms is None and r.measured_force_n is None
        assert "load cell" in r.not_measured_reason


def test_a_pull_whose_trial_is_skipped_or_taken_again_is_kept(push_campaign, emulator_hx711):
    emulator_hx711.load(78.45)
    with connect(emulator_hx711.port) as dev:
        dev.set_load_cell_calibration(1000)
        # fired, then 'again' (the rope slipped): kept; fired again, recorded; the second trial
        # fired and skipped: kept; then the input ends
        n = run(push_campaign, emulator_hx711, "fire", "again", "fire", "no", "", "", "fire", "skip", dev=dev)
    assert n == 1 and pulls(emulator_hx711) == 3
    recs, orphans = records(push_campaign)
    assert [r.trial_id for r in recs] == [T1] and recs[0].measured_force_n == pytest.approx(78.45, abs=0.05)
    assert [(o["trial_id"], o["reason"]) for o in orphans] == [
        (T1, "the trial is taken again"), (T2, "the trial was left pending")]
    for o in orphans:
        record = o["pull"]["record"]
        assert record["measured_force_n"] == pytest.approx(78.45, abs=0.05)  # the load cell's record, whole
        assert record["commanded_duration_ms"] == 300 and o["pull"]["seq"] in (1, 3)
        device = o["pull"]["device"]  # the applicator's whole record: samples, onset, end, boot nonce
        assert device["samples"] > 50 and device["load_onset_ms"] is not None and device["boot"]
        assert o["fired_at"].endswith("+00:00")


def test_a_trial_that_cannot_be_stored_keeps_its_pull(push_campaign, emulator):
    def recorded_elsewhere(q):  # someone records the trial in the browser while the robot is pushed
        if q.startswith("Did it fall"):
            try:
                record_trial(push_campaign, T1, {"fell": "yes"})
            except Exception:
                pass
        return next(script, "quit")
    script = iter(["fire", "no", "", "", "skip"])
    with connect(emulator.port) as dev:
        hook = device_hook(emulator.port, ask=recorded_elsewhere, applicator=dev)
        n = run_session(push_campaign, recorded_elsewhere, device_hook=hook)
    assert n == 0 and pulls(emulator) == 1
    recs, orphans = records(push_campaign)
    # the other operator's record stands (and its stop rule)
    assert [(r.trial_id, r.status, r.fell) for r in recs] == [(T1, "done", True), (T2, "not_run", None)]
    assert len(orphans) == 1 and orphans[0]["trial_id"] == T1 and orphans[0]["pull"]["seq"] == 1


def test_a_reset_during_the_pull_records_what_is_known(push_campaign, firmware_built):
    with board(firmware_built) as emu:
        with connect(emu.port) as dev:
            resetter = after_release(emu, 100, lambda: emu.reset("WATCHDOG"))
            n = run(push_campaign, emu, "fire", "yes", "", "the board reset", dev=dev)
            resetter.join()
    assert n == 1 and pulls(emu) == 1
    recs, orphans = records(push_campaign)
    assert recs[0].fell is True and recs[0].commanded_duration_ms == 300
    assert "record of this pull was lost" in recs[0].not_measured_reason and "reset" in recs[0].not_measured_reason
    assert orphans == []  # the record carries it


def test_measured_fields_from_a_direct_fire_validate_like_typed_ones(push_campaign, emulated_device):
    with connect(emulated_device) as dev:
        result = dev.fire(300, arm=True)
    stored = record_trial(push_campaign, T1, {"fell": "yes"}, measured=result.record_fields())
    assert stored[0].mcu_edge_interval_ms == pytest.approx(300, abs=0.02)
    assert stored[0].measured_duration_ms is None
    # the fall stops the condition: the second repeat is not run
    assert [r.status for r in stored] == ["done", "not_run"]


def test_session_with_a_calibrated_load_cell_stores_what_it_measured(push_campaign, emulator_hx711):
    emulator_hx711.load(78.45)  # 8 kg · 9.80665 m/s², what the bridge's load cell reads while pulling
    with connect(emulator_hx711.port) as dev:
        dev.set_load_cell_calibration(1000)
        n = run(push_campaign, emulator_hx711, "fire", "no", "", "", "fire", "no", "", "", dev=dev)
    assert n == 2
    recs, _ = records(push_campaign)
    for r in recs:
        assert r.not_measured_reason is None
        assert r.measured_force_n == pytest.approx(78.45, abs=0.05)
        assert r.mean_force_n == pytest.approx(78.45, abs=0.05)
        assert r.measured_duration_ms == pytest.approx(300, abs=12.5)  # 80 samples/s
        assert r.measured_impulse_ns == pytest.approx(78.45 * 0.3, rel=0.06)
        assert r.commanded_duration_ms == 300 and r.mcu_edge_interval_ms == pytest.approx(300, abs=0.02)


def test_the_command_line_fires_nothing_on_blank_lines_and_once_on_fire(push_campaign, emulator):
    """``printf '\\n\\n\\n\\n' | sawbench record DIR --device PORT``, then one confirmed trial."""
    from typer.testing import CliRunner

    from sawbench.cli.main import app

    cmd = ["record", str(push_campaign.path), "--device", emulator.port]
    blank = CliRunner().invoke(app, cmd, input="\n\n\n\n")
    assert blank.exit_code == 0, blank.output
    assert "nothing fired" in blank.output and "recorded 0 trial(s)" in blank.output
    assert pulls(emulator) == 0
    once = CliRunner().invoke(app, cmd, input="\nfire\n\nno\n\n\n")
    assert once.exit_code == 0, once.output
    assert "recorded 1 trial(s)" in once.output and pulls(emulator) == 1
    recs, orphans = records(push_campaign)
    assert [r.trial_id for r in recs] == [T1] and orphans == []
