"""One field registry, one write path: every consumer derives its fields from the record models,
and every source of values is screened the same way."""
from __future__ import annotations

import csv

import numpy as np
import pandas as pd
import pytest

from sawbench.errors import ValidationError
from sawbench.records import Entry, Store, import_results, write_entries
from sawbench.records.progress import export_records
from sawbench.records.importer import _known_columns
from sawbench.serve.forms import outcome_fields
from sawbench.trials import fields as registry
from sawbench.trials.models import OUTCOME_KEY, RECORD_TYPES

from conftest import PROTOCOLS


def _declared(test: str) -> list[str]:
    """Outcome fields read straight from the pydantic model (independently of the registry)."""
    return [name for name, info in RECORD_TYPES[test].model_fields.items()
            if isinstance(info.json_schema_extra, dict) and OUTCOME_KEY in info.json_schema_extra
            and info.json_schema_extra[OUTCOME_KEY]["entered"]]


@pytest.mark.parametrize("test", ["push", "rotation", "velocity", "energy"])
def test_registry_is_the_record_models(test):
    assert registry.OUTCOME_FIELDS[test] == _declared(test)
    required = {n for n, i in RECORD_TYPES[test].model_fields.items()
                if isinstance(i.json_schema_extra, dict) and test in
                (i.json_schema_extra.get(OUTCOME_KEY) or {}).get("required_for", [])}
    assert set(registry.REQUIRED_OUTCOMES[test]) == required


def test_template_form_importer_and_export_take_their_fields_from_the_registry(small_campaign, tmp_path):
    with open(small_campaign.path / "results.csv", newline="") as fh:
        header = next(csv.reader(fh))
    assert header == registry.RESULT_COLUMNS
    every_entered = {n for t in registry.OUTCOME_FIELDS for n in registry.OUTCOME_FIELDS[t]}
    assert every_entered <= set(header)
    assert _known_columns() == set(registry.RESULT_COLUMNS)
    for test in registry.OUTCOME_FIELDS:
        form = {f.name: f for f in outcome_fields(test)}
        assert set(form) == set(registry.OUTCOME_FIELDS[test])
        for f in registry.entered_fields(test):
            assert form[f.name].label == f.title and form[f.name].required == (f.ask == "required")
    out = export_records(small_campaign.path, "csv", tmp_path / "r.csv")
    assert set(registry.OUTCOME_COLUMNS) <= set(pd.read_csv(out).columns)


def test_the_walk_asks_what_the_registry_marks(small_campaign):
    from rich.console import Console

    from sawbench.records.session import run_session
    asked = []

    def ask(prompt):
        asked.append(prompt)
        return {"Did it fall? (yes or no)": "no"}.get(prompt, "")

    run_session(small_campaign, ask, Console(file=open("/dev/null", "w")), limit=1)
    assert asked == [f.prompt for f in registry.asked_fields("push")] + ["Notes (blank for none)"]


def test_measured_values_are_screened_like_typed_ones(small_campaign):
    tid = "push-a-+x-79N-200ms-r1"
    # a device reading in seconds instead of milliseconds: refused as a typed one would be
    with pytest.raises(ValidationError, match="looks like seconds"):
        write_entries(small_campaign, [Entry(tid, {"fell": "no"}, measured={"measured_duration_ms": 0.2})])
    with pytest.raises(ValidationError, match="less than or equal to 5000"):
        write_entries(small_campaign, [Entry(tid, {"fell": "no"}, measured={"measured_force_n": 9000.0})])
    with pytest.raises(ValidationError, match="typed 1 but measured 2"):
        write_entries(small_campaign, [Entry(tid, {"fell": "no", "steps_taken": "1"}, measured={"steps_taken": 2})])
    with Store.open(small_campaign.path) as st:
        assert st.count() == 0
    stored = write_entries(small_campaign, [Entry(tid, {"fell": "no"}, measured={"measured_duration_ms": 200.4})])
    assert stored.records[0].measured_duration_ms == 200.4


def test_a_batch_with_one_bad_entry_stores_nothing_and_names_every_bad_one(small_campaign):
    entries = [Entry("push-a-+x-79N-200ms-r1", {"fell": "no"}, where="row 1"),
               Entry("push-a-+x-79N-200ms-r2", {"fell": "maybe"}, where="row 2"),
               Entry("push-a-+x-79N-200ms-r3", {"steps_taken": "-1", "fell": "no"}, where="row 3")]
    with pytest.raises(ValidationError) as exc:
        write_entries(small_campaign, entries)
    assert [p.split(":")[0] for p in exc.value.problems] == ["row 2", "row 3"]
    with Store.open(small_campaign.path) as st:
        assert st.count() == 0


def test_energy_from_a_log_is_computed_inside_the_write_path(tmp_path):
    from sawbench.campaign import plan_campaign
    c = plan_campaign([PROTOCOLS / "velocity.yaml", PROTOCOLS / "energy.yaml"], ["a"], tmp_path / "c")
    t = np.linspace(0.0, 4.0, 4001)
    # tau = 2, omega = 3 rad/s for t in [1, 3], else 0: positive work = 2 * 3 * 2 s = 12 J exactly
    omega = np.where((t >= 1.0) & (t <= 3.0), 3.0, 0.0)
    pd.DataFrame({"time_s": t, "m.torque_nm": 2.0, "m.velocity_rad_s": omega}).to_csv(tmp_path / "l.csv", index=False)
    tid = "velocity-a-1mps-0mps-10s-r1"
    res = write_entries(c, [Entry(tid, {"distance_m": "9.5"}, log=tmp_path / "l.csv", window_s=(0.0, 4.0))])
    rec = res.records[0]
    assert rec.positive_work_j == pytest.approx(12.0, rel=2e-3)
    assert rec.window_s == (0.0, 4.0) and (c.path / rec.log_file).exists()
    # the import path takes the same definitions: a stray derived column is refused, not stored
    bad = tmp_path / "r.csv"
    bad.write_text("trial_id,work_definition\n" + tid.replace("r1", "r2") + ",made_up\n")
    with pytest.raises(ValidationError, match="unknown column"):
        import_results(c, bad)


def _energy_campaign(tmp_path):
    from sawbench.campaign import plan_campaign
    c = plan_campaign([PROTOCOLS / "velocity.yaml", PROTOCOLS / "energy.yaml"], ["a"], tmp_path / "c")
    t = np.linspace(0.0, 4.0, 4001)
    omega = np.where((t >= 1.0) & (t <= 3.0), 3.0, 0.0)  # 2 N·m x 3 rad/s for 2 s: 12 J
    pd.DataFrame({"time_s": t, "m.torque_nm": 2.0, "m.velocity_rad_s": omega}).to_csv(tmp_path / "l.csv", index=False)
    return c


def test_the_walk_takes_a_log(tmp_path):
    from rich.console import Console

    from sawbench.records.session import LOG_PROMPT, WINDOW_PROMPT, run_session
    c = _energy_campaign(tmp_path)
    answers = {"Distance along the command (m) (negative if it went backwards)": "9.5",
               LOG_PROMPT: str(tmp_path / "l.csv"), WINDOW_PROMPT: "0:4"}
    run_session(c, lambda q: answers.get(q, ""), Console(file=open("/dev/null", "w")), limit=1)
    with Store.open(c.path) as st:
        rec = st.latest("velocity-a-1mps-0mps-10s-r1")
    assert rec.positive_work_j == pytest.approx(12.0, rel=2e-3) and rec.window_s == (0.0, 4.0)


def test_the_import_takes_logs_relative_to_the_csv(tmp_path):
    c = _energy_campaign(tmp_path)
    filled = tmp_path / "filled.csv"
    filled.write_text("trial_id,distance_m,log,log_window_s\n"
                      "velocity-a-1mps-0mps-10s-r1,9.5,l.csv,0:4\n"
                      "velocity-a-1mps-0mps-10s-r2,9.6,,\n")
    result = import_results(c, filled)
    assert result.imported == ["velocity-a-1mps-0mps-10s-r1", "velocity-a-1mps-0mps-10s-r2"]
    with Store.open(c.path) as st:
        one, two = st.latest("velocity-a-1mps-0mps-10s-r1"), st.latest("velocity-a-1mps-0mps-10s-r2")
    assert one.positive_work_j == pytest.approx(12.0, rel=2e-3) and two.positive_work_j is None
    bad = tmp_path / "bad.csv"
    bad.write_text("trial_id,distance_m,log,log_window_s\nvelocity-a-1mps-0mps-10s-r3,9.5,missing.csv,\n"
                   "velocity-a-1mps-0mps-10s-r4,9.5,l.csv,4:1\n")
    with pytest.raises(ValidationError) as exc:
        import_results(c, bad)
    assert "bad.csv:2" in exc.value.problems[0] and "no such file or folder" in exc.value.problems[0]
    assert "bad.csv:3" in exc.value.problems[1] and "END must be after START" in exc.value.problems[1]


def test_a_roadrunner_log_folder_is_recorded_and_copied_whole(tmp_path):
    """The documented folder form of --log: its parts are hashed in order and copied into logs/<sha256>/."""
    import hashlib

    from logs.logfixtures import roadrunner_parts

    from sawbench.campaign import plan_campaign
    from sawbench.logs import compute_energy
    c = plan_campaign([PROTOCOLS / "velocity.yaml", PROTOCOLS / "energy.yaml"], ["a"], tmp_path / "c")
    roadrunner_parts(tmp_path / "run", walk_s=(1.0, 3.0))
    expected = compute_energy(tmp_path / "run")
    rec = write_entries(c, [Entry("velocity-a-1mps-0mps-10s-r1", {"distance_m": "9.5"}, log=tmp_path / "run")]).records[0]
    assert rec.positive_work_j == pytest.approx(expected.work_j, rel=1e-12)
    whole = b"".join((tmp_path / "run" / f"logdata_part{k}.pkl").read_bytes() for k in (0, 1))
    assert rec.log_sha256 == hashlib.sha256(whole).hexdigest()
    copy = c.path / rec.log_file
    assert copy.is_dir() and sorted(p.name for p in copy.iterdir()) == ["logdata_part0.pkl", "logdata_part1.pkl"]
    assert compute_energy(copy).work_j == pytest.approx(expected.work_j, rel=1e-12)  # the copy reads the same
