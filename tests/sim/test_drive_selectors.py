"""The drive law reads a contiguous run of joints through a slice: same values as by hand."""
from __future__ import annotations

import numpy as np

from sawbench.sim.drives import PDDrive, _selector


def test_selector_is_a_slice_only_for_a_contiguous_run():
    assert _selector(np.array([7, 8, 9, 10])) == slice(7, 11)
    for idx in ([7, 9, 10], [8, 7], [3]):
        sel = _selector(np.array(idx))
        if len(idx) == 1:
            assert sel == slice(3, 4)
        else:
            assert np.array_equal(sel, idx)


def test_pd_law_on_a_contiguous_run_matches_the_formula_and_a_scattered_layout():
    rng = np.random.default_rng(4)
    kp, kd = np.array([200.0, 50.0, 80.0]), np.array([5.0, 1.0, 2.0])
    gear, low, high = np.array([1.0, 2.0, 4.0]), np.full(3, -30.0), np.full(3, 30.0)
    qpos, qvel = rng.normal(size=10), rng.normal(size=9) * 3
    targets = rng.normal(size=3)
    run = PDDrive([4, 5, 6], [3, 4, 5], gear, low, high, kp, kd)
    assert run._qpos_sel == slice(4, 7) and run._qvel_sel == slice(3, 6)
    out = np.zeros(3)
    run._command(out, targets, qpos, qvel, np.zeros(3))
    by_hand = np.clip((kp * (targets - qpos[4:7]) - kd * qvel[3:6]) / gear, -30.0, 30.0)
    np.testing.assert_array_equal(out, by_hand)
    # the same joints stored in another order, so that they are read by fancy indexing
    q2, v2 = qpos.copy(), qvel.copy()
    q2[[9, 1, 8]], v2[[8, 0, 7]] = qpos[4:7], qvel[3:6]
    scattered = PDDrive([9, 1, 8], [8, 0, 7], gear, low, high, kp, kd)
    assert not isinstance(scattered._qpos_sel, slice)
    out2 = np.zeros(3)
    scattered._command(out2, targets, q2, v2, np.zeros(3))
    np.testing.assert_array_equal(out2, out)
