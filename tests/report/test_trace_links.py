"""The report's links to the traces of simulated trials that fell or were aborted."""
import pandas as pd

from sawbench.report.render.trace_links import MAX_LINKS, trace_links


def _records(rows):
    cols = ["campaign_id", "trial_id", "controller", "source", "status", "fell", "test"]
    return pd.DataFrame(rows, columns=cols)


def _touch(path):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"")
    return path


def test_links_falls_and_aborts_that_have_a_trace(tmp_path):
    traced, plain = tmp_path / "traced", tmp_path / "plain"
    plain.mkdir()
    for tid in ("push-a-r1", "push-a-r2", "push-a-r3"):
        _touch(traced / "traces" / f"{tid}.parquet")
    _touch(traced / "traces" / "push-a-r1.png")
    _touch(traced / "videos" / "push-a-r2.mp4")
    recs = _records([
        ("A", "push-a-r1", "single_contact", "sim", "done", True, "push"),      # fell, plot
        ("A", "push-a-r2", "single_contact", "sim", "aborted", None, "push"),   # aborted, video
        ("A", "push-a-r3", "single_contact", "sim", "done", False, "push"),     # traced, stood
        ("A", "push-a-r4", "single_contact", "sim", "done", True, "push"),      # fell, no trace
        ("A", "push-a-r5", "single_contact", "hardware", "done", True, "push"),  # not simulated
        ("B", "push-b-r1", "clock", "sim", "done", True, "push"),               # campaign without traces
    ])
    out = tmp_path / "report"
    out.mkdir()
    got = trace_links(recs, {"A": traced, "B": plain}, out)
    assert got["traced"] == 3 and got["more"] == 0
    assert got["rows"] == [
        {"trial_id": "push-a-r1", "controller": "single_contact", "what": "fell",
         "trace": "../traced/traces/push-a-r1.parquet", "plot": "../traced/traces/push-a-r1.png", "video": None},
        {"trial_id": "push-a-r2", "controller": "single_contact", "what": "aborted",
         "trace": "../traced/traces/push-a-r2.parquet", "plot": None, "video": "../traced/videos/push-a-r2.mp4"},
    ]


def test_no_traces_anywhere_gives_nothing(tmp_path):
    recs = _records([("A", "push-a-r1", "single_contact", "sim", "done", True, "push")])
    (tmp_path / "A").mkdir()
    assert trace_links(recs, {"A": tmp_path / "A"}, tmp_path) == {"rows": [], "more": 0, "traced": 0}
    assert trace_links(recs, {}, tmp_path) == {"rows": [], "more": 0, "traced": 0}


def test_more_falls_than_listed_are_counted(tmp_path):
    folder = tmp_path / "A"
    rows = []
    for i in range(MAX_LINKS + 5):
        tid = f"push-a-r{i:03d}"
        _touch(folder / "traces" / f"{tid}.parquet")
        rows.append(("A", tid, "single_contact", "sim", "done", True, "push"))
    got = trace_links(_records(rows), {"A": folder}, tmp_path)
    assert len(got["rows"]) == MAX_LINKS and got["more"] == 5 and got["traced"] == MAX_LINKS + 5
    assert [r["trial_id"] for r in got["rows"]] == sorted(r[1] for r in rows)[:MAX_LINKS]
