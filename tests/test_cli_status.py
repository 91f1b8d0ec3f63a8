"""``status``, ``history`` and ``plan`` as people read them: 80 columns, local times, the next command."""
from __future__ import annotations

import json
import re
import time
from datetime import datetime, timedelta

import pytest

from cli_run import run_cli
from sawbench.campaign import plan_campaign

PUSH = """\
test: push
name: push
directions: ["+x"]
forces: [{force_n: 79}, {force_n: 120}]
durations_ms: [200]
trials_per_condition: 5
stop_rule: first_failure
"""
ROTATION = "test: rotation\nname: rotation\nomega_rad_s: 0.5\ndurations_s: [5]\ntrials: 3\n"
VELOCITY = "test: velocity\nname: velocity\ntrials: 2\n"
FIRST = "push-baseline-+x-79N-200ms-r1"


_main = run_cli


@pytest.fixture
def campaign(tmp_path):
    """Push (10 trials per controller), rotation (3) and velocity (2) for two long-named controllers."""
    for name, text in (("push", PUSH), ("rotation", ROTATION), ("velocity", VELOCITY)):
        (tmp_path / f"{name}.yaml").write_text(text)
    return plan_campaign([tmp_path / f"{n}.yaml" for n in ("push", "rotation", "velocity")],
                         ["baseline", "quick_v2"], tmp_path / "c")


@pytest.fixture
def local_zone(monkeypatch):
    """This process's local time zone set to India (UTC+05:30 all year), restored afterwards."""
    monkeypatch.setenv("TZ", "Asia/Kolkata")
    time.tzset()
    yield timedelta(hours=5, minutes=30)
    monkeypatch.undo()
    time.tzset()


def _blocks(out):
    """The status output cut into its per-test blocks: {test: text}."""
    parts = re.split(r"^(\w+): (\d+) of (\d+) done$", out, flags=re.M)
    return {parts[i]: (int(parts[i + 1]), int(parts[i + 2]), parts[i + 3]) for i in range(1, len(parts), 4)}


def _rows(text):
    """The table rows of a status block: {controller: [counts]}."""
    return {line.split()[0]: [int(x) for x in line.split()[1:]] for line in text.splitlines()
            if line.startswith(("baseline", "quick_v2"))}


def test_status_at_80_columns_cuts_nothing(campaign, capsys, monkeypatch):
    d = str(campaign.path)
    code, out, _ = _main(["record", d, "-t", FIRST, "--set", "fell=yes"], capsys)
    assert code == 0
    monkeypatch.setenv("COLUMNS", "80")
    code, out, _ = _main(["status", d], capsys)
    assert code == 0 and "…" not in out
    assert max(len(line) for line in out.splitlines()) <= 80
    blocks = _blocks(out)
    assert list(blocks) == ["push", "rotation", "velocity"]  # the campaign's order
    # push: the fall on r1 of 79 N makes the stop rule skip r2..r5 of that condition
    done, total, text = blocks["push"]
    assert (done, total) == (1, 20)
    assert text.split("\n")[1].split() == ["controller", "done", "pending", "not", "run", "aborted", "invalid",
                                          "total", "falls"]
    # done, pending, not run, aborted, invalid, total, falls
    assert _rows(text) == {"baseline": [1, 5, 4, 0, 0, 10, 1], "quick_v2": [0, 10, 0, 0, 0, 10, 0]}
    done, total, text = blocks["rotation"]
    assert (done, total) == (0, 6) and "falls" not in text  # falls belong to push only
    assert _rows(text) == {"baseline": [0, 3, 0, 0, 0, 3], "quick_v2": [0, 3, 0, 0, 0, 3]}


def test_status_narrower_than_a_table_prints_lines(campaign, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "40")
    code, out, _ = _main(["status", str(campaign.path)], capsys)
    assert code == 0 and "…" not in out
    assert max(len(line) for line in out.splitlines()) <= 40
    push = _blocks(out)["push"][2]
    joined = " ".join(push.split())  # the wrapped lines put back together
    assert ("baseline: done 0, pending 10, not run 0, aborted 0, invalid 0, total 10, falls 0" in joined)
    assert "quick_v2: done 0, pending 10," in joined


def test_history_is_a_table_in_local_time(campaign, capsys, monkeypatch, local_zone):
    d = str(campaign.path)
    assert _main(["record", d, "-t", FIRST, "--set", "fell=no", "--set", "steps_taken=2"], capsys)[0] == 0
    assert _main(["record", d, "-t", FIRST, "--set", "fell=yes", "--operator", "sam",
                  "--reason", "the video shows a fall after the recovery window was misjudged"], capsys)[0] == 0
    code, out, _ = _main(["history", d, FIRST, "--json"], capsys)
    stored = [json.loads(line) for line in out.splitlines()]
    assert [r["version"] for r in stored] == [1, 2]
    monkeypatch.setenv("COLUMNS", "80")
    code, out, _ = _main(["history", d, FIRST], capsys)
    assert code == 0 and "…" not in out and max(len(line) for line in out.splitlines()) <= 80
    assert not out.lstrip().startswith("{")
    for r in stored:  # the stored UTC time, shifted by hand to UTC+05:30
        utc = datetime.fromisoformat(r["recorded_at"].replace("Z", "+00:00"))
        local = (utc.replace(tzinfo=None) + local_zone).strftime("%Y-%m-%d %H:%M:%S")
        assert f"{local} IST" in out
        assert utc.strftime("%Y-%m-%d %H:%M:%S") not in out
    lines = out.splitlines()
    assert lines[0].strip() == FIRST
    assert lines[1].split()[:6] == ["v", "recorded", "(local", "time)", "status", "operator"]
    v1 = next(line for line in lines if line.startswith("v1 "))
    v2 = next(line for line in lines if line.startswith("v2 "))
    assert "fell=no" in v1 and "sam" in v2 and "fell=yes" in v2
    assert "steps_taken=2" in out
    assert " ".join(out.split()).count("the video shows a fall") == 1


def test_history_json_is_the_stored_records(campaign, capsys):
    from sawbench.records import Store
    d = str(campaign.path)
    _main(["record", d, "-t", FIRST, "--set", "fell=yes"], capsys)
    code, out, _ = _main(["history", d, FIRST, "--json"], capsys)
    with Store.open(campaign.path) as store:
        expected = [json.loads(r.model_dump_json()) for r in store.history(FIRST)]
    assert code == 0 and [json.loads(line) for line in out.splitlines()] == expected
    assert expected[0]["recorded_at"].endswith("Z")  # stored and printed in UTC
    # a trial without a record: no JSON line, the note on stderr
    code, out, err = _main(["history", d, "push-quick_v2-+x-79N-200ms-r3", "--json"], capsys)
    assert code == 0 and out == "" and "no record yet" in err
    code, out, _ = _main(["history", d, "push-quick_v2-+x-120N-200ms-r3"], capsys)
    assert out.strip() == "push-quick_v2-+x-120N-200ms-r3: no record yet (pending)"


def test_plan_ends_with_the_next_command(tmp_path, capsys):
    (tmp_path / "push.yaml").write_text(PUSH)
    out_dir = tmp_path / "lab c"
    code, out, _ = _main(["plan", str(tmp_path / "push.yaml"), "-c", "a", "-c", "b", "--out", str(out_dir)],
                         capsys)
    assert code == 0
    lines = out.rstrip("\n").splitlines()
    quoted = "'" + str(out_dir) + "'"  # a folder name with a space, quoted for the shell
    assert lines[-1] == f"  sawbench record {quoted}"
    assert "run_order.html" in out and (out_dir / "sheets" / "run_order.html").exists()
    pytest.importorskip("fastapi")
    assert f"  sawbench serve {quoted} --host 0.0.0.0" in lines
