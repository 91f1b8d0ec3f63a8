"""schedule.csv is read once, typed by the Trial's fields; bad cells are named by line and column."""
from __future__ import annotations

import math

import pytest

from sawbench.campaign import load_campaign, plan_campaign
import numpy as np

from sawbench.campaign.schedule import schedule_frame
from sawbench.errors import CampaignError
from sawbench.trials.trial import column_kinds

from conftest import PROTOCOLS


def columns_of(trials) -> dict:
    """Typed columns, as read_schedule gives them, built from Trial objects (a second method)."""
    out = {}
    for c, kind in column_kinds().items():
        values = [getattr(t, c) for t in trials]
        if kind in ("float", "optional_int"):  # an optional whole number reads as float, NaN where empty
            out[c] = np.array([np.nan if v is None else v for v in values], dtype=float)
        elif kind == "int":
            out[c] = np.array(values, dtype=np.int64)
        elif kind == "bool":
            out[c] = np.array(values, dtype=bool)
        else:
            out[c] = np.array(["" if v is None else v for v in values], dtype=object)
    return out


@pytest.fixture
def mixed(tmp_path):
    return plan_campaign([PROTOCOLS / "push.yaml", PROTOCOLS / "rotation.yaml", PROTOCOLS / "velocity.yaml",
                          PROTOCOLS / "energy.yaml"], ["a", "b"], tmp_path / "c")


def test_the_frame_matches_the_trials_properties(mixed):
    c = load_campaign(mixed.path)
    df = c.schedule_frame().set_index("trial_id")
    for t in c.schedule[::37]:  # a spread of push, rotation and walk trials
        row = df.loc[t.trial_id]
        for name in ("impulse_ns", "commanded_rotation_deg", "commanded_distance_m", "force_n", "duration_s"):
            got, want = row[name], getattr(t, name)
            assert (math.isnan(got) and want is None) or got == want, (t.trial_id, name, got, want)
        assert row["measures_energy"] == t.measures_energy and row["order"] == t.order
    # the trials' own columns give the same frame as the file's
    again = schedule_frame(columns_of(c.schedule)).set_index("trial_id")
    assert again.equals(df)


def test_derived_quantities_by_hand(mixed):
    c = load_campaign(mixed.path)
    push = c.trial("push-a-+x-79N-200ms-r1")
    assert push.impulse_ns == 15.8
    strong = c.trial("push-b--y-214N-500ms-r5")
    assert strong.impulse_ns == 107.0 and strong.direction == "-y"
    rot = next(t for t in c.schedule if t.test == "rotation" and t.duration_s == 30)
    assert rot.commanded_rotation_deg == round(math.degrees(0.5 * 30), 9)
    walk = next(t for t in c.schedule if t.test == "velocity")
    assert walk.commanded_distance_m == 10.0 and walk.measures_energy


@pytest.mark.parametrize("column,bad,expected", [
    ("repeat", "two", "column repeat: expected a whole number, got 'two'"),
    ("force_n", "79N", "column force_n: expected a number, got '79N'"),
    ("measures_energy", "maybe", "column measures_energy: expected true or false"),
    ("test", "jump", "column test: expected one of push, rotation, velocity, energy"),
    ("trial_id", "", "column trial_id: empty"),
])
def test_a_bad_cell_is_named_by_line_and_column(mixed, column, bad, expected):
    path = mixed.path / "schedule.csv"
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[3].split(",")  # line 4 of the file
    cells[header.index(column)] = bad
    lines[3] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(CampaignError) as exc:
        load_campaign(mixed.path)
    assert f"schedule.csv:4: {expected}" in str(exc.value)


def test_a_missing_column_is_named(mixed):
    path = mixed.path / "schedule.csv"
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    i = header.index("stop_rule")
    path.write_text("\n".join(",".join(c for j, c in enumerate(ln.split(",")) if j != i) for ln in lines) + "\n")
    with pytest.raises(CampaignError, match=r"schedule.csv:1: missing column\(s\) stop_rule"):
        load_campaign(mixed.path)
