"""Energy from a motor log, recorded with the trial; the log travels with the campaign."""
from __future__ import annotations

import hashlib

import numpy as np
import pandas as pd
import pytest

from paths import PROTOCOLS
from sawbench.campaign import plan_campaign
from sawbench.cli.main import main
from sawbench.records import Store, load_records


def _log(path, a=30.0, b=4.0, w=2 * np.pi, phi=0.6, t_end=12.0):
    t = np.linspace(0.0, t_end, 24001)
    cols = {"time_s": t}
    for m in ("hip", "knee"):
        cols[f"{m}.torque_nm"] = a * np.sin(w * t)
        cols[f"{m}.velocity_rad_s"] = b * np.sin(w * t + phi)
    cols["command"] = np.where((t >= 1.0) & (t < 11.0), "walk", "stand")
    pd.DataFrame(cols).to_csv(path, index=False)


def positive_work_closed_form(a, b, phi, periods, w):
    """Positive work of p(t) = a b sin(wt) sin(wt + phi) over whole periods.

    p = (ab/2)[cos(phi) - cos(2wt + phi)] is positive where cos(2wt + phi) < cos(phi);
    with u = 2wt + phi that is u in (phi, 2*pi - phi) per 2*pi of u. Integrating over it:
    (ab/2)/(2w) * [(2*pi - 2*phi) cos(phi) + 2 sin(phi)] per half period of sin(wt).
    """
    per_u_cycle = (a * b / 2) / (2 * w) * ((2 * np.pi - 2 * phi) * np.cos(phi) + 2 * np.sin(phi))
    return per_u_cycle * 2 * periods  # two cycles of u per period of sin(wt)


def test_record_log_computes_work_and_stores_a_copy(tmp_path):
    c = plan_campaign([PROTOCOLS / "velocity.yaml", PROTOCOLS / "energy.yaml"], ["a"], tmp_path / "c")
    log = tmp_path / "walk.csv"
    _log(log)
    tid = "velocity-a-1mps-0mps-10s-r1"
    main(["record", str(c.path), "--trial", tid, "--set", "distance_m=9.7", "--log", str(log)])
    with Store.open(c.path) as st:
        rec = st.latest(tid)
    expected = 2 * positive_work_closed_form(30.0, 4.0, 0.6, periods=10, w=2 * np.pi)  # 2 motors, 10 s walk
    assert rec.positive_work_j == pytest.approx(expected, rel=1e-6)
    assert rec.work_definition == "positive_per_joint"
    assert tuple(rec.window_s) == pytest.approx((1.0, 11.0))
    digest = hashlib.sha256(log.read_bytes()).hexdigest()
    assert rec.log_sha256 == digest
    assert (c.path / rec.log_file).read_bytes() == log.read_bytes()
    df = load_records(c.path).set_index("trial_id")
    assert df.loc[tid, "positive_work_j"] == pytest.approx(expected, rel=1e-6)


def test_log_on_a_push_trial_is_refused(tmp_path, small_campaign, capsys):
    log = tmp_path / "walk.csv"
    _log(log)
    with pytest.raises(SystemExit) as exit_info:
        main(["record", str(small_campaign.path), "--trial", "push-a-+x-79N-200ms-r1", "--log", str(log)])
    assert exit_info.value.code == 2
    assert "energy is measured on walks" in capsys.readouterr().err
