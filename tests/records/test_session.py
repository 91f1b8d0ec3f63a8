"""The interactive walk: skips, markup in answers, and the stop rule's count."""
from __future__ import annotations

import io

from rich.console import Console

from sawbench.records import Store
from sawbench.records.session import run_session


def _console() -> tuple[Console, io.StringIO]:
    out = io.StringIO()
    return Console(file=out, width=100), out


def test_skips_after_a_recorded_trial_leave_both_pending_and_go_on(small_campaign):
    # record one, skip two, record the next: the skipped ones stay pending (a second skip once crashed)
    answers = iter(["no", "", "", "skip", "skip", "no", "", ""])  # fell, steps, notes per trial
    console, out = _console()
    n = run_session(small_campaign, lambda q: next(answers), console, limit=2)
    assert n == 2
    with Store.open(small_campaign.path) as st:
        recorded = st.recorded_ids()
    order = [t.trial_id for t in sorted(small_campaign.schedule, key=lambda t: t.order)]
    assert recorded == {order[0], order[3]}
    assert out.getvalue().count("left pending") == 2


def test_markup_in_an_answer_is_shown_as_typed(small_campaign):
    answers = iter(["[/x] maybe", "no", "", "[bold]slipped[/bold]"])  # fell (refused), fell, steps, notes
    console, out = _console()
    run_session(small_campaign, lambda q: next(answers), console, limit=1)
    assert "[/x] maybe" in out.getvalue()  # the refusal quotes the answer, brackets and all
    with Store.open(small_campaign.path) as st:
        (rec,) = [st.latest(t) for t in st.recorded_ids()]
    assert rec.notes == "[bold]slipped[/bold]"


def test_the_walk_says_how_to_stop_and_q_stops_keeping_what_was_entered(small_campaign):
    answers = iter(["no", "", "", "q"])  # the first trial recorded, then q at the second's first question
    console, out = _console()
    n = run_session(small_campaign, lambda q: next(answers), console)
    assert n == 1
    text = out.getvalue()
    assert text.index("q stops") < text.index("stopped; resume with the same command")
    with Store.open(small_campaign.path) as st:
        assert len(st.recorded_ids()) == 1
