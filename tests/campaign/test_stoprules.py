"""The stop rules on hand-made schedules."""
from sawbench.campaign import Trial, trials_to_skip


def _row(order, cond, rep, force, rule, direction="+x", dur=200, ctrl="a"):
    return Trial(order=order, trial_id=f"{ctrl}-{cond}-r{rep}", test="push", protocol="p", controller=ctrl,
                 repeat=rep, condition_id=cond, direction=direction, force_n=force, duration_ms=dur, stop_rule=rule)


def _sched(rule):
    rows, o = [], 0
    for cond, force in (("c79", 79), ("c100", 100), ("c120", 120)):
        for rep in (1, 2, 3):
            o += 1
            rows.append(_row(o, cond, rep, force, rule))
    rows.append(_row(o + 1, "y79", 1, 79, rule, direction="+y"))
    return rows


def test_first_failure_skips_remaining_repeats_only():
    skip = trials_to_skip(_sched("first_failure"), {"a-c100-r1": False, "a-c100-r2": True})
    assert set(skip) == {"a-c100-r3"}
    assert "a-c100-r2 fell" in skip["a-c100-r3"]


def test_escalation_also_skips_stronger_impulses_same_direction_and_duration():
    skip = trials_to_skip(_sched("escalation"), {"a-c100-r1": True})
    assert set(skip) == {"a-c100-r2", "a-c100-r3", "a-c120-r1", "a-c120-r2", "a-c120-r3"}


def test_none_skips_nothing():
    assert trials_to_skip(_sched("none"), {"a-c79-r1": True}) == {}


def test_recorded_trials_are_never_skipped():
    skip = trials_to_skip(_sched("first_failure"), {"a-c79-r1": True}, recorded={"a-c79-r2"})
    assert set(skip) == {"a-c79-r3"}


def test_other_controller_unaffected():
    rows = _sched("first_failure") + [_row(20, "c79", 2, 79, "first_failure", ctrl="b")]
    skip = trials_to_skip(rows, {"a-c79-r1": True})
    assert "b-c79-r2" not in skip


def test_an_earlier_pending_repeat_is_not_skipped():
    # r2 fell while r1 (earlier in the run order) was not entered yet: r1 stays to be run, r3 is skipped
    skip = trials_to_skip(_sched("first_failure"), {"a-c100-r2": True})
    assert set(skip) == {"a-c100-r3"}
    skip = trials_to_skip(_sched("escalation"), {"a-c100-r2": True})
    assert "a-c100-r1" not in skip and {"a-c100-r3", "a-c120-r1"} <= set(skip)
