"""The report's folder: built aside and swapped in whole; an interrupted report leaves the old one."""
from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import pytest

from sawbench.errors import ValidationError
from sawbench.report import build_report_from_records
from sawbench.report import output

from .conftest import load_golden

WHEN = datetime(2025, 4, 1, tzinfo=timezone.utc)


def _tree(folder: Path) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_the_report_lands_whole_with_its_manifest_and_no_staging_left(tmp_path):
    result = build_report_from_records(load_golden(), tmp_path / "rep", generated_at=WHEN)
    assert result.html == tmp_path / "rep" / "report.html" and result.html.is_file()
    assert all(p.is_file() and tmp_path / "rep" in p.parents for p in result.figures)
    listed = set((tmp_path / "rep" / output.MANIFEST).read_text().split())
    assert listed == set(_tree(tmp_path / "rep")) - {output.MANIFEST}
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]


def test_a_failed_report_leaves_the_previous_one_untouched(tmp_path, monkeypatch):
    out = tmp_path / "rep"
    build_report_from_records(load_golden(), out, generated_at=WHEN)
    before = _tree(out)

    from sawbench.report.render import html

    def broken(*a, **k):
        raise KeyboardInterrupt  # as Ctrl-C would, in the last step
    monkeypatch.setattr(html, "render_report", broken)
    with pytest.raises(KeyboardInterrupt):
        build_report_from_records(load_golden(), out, generated_at=datetime(2026, 1, 1, tzinfo=timezone.utc))
    assert _tree(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]


def test_a_folder_with_other_files_is_refused_and_kept(tmp_path):
    out = tmp_path / "rep"
    build_report_from_records(load_golden(), out, generated_at=WHEN)
    (out / "my notes.txt").write_text("mine")
    with pytest.raises(ValidationError, match=r"holds files a report did not write \(my notes.txt\)"):
        build_report_from_records(load_golden(), out, generated_at=WHEN)
    assert (out / "my notes.txt").read_text() == "mine"
    other = tmp_path / "photos"
    other.mkdir()
    (other / "a.jpg").write_bytes(b"jpeg")
    with pytest.raises(ValidationError, match="a.jpg"):
        build_report_from_records(load_golden(), other, generated_at=WHEN)
    assert (other / "a.jpg").read_bytes() == b"jpeg"


@pytest.mark.slow
def test_ctrl_c_during_a_real_report_leaves_the_old_report(tmp_path):
    """SIGINT at several moments of ``sawbench report`` on a campaign: the old report or the new one, whole."""
    from sawbench.campaign import plan_campaign
    from sawbench.records.api import Entry, write_entries

    from paths import PROTOCOLS

    camp = plan_campaign([PROTOCOLS / "push.yaml"], ["a", "b"], tmp_path / "c", seed=2)
    entries = [Entry(t.trial_id, {"fell": "no" if (t.impulse_ns < 60) == (t.controller == "a") else "yes"})
               for t in camp.schedule if t.repeat == 1]
    write_entries(camp, entries)
    out = tmp_path / "rep"
    cmd = [sys.executable, "-m", "sawbench.cli.main", "report", str(camp.path), "--out", str(out)]
    env = dict(os.environ, COLUMNS="120")
    assert subprocess.run(cmd, capture_output=True, env=env).returncode == 0
    old = _tree(out)
    for delay in (0.5, 1.5, 2.5, 4.0):
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        text = proc.communicate(timeout=300)[0].decode()
        assert "Traceback" not in text, text
        now = _tree(out)
        assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".rep")] == []
        if now != old:  # it had finished (Ctrl-C came while the verdict was printed): the new report is whole
            assert set(now) == set(old)
            old = now
        else:  # 130: our handler; -SIGINT: the signal came before Python had started sawbench at all
            assert proc.returncode in (130, -signal.SIGINT)
