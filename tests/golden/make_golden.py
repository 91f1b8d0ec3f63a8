"""Regenerate the golden campaign folders ``tests/golden/campaign/`` and ``tests/golden/sim_campaign/``.

    .venv/bin/python tests/golden/make_golden.py

The folder is what a lab produces with sawbench: planned by ``sawbench plan``, filled in
through ``results.csv`` and ``sawbench record --import``, one trial corrected with
``sawbench record --trial ... --reason``. Two controllers on hardware: ``a``, and ``b`` which
falls at weaker pushes, turns and drifts more and walks slower for more work per metre.

``tests/golden/sim_campaign/`` is its simulated counterpart, for the report's hardware
against simulation rows: the same protocols and controllers planned in a folder of its own
(as ``sawbench simulate`` requires), the outcomes in :data:`SIM_PUSH`, :data:`SIM_ROTATION`
and :data:`SIM_WALKS` written with ``source: sim`` through the write path the simulator
uses (:func:`sawbench.records.api.write_entries`, stop rule included), each with the robot
mass a simulation records. No simulator runs: the values are fixed here, like the
hardware ones, so the report's numbers can be worked out by hand. In simulation both
controllers fall less (never forward), turn and drift less, and ``a`` overshoots the
commanded speed.

Deterministic: the campaign ids, the planning times and the record times are fixed (the
clock ticks one second per record built, from ``RECORDS_FROM`` and ``SIM_RECORDS_FROM``), so
running it again gives the same bytes. ``tests/golden/test_golden_campaign.py`` states every
hardware outcome again and computes the report's values from them by hand, and
``tests/golden/test_golden_verdict.py`` reads both stores and computes every verdict row;
change them together.
"""
from __future__ import annotations

import csv
import shutil
import sqlite3
import sys
import tempfile
from datetime import datetime, timedelta, timezone
from pathlib import Path

import yaml

HERE = Path(__file__).resolve().parent
TARGET = HERE / "campaign"
SIM_TARGET = HERE / "sim_campaign"

CAMPAIGN_ID = "golden000001"
CREATED_AT = "2026-01-15T09:00:00+00:00"
RECORDS_FROM = datetime(2026, 1, 15, 10, 0, 0, tzinfo=timezone.utc)
SIM_RECORDS_FROM = datetime(2026, 1, 16, 10, 0, 0, tzinfo=timezone.utc)
CONTROLLERS = ["a", "b"]
SEED = 11
ROBOT = "digit"
OPERATOR = "golden"
SIM_CAMPAIGN_ID = "golden000002"
SIM_CREATED_AT = "2026-01-16T09:00:00+00:00"
SIM_MASS_KG = 48.0

PROTOCOLS = {
    "push": """\
schema_version: 2
test: push
name: push
description: Two directions, three forces, 200 ms, three repeats, the paper's first-failure stop rule.
directions: ["+x", "-y"]
forces: [{force_n: 79}, {force_n: 150}, {force_n: 214}]
durations_ms: [200]
trials_per_condition: 3
stop_rule: first_failure
settle_s: 3.0
""",
    "rotation": """\
schema_version: 2
test: rotation
name: rotation
description: 0.5 rad/s for 1 and 5 s, two repeats.
omega_rad_s: 0.5
durations_s: [1, 5]
trials: 2
settle_s: 2.0
""",
    "velocity": """\
schema_version: 2
test: velocity
name: velocity
description: 1 m/s for 10 s, three repeats.
velocity_x_m_s: 1.0
duration_s: 10
trials: 3
settle_s: 2.0
""",
    "energy": """\
schema_version: 2
test: energy
name: energy
description: Positive work per metre, measured on the velocity walks.
velocity_x_m_s: 1.0
duration_s: 10
trials: 3
settle_s: 2.0
share_velocity_walk: true
""",
}

#: What the operator wrote in results.csv, per trial id. Push: fell yes/no ("" = left blank:
#: the stop rule marks it not run). Rotation: (angle_error_deg, drift_m). Walks: (distance_m,
#: positive_work_j) or "aborted". Trials not listed stay pending.
PUSH = {
    ("a", "+x", 79): "no no no", ("a", "+x", 150): "no no no", ("a", "+x", 214): "no yes",
    ("a", "-y", 79): "no no no", ("a", "-y", 150): "no yes", ("a", "-y", 214): "yes",
    ("b", "+x", 79): "no no no", ("b", "+x", 150): "yes", ("b", "+x", 214): "no yes",
    ("b", "-y", 79): "no yes", ("b", "-y", 150): "yes", ("b", "-y", 214): "yes",
}
ROTATION = {
    ("a", 1, 1): (2.5, 0.0), ("a", 1, 2): (-1.5, 0.02), ("a", 5, 1): (6.0, 0.05), ("a", 5, 2): (4.0, 0.30),
    ("b", 1, 1): (8.0, 0.10), ("b", 1, 2): (-6.0, 0.12), ("b", 5, 1): (20.0, 0.35),
}
#: Corrections made after the import: (trial id, values, reason).
CORRECTIONS = [("rotation-a-0.5rads-5s-r2", {"angle_error_deg": "4.0", "drift_m": "0.03"},
                "drift re-measured with the tape: 3 cm, not 30")]
WALKS = {
    ("a", 1): (9.6, 1500.0), ("a", 2): (9.9, 1600.0), ("a", 3): (10.2, 1450.0),
    ("b", 1): (8.0, 1800.0), ("b", 2): (8.5, 1900.0), ("b", 3): "aborted",
}


#: The simulated outcomes, in the same form (every push trial listed is run; the stop rule
#: marks the rest not run).
SIM_PUSH = {
    ("a", "+x", 79): "no no no", ("a", "+x", 150): "no no no", ("a", "+x", 214): "no no no",
    ("a", "-y", 79): "no no no", ("a", "-y", 150): "no no no", ("a", "-y", 214): "no no yes",
    ("b", "+x", 79): "no no no", ("b", "+x", 150): "no no no", ("b", "+x", 214): "no no no",
    ("b", "-y", 79): "no yes", ("b", "-y", 150): "no no no", ("b", "-y", 214): "yes",
}
SIM_ROTATION = {
    ("a", 1, 1): (1.0, 0.01), ("a", 1, 2): (-0.5, 0.0), ("a", 5, 1): (2.0, 0.02), ("a", 5, 2): (3.5, 0.04),
    ("b", 1, 1): (3.0, 0.05), ("b", 1, 2): (4.0, 0.06), ("b", 5, 1): (9.0, 0.15), ("b", 5, 2): (11.0, 0.12),
}
SIM_WALKS = {
    ("a", 1): (10.1, 1400.0), ("a", 2): (10.3, 1450.0), ("a", 3): (9.95, 1380.0),
    ("b", 1): (9.5, 1700.0), ("b", 2): (9.7, 1750.0), ("b", 3): (9.6, 1720.0),
}


def push_id(controller: str, direction: str, force: int, repeat: int) -> str:
    return f"push-{controller}-{direction}-{force}N-200ms-r{repeat}"


def filled_results() -> dict[str, dict[str, str]]:
    """The results.csv cells the operator filled, per trial id."""
    rows: dict[str, dict[str, str]] = {}
    for (c, direction, force), answers in PUSH.items():
        for repeat, fell in enumerate(answers.split(), start=1):
            rows[push_id(c, direction, force, repeat)] = {"fell": fell}
    for (c, duration, repeat), (error, drift) in ROTATION.items():
        rows[f"rotation-{c}-0.5rads-{duration}s-r{repeat}"] = {"angle_error_deg": repr(error), "drift_m": repr(drift)}
    for (c, repeat), value in WALKS.items():
        tid = f"velocity-{c}-1mps-0mps-10s-r{repeat}"
        if value == "aborted":
            rows[tid] = {"status": "aborted", "notes": "robot stumbled at the start line; trial stopped"}
        else:
            rows[tid] = {"distance_m": repr(value[0]), "positive_work_j": repr(value[1])}
    return rows


def sim_entries():
    """The simulated outcomes as the simulator hands them to the write path, in trial-id order."""
    from sawbench.records.api import Entry

    measured: dict[str, dict] = {}
    for (c, direction, force), answers in SIM_PUSH.items():
        for repeat, fell in enumerate(answers.split(), start=1):
            measured[push_id(c, direction, force, repeat)] = {"fell": fell == "yes"}
    for (c, duration, repeat), (error, drift) in SIM_ROTATION.items():
        measured[f"rotation-{c}-0.5rads-{duration}s-r{repeat}"] = {"angle_error_deg": error, "drift_m": drift}
    for (c, repeat), (distance, work) in SIM_WALKS.items():
        measured[f"velocity-{c}-1mps-0mps-10s-r{repeat}"] = {"distance_m": distance, "positive_work_j": work}
    return [Entry(tid, measured=m, sim={"robot_mass_kg": SIM_MASS_KG}) for tid, m in sorted(measured.items())]


class _Clock(datetime):
    """``datetime`` whose ``now()`` ticks one second per call from ``start``."""

    ticks = 0
    start = RECORDS_FROM

    @classmethod
    def now(cls, tz=None):
        cls.ticks += 1
        t = cls.start + timedelta(seconds=cls.ticks - 1)
        return datetime(t.year, t.month, t.day, t.hour, t.minute, t.second, tzinfo=timezone.utc)


def _freeze_clock(start: datetime = RECORDS_FROM) -> None:
    _Clock.ticks, _Clock.start = 0, start
    import sawbench.trials.models as models
    models.datetime = _Clock


def _fix_identity(folder: Path, campaign_id: str = CAMPAIGN_ID, created_at: str = CREATED_AT) -> None:
    path = folder / "campaign.yaml"
    meta = yaml.safe_load(path.read_text(encoding="utf-8"))
    meta["campaign_id"], meta["created_at"] = campaign_id, created_at
    path.write_text(yaml.safe_dump(meta, sort_keys=False, allow_unicode=True), encoding="utf-8")


def _fill_results_csv(folder: Path) -> None:
    path = folder / "results.csv"
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        columns, rows = list(reader.fieldnames), list(reader)
    filled = filled_results()
    unknown = set(filled) - {r["trial_id"] for r in rows}
    if unknown:
        raise SystemExit(f"outcomes for trials the campaign does not have: {sorted(unknown)}")
    for r in rows:
        r.update(filled.get(r["trial_id"], {}))
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)


def _make_standalone(store: Path) -> None:
    """Fold the write-ahead log into the file, so the store is one self-contained file."""
    with sqlite3.connect(store) as db:
        db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        db.execute("PRAGMA journal_mode=DELETE")
    with sqlite3.connect(store) as db:
        db.execute("VACUUM")


def _check_times(store: Path, start: datetime = RECORDS_FROM) -> None:
    """Every record time comes from the fixed clock (some ticks go to records built for screening)."""
    with sqlite3.connect(store) as db:
        stamps = [datetime.fromisoformat(t) for (t,) in db.execute("SELECT recorded_at FROM records ORDER BY seq")]
    if not all(start <= t < start + timedelta(hours=1) for t in stamps) or stamps != sorted(stamps):
        raise SystemExit("record times are not the fixed clock's; has the record time moved out of "
                         "sawbench.trials.models? (update _freeze_clock)")


def _plan(tmp: Path, folder: Path) -> None:
    from sawbench.cli.main import main

    paths = []
    for name, text in PROTOCOLS.items():
        (tmp / f"{name}.yaml").write_text(text, encoding="utf-8")
        paths.append(str(tmp / f"{name}.yaml"))
    controllers = [arg for c in CONTROLLERS for arg in ("--controller", c)]
    main(["plan", *paths, *controllers, "--seed", str(SEED), "--robot", ROBOT, "--operator", OPERATOR,
          "--out", str(folder)])
    shutil.rmtree(folder / "sheets")


def make_sim(target: Path = SIM_TARGET) -> Path:
    """Build the simulated golden folder in a temporary place, then replace ``target`` with it."""
    from sawbench.campaign import load_campaign
    from sawbench.records.api import write_entries

    _freeze_clock(SIM_RECORDS_FROM)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        folder = tmp / "sim_campaign"
        _plan(tmp, folder)
        _fix_identity(folder, SIM_CAMPAIGN_ID, SIM_CREATED_AT)
        write_entries(load_campaign(folder), sim_entries(), source="sim", operator=OPERATOR, robot=ROBOT)
        _make_standalone(folder / "store.sqlite")
        _check_times(folder / "store.sqlite", SIM_RECORDS_FROM)
        if target.exists():
            shutil.rmtree(target)
        shutil.copytree(folder, target)
    return target


def make(target: Path = TARGET) -> Path:
    """Build the golden folder in a temporary place, then replace ``target`` with it."""
    from sawbench.cli.main import main

    _freeze_clock()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        folder = tmp / "campaign"
        _plan(tmp, folder)
        _fix_identity(folder)
        _fill_results_csv(folder)
        main(["record", str(folder), "--import", str(folder / "results.csv"), "--operator", OPERATOR])
        for trial_id, values, reason in CORRECTIONS:
            sets = [arg for k, v in values.items() for arg in ("--set", f"{k}={v}")]
            main(["record", str(folder), "--trial", trial_id, *sets, "--reason", reason, "--operator", OPERATOR])
        _make_standalone(folder / "store.sqlite")
        _check_times(folder / "store.sqlite")
        if target.exists():
            shutil.rmtree(target)
        shutil.copytree(folder, target)
    return target


if __name__ == "__main__":
    sys.path.insert(0, str(HERE.parents[1]))
    print(make())
    print(make_sim())
