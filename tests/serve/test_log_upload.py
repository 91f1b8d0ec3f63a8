"""The form takes a motor log: the write path computes the walk's energy from it, as `record --log` does."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sawbench.campaign import plan_campaign
from sawbench.records import Store

from .conftest import csrf_of

ROOT = Path(__file__).resolve().parents[2]
TID = "velocity-a-1mps-0mps-10s-r1"


@pytest.fixture
def walk_campaign(tmp_path):
    c = plan_campaign([ROOT / "protocols" / "velocity.yaml", ROOT / "protocols" / "energy.yaml"], ["a"],
                      tmp_path / "c")
    t = np.linspace(0.0, 4.0, 4001)
    omega = np.where((t >= 1.0) & (t <= 3.0), 3.0, 0.0)  # 2 N·m x 3 rad/s for 2 s = 12 J
    log = tmp_path / "walk.csv"
    pd.DataFrame({"time_s": t, "m.torque_nm": 2.0, "m.velocity_rad_s": omega}).to_csv(log, index=False)
    return c.path, log


def _post(client, data, files=None):
    page = client.get(f"/trial/{TID}")
    assert 'enctype="multipart/form-data"' in page.text and 'name="log"' in page.text
    return client.post(f"/trial/{TID}", data={"csrf": csrf_of(page.text), "version": "0", **data}, files=files,
                       follow_redirects=False)


def test_a_log_uploaded_with_the_form_gives_the_energy(client_for, walk_campaign):
    folder, log = walk_campaign
    client = client_for(folder)
    r = _post(client, {"distance_m": "9.5", "log_window_s": "0:4"},
              files={"log": ("walk.csv", log.read_bytes(), "text/csv")})
    assert r.status_code == 303, r.text
    with Store.open(folder) as st:
        rec = st.latest(TID)
    assert rec.positive_work_j == pytest.approx(12.0, rel=2e-3) and rec.window_s == (0.0, 4.0)
    assert (folder / rec.log_file).read_bytes() == log.read_bytes()


def test_a_bad_log_is_refused_with_its_own_name_and_nothing_stored(client_for, walk_campaign, tmp_path):
    folder, _ = walk_campaign
    client = client_for(folder)
    r = _post(client, {"distance_m": "9.5"}, files={"log": ("broken.csv", b"no,columns\n1,2\n", "text/csv")})
    assert r.status_code == 422
    assert "broken.csv" in r.text and "sawbench-upload" not in r.text
    r = _post(client, {"distance_m": "9.5", "log_window_s": "4:1"})
    assert r.status_code == 422 and "END must be after START" in r.text
    with Store.open(folder) as st:
        assert st.count() == 0
    assert not (folder / "logs").exists() or not any((folder / "logs").iterdir())
