"""Work done in a forked child comes back as a plain call's would; failures are not hidden."""
import os

import pytest

from sawbench.report.render import background

needs_fork = pytest.mark.skipif(not hasattr(os, "fork") or (os.cpu_count() or 1) < 2,
                                reason="runs in this process without fork or with one CPU")


@needs_fork
def test_the_result_comes_from_a_child_process(tmp_path):
    parent = os.getpid()

    def work():
        (tmp_path / "written.txt").write_text("by the child")
        return {"pid": os.getpid(), "squares": [i * i for i in range(5)]}

    job = background.start(work)
    assert job.forked
    out = job.result()
    assert out["squares"] == [0, 1, 4, 9, 16]
    assert out["pid"] != parent                       # computed elsewhere ...
    assert (tmp_path / "written.txt").read_text() == "by the child"   # ... and its files are here


@needs_fork
def test_an_exception_in_the_child_is_raised_by_result():
    def work():
        raise ValueError("bad table in the child")

    job = background.start(work)
    with pytest.raises(ValueError, match="bad table in the child"):
        job.result()


@needs_fork
def test_a_child_that_dies_is_replaced_by_a_call_here():
    parent = os.getpid()

    def work():
        if os.getpid() != parent:
            os._exit(3)                                # dies without sending anything
        return "done here"

    job = background.start(work)
    assert job.forked
    assert job.result() == "done here"


@needs_fork
def test_an_unpicklable_result_is_computed_here():
    parent = os.getpid()

    def work():
        return (lambda: None) if os.getpid() != parent else "picklable here"

    assert background.start(work).result() == "picklable here"


def _refuse_to_load():
    raise TypeError("this value cannot be read back")


class _Unreadable:
    """Pickles, but does not unpickle (as matplotlib's FontPath does)."""

    def __reduce__(self):
        return _refuse_to_load, ()


@needs_fork
def test_a_result_that_cannot_be_read_back_is_computed_here():
    def work():
        return os.getpid(), _Unreadable()

    job = background.start(work)
    assert job.forked
    pid, value = job.result()
    assert pid == os.getpid() and isinstance(value, _Unreadable)


def test_disabled_runs_in_this_process():
    parent = os.getpid()
    job = background.start(os.getpid, enabled=False)
    assert not job.forked
    assert job.result() == parent


@needs_fork
def test_cancel_stops_the_child(tmp_path):
    import time

    def work():
        time.sleep(30)
        (tmp_path / "late.txt").write_text("too late")

    job = background.start(work)
    job.cancel()
    assert not job.forked
    assert not (tmp_path / "late.txt").exists()


def test_parallel_and_serial_reports_write_the_same_files(tmp_path):
    """Same summary, tables, PNG bytes and figure list whether the figures are drawn in a child or here."""
    import re
    from datetime import datetime, timezone

    from sawbench.report import build_report_from_records

    from .conftest import load_golden

    when = datetime(2025, 4, 1, tzinfo=timezone.utc)
    records = load_golden()
    par = build_report_from_records(records, tmp_path / "par", generated_at=when, parallel=True)
    ser = build_report_from_records(records, tmp_path / "ser", generated_at=when, parallel=False)
    assert [p.name for p in par.figures] == [p.name for p in ser.figures] and par.figures
    assert par.summary.read_bytes() == ser.summary.read_bytes()
    for name, path in par.tables.items():
        assert path.read_bytes() == ser.tables[name].read_bytes(), name
    for p, s in zip(par.figures, ser.figures):
        if p.suffix == ".png":
            assert p.read_bytes() == s.read_bytes(), p.name
    # the HTML embeds the same PNGs; SVG ids are random per drawing, so the HTML is compared without them
    ids = re.compile(r"\b[a-z][0-9a-f]{10}\b")
    assert ids.sub("", par.html.read_text()) == ids.sub("", ser.html.read_text())


@needs_fork
def test_a_daemon_thread_writing_to_stdout_does_not_block_the_child(capfd):
    import sys
    import threading
    import time
    import warnings

    stop = threading.Event()

    def chatter():
        while not stop.is_set():
            sys.stdout.write(".")
            sys.stdout.flush()

    t = threading.Thread(target=chatter, daemon=True)
    t.start()
    try:
        time.sleep(0.05)
        parent = os.getpid()

        def work():
            warnings.warn("drawn in the child")       # writes to the child's own stderr
            print("child output")
            return os.getpid()

        job = background.start(work)
        assert job.forked
        assert job.result() != parent
    finally:
        stop.set()
        t.join()


def test_a_working_thread_keeps_the_work_here():
    import threading

    stop = threading.Event()
    t = threading.Thread(target=stop.wait)            # not a daemon: a server's worker, say
    t.start()
    try:
        job = background.start(os.getpid)
        assert not job.forked and job.result() == os.getpid()
    finally:
        stop.set()
        t.join()
