"""Every case of the hostile-input corpus (``cases.yaml``) gives its expected outcome.

The cases run once per module (``corpus.run_all``: most in this process, those marked
``own_process`` as processes two at a time meanwhile); each test then checks one case, so a
failure names the case, its verdict and the end of its output.
"""
from __future__ import annotations

import pytest

from hostile.corpus import MAX_RSS_MIB, counts, load_cases, run_all

CASES = load_cases()


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    return {o.case: o for o in run_all(tmp_path_factory.mktemp("hostile"))}


@pytest.mark.parametrize("case", CASES, ids=[c["id"] for c in CASES])
@pytest.mark.slow
def test_case(case, outcomes):
    o = outcomes[case["id"]]
    tail = "\n".join(o.output.strip().splitlines()[-8:])
    assert o.ok, f"{o.case}: {o.verdict} (exit {o.exit_code}, {o.seconds:.1f} s, {o.max_rss_mib:.0f} MiB)\n{tail}"
    assert o.own_process == bool(case.get("own_process"))
    if o.own_process:
        assert o.max_rss_mib < MAX_RSS_MIB


def test_counts_add_up_and_every_case_ran(outcomes):
    c = counts(list(outcomes.values()))
    assert c["cases"] == len(CASES) == sum(v for k, v in c.items() if k != "cases")
    assert c["tracebacks"] == c["hangs"] == 0


def test_the_runner_sees_a_traceback_and_a_wrong_message(tmp_path):
    """The verdicts can fail: a Python crash is a traceback, a wrong fragment is a wrong message."""
    from hostile.corpus import _verdict

    assert _verdict({"exit": 2, "message": "x"}, 1, "Traceback (most recent call last):", 100) == "traceback"
    assert _verdict({"exit": 2, "message": "alias bomb"}, 2, "error: something else", 100) == "wrong message"
    assert _verdict({"exit": 2, "message": "x"}, None, "", 100) == "hang"
    assert _verdict({"exit": 2, "message": "x"}, 2, "x", MAX_RSS_MIB + 1) == "memory"


def test_the_runner_sees_a_changed_campaign(tmp_path):
    """A command that stores a record where the case expects none is caught by the fingerprint,
    run in this process or in its own."""
    from hostile.corpus import base_campaign, run_case

    base = base_campaign(tmp_path / "base")
    case = {"id": "records-something", "cmd": "record {campaign} --trial push-a-+x-79N-400ms-r1 --set fell=no",
            "exit": 0, "message": ""}
    assert run_case(case, base, tmp_path).verdict == "changed the campaign"
    assert run_case(dict(case, changes=True), base, tmp_path).verdict == "works"
    assert run_case(dict(case, changes=True, records=2), base, tmp_path).verdict.startswith("3 records")
    own = run_case(dict(case, own_process=True), base, tmp_path)
    assert own.verdict == "changed the campaign" and own.own_process and own.max_rss_mib > 10


def test_a_traceback_in_this_process_is_seen(tmp_path, monkeypatch):
    """An exception escaping the command (a bug) is a traceback, as it would be in its own process."""
    import sawbench.records.progress as progress
    from hostile.corpus import base_campaign, run_case

    def boom(*_):
        raise RuntimeError("a bug")

    monkeypatch.setattr(progress, "progress_table", boom)  # what status calls
    base = base_campaign(tmp_path / "base")
    o = run_case({"id": "bug", "cmd": "status {campaign}", "exit": 0, "message": ""}, base, tmp_path)
    assert o.verdict == "traceback" and "RuntimeError: a bug" in o.output


def test_the_docs_state_the_corpus_counts():
    import re

    from hostile.corpus import REPO

    text = (REPO / "docs" / "robustness.md").read_text(encoding="utf-8")
    m = re.search(r"\*\*(\d+) cases: (\d+) clear errors .*?, (\d+) work as they should", text, re.S)
    assert m, "docs/robustness.md lost its corpus counts"
    works = sum(1 for c in CASES if c["exit"] == 0)
    assert tuple(map(int, m.groups())) == (len(CASES), len(CASES) - works, works)
