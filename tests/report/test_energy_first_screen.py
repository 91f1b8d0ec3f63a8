"""The report's first screen says how many planned energy measurements are missing."""
from __future__ import annotations

from bs4 import BeautifulSoup

from paths import REPO
from sawbench.campaign import plan_campaign
from sawbench.records import record_trial
from sawbench.report import build_report


def test_the_first_screen_counts_the_missing_energy_measurements(tmp_path):
    camp = plan_campaign([REPO / "protocols" / "velocity.yaml", REPO / "protocols" / "energy.yaml"], ["a"],
                         tmp_path / "c", seed=1)
    walks = sorted((t for t in camp.schedule if t.takes_energy), key=lambda t: t.order)
    assert len(walks) == 5  # energy.yaml: 5 trials of the shared 1 m/s walk
    record_trial(camp, walks[0].trial_id, {"distance_m": "9.6"})  # walked, its motor log not given
    record_trial(camp, walks[1].trial_id, {"status": "aborted"})
    build_report([camp.path], tmp_path / "r")
    soup = BeautifulSoup((tmp_path / "r" / "report.html").read_text(), "html.parser")
    line = " ".join(soup.select_one("#energy-missing").get_text().split())
    assert "5 of 5 planned energy measurements missing" in line
    assert "1 walked without a motor log" in line and "3 not walked yet" in line
    assert "1 aborted, invalid or not run" in line
    # in the header, before the verdict
    html = str(soup)
    assert html.index('id="energy-missing"') < html.index('id="verdict"')


def test_no_energy_line_without_an_energy_protocol(tmp_path):
    camp = plan_campaign([REPO / "protocols" / "velocity.yaml"], ["a"], tmp_path / "c", seed=1)
    build_report([camp.path], tmp_path / "r")
    assert 'id="energy-missing"' not in (tmp_path / "r" / "report.html").read_text()
