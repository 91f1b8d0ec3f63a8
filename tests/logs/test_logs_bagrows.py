"""Compact rows of bag messages: what is kept around a window, and stamps going backwards."""
from __future__ import annotations

import numpy as np
import pytest

from sawbench.logs.bagrows import Rows
from sawbench.logs.work import per_joint_work


def test_rows_keep_what_a_window_needs_and_nothing_else():
    rows = Rows(2, capacity=4, keep=(3.0, 5.0))
    for t in np.arange(0.0, 10.0, 0.5):
        rows.add(float(t), (t, -t))
    # the first row, the last before 3 s, the rows inside, the first after 5 s
    assert rows.time_s.tolist() == [0.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5]
    assert rows.values[:, 1].tolist() == [-t for t in rows.time_s]
    assert rows.backward == 0


def test_the_work_over_a_window_is_the_same_from_the_kept_rows():
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.0008, 0.0012, 20_000))
    values = rng.normal(0, 5, (t.size, 6))
    full, kept = Rows(6), Rows(6, keep=(5.3, 12.1))
    for ti, v in zip(t, values):
        full.add(float(ti), v)
        kept.add(float(ti), v)
    assert kept.n < full.n / 2
    window = (5.3, 12.1)
    a = per_joint_work(full.time_s, full.values[:, :3], full.values[:, 3:], window_s=window)
    b = per_joint_work(kept.time_s, kept.values[:, :3], kept.values[:, 3:], window_s=window)
    assert b.tolist() == pytest.approx(a.tolist(), rel=1e-13)


def test_backward_stamps_are_counted_with_examples():
    rows = Rows(1, keep=(0.0, 1.0))
    for t in (0.1, 0.2, 0.15, 0.3, 0.25, 2.0, 1.5):
        rows.add(t, (0.0,))
    assert rows.backward == 3
    assert rows.describe_backward()[0] == "0.150000000 s after 0.200000000 s"
