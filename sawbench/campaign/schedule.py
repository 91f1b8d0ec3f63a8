"""Expanding protocols x controllers into an ordered schedule of trials.

Order (the ``order`` column, 1-based, the order to run the trials in):

- Tests run in the order the protocols were given.
- Push, ``ascending_impulse`` (the paper's escalation): per direction (protocol order),
  conditions from the weakest impulse to the strongest (ties: smaller force first).
  ``random``: conditions shuffled with the seed.
- All repeats of a condition are consecutive (the stop rule acts within a condition).
- Several controllers are counterbalanced in ABBA blocks: the k-th condition is run by
  the controllers in the given order when k is even and in reverse order when k is odd,
  so slow drifts (battery, temperature, wear) do not fall on one controller.

A push protocol with a ``search:`` section planned for simulation (``simulation=True``)
plans, instead of its grid, per direction x duration ``budget`` search slots: trials whose
force is left empty (the adaptive design chooses it when the slot runs, see
:mod:`sawbench.sim.search_chain`), ``stop_rule`` ``search`` and ``search_step`` 1, 2, ...
Planned for hardware, the same protocol plans its grid (the search applies to simulation only).
"""
from __future__ import annotations

import csv
import io
import random
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ValidationError
from ..protocols import EnergyProtocol, Protocol, PushProtocol, RotationProtocol, VelocityProtocol
from ..trials.trial import (
    OPTIONAL_COLUMNS, SCHEDULE_COLUMNS, TESTS, WALK_TESTS, TestName, Trial, column_kinds, commanded_distance_m,
    commanded_rotation_deg, impulse_ns, trials_from_columns,
)
from . import ids


@dataclass
class Condition:
    """One setting of one test, repeated ``repeats`` times."""

    test: str
    protocol: str
    condition_id: str
    params: dict
    repeats: int
    stop_rule: str = "none"
    sort_key: tuple = field(default=())
    search: bool = False  # slots of an adaptive push search (repeat = step)


def plans_search(p: Protocol, simulation: bool) -> bool:
    """True when ``p`` is planned as adaptive search slots: a push protocol with a ``search:``
    section, planned for simulation."""
    return simulation and isinstance(p, PushProtocol) and getattr(p, "search", None) is not None


def search_budget(p: PushProtocol) -> int:
    """Search slots per direction x duration (the search's trial budget)."""
    return int(p.search.budget)


def _push_search_conditions(p: PushProtocol, seed: int) -> list[Condition]:
    out = []
    for d_i, direction in enumerate(p.directions):
        for dur in sorted(p.durations_ms):
            out.append(Condition(
                TestName.PUSH, p.name, ids.push_search_condition(direction, dur),
                {"direction": direction, "duration_ms": float(dur)}, search_budget(p), "search",
                (d_i, float(dur)), search=True))
    if p.order == "random":
        random.Random(f"{seed}:{p.name}").shuffle(out)
    return out


def _push_conditions(p: PushProtocol, seed: int) -> list[Condition]:
    out = []
    for d_i, direction in enumerate(p.directions):
        conds = []
        for f in p.forces:
            for dur in p.durations_ms:
                force = f.newtons
                conds.append(Condition(
                    TestName.PUSH, p.name, ids.push_condition(direction, force, dur),
                    {"direction": direction, "force_n": round(force, 4), "mass_kg": f.mass_kg,
                     "duration_ms": float(dur)},
                    p.trials_per_condition, p.stop_rule, (d_i, impulse_ns(force, dur), force, dur)))
        conds.sort(key=lambda c: c.sort_key)
        out.extend(conds)
    if p.order == "random":
        random.Random(f"{seed}:{p.name}").shuffle(out)
    return out


def _rotation_conditions(p: RotationProtocol) -> list[Condition]:
    return [Condition(TestName.ROTATION, p.name, ids.rotation_condition(p.omega_rad_s, d),
                      {"omega_rad_s": float(p.omega_rad_s), "duration_s": float(d)},
                      p.trials) for d in p.durations_s]


def _walk_condition(p: VelocityProtocol | EnergyProtocol, test: str, measures_energy: bool) -> Condition:
    return Condition(test, p.name, ids.walk_condition(p.velocity_x_m_s, p.velocity_y_m_s, p.duration_s),
                     {"velocity_x_m_s": float(p.velocity_x_m_s), "velocity_y_m_s": float(p.velocity_y_m_s),
                      "duration_s": float(p.duration_s), "measures_energy": measures_energy}, p.trials)


def conditions_for(protocols: list[Protocol], seed: int, simulation: bool = False) -> list[Condition]:
    """All conditions of the campaign in run order (before controller interleaving).

    ``simulation``: plan push protocols with a ``search:`` section as search slots. An energy protocol whose walk equals a velocity protocol's (and that allows sharing)
    adds no trials: the velocity trials are flagged ``measures_energy``.
    """
    velocity = [p for p in protocols if isinstance(p, VelocityProtocol)]
    shared = {p.name for p in protocols if isinstance(p, EnergyProtocol)
              and p.share_velocity_walk and any(v.same_walk(p) for v in velocity)}
    shared_walks = [p for p in protocols if isinstance(p, EnergyProtocol) and p.name in shared]
    out: list[Condition] = []
    for p in protocols:
        if plans_search(p, simulation):
            out.extend(_push_search_conditions(p, seed))
        elif isinstance(p, PushProtocol):
            out.extend(_push_conditions(p, seed))
        elif isinstance(p, RotationProtocol):
            out.extend(_rotation_conditions(p))
        elif isinstance(p, VelocityProtocol):
            out.append(_walk_condition(p, TestName.VELOCITY, any(e.same_walk(p) for e in shared_walks)))
        elif isinstance(p, EnergyProtocol) and p.name not in shared:
            out.append(_walk_condition(p, TestName.ENERGY, True))
    return out


#: Default limit on the trials of one campaign (``--max-trials`` raises it).
MAX_TRIALS = 100_000
#: The most trials a campaign can have whatever ``--max-trials`` says: planning holds the
#: schedule and writes its sheets in memory (about 5 KiB per trial, ``benchmarks/bench_plan.py``),
#: so this bounds what planning needs to about 5 GiB.
MAX_PLANNABLE = 1_000_000


def trials_per_controller(protocols: list[Protocol], simulation: bool = False) -> dict[str, int]:
    """Trials each protocol adds per controller, counted without expanding anything."""
    velocity = [p for p in protocols if isinstance(p, VelocityProtocol)]
    out = {}
    for p in protocols:
        if plans_search(p, simulation):
            out[p.name] = len(p.directions) * len(p.durations_ms) * search_budget(p)
        elif isinstance(p, PushProtocol):
            out[p.name] = len(p.directions) * len(p.forces) * len(p.durations_ms) * p.trials_per_condition
        elif isinstance(p, RotationProtocol):
            out[p.name] = len(p.durations_s) * p.trials
        elif isinstance(p, EnergyProtocol) and p.share_velocity_walk and any(v.same_walk(p) for v in velocity):
            out[p.name] = 0
        else:
            out[p.name] = p.trials
    return out


def check_trial_count(protocols: list[Protocol], n_controllers: int, max_trials: int = MAX_TRIALS,
                      simulation: bool = False) -> int:
    """The campaign's number of trials; refuses (before expansion) more than ``max_trials``."""
    per = trials_per_controller(protocols, simulation)
    total = sum(per.values()) * n_controllers
    if total > MAX_PLANNABLE and max_trials > MAX_PLANNABLE:
        parts = ", ".join(f"{name} {n:,}" for name, n in per.items())
        raise ValidationError(f"the campaign would have {total:,} trials ({parts} per controller, x "
                              f"{n_controllers} controller(s)), more than sawbench can plan ({MAX_PLANNABLE:,}, "
                              f"whatever --max-trials says); shrink the protocols or split them into campaigns")
    if total > max_trials:
        parts = ", ".join(f"{name} {n:,}" for name, n in per.items())
        raise ValidationError(f"the campaign would have {total:,} trials ({parts} per controller, x "
                              f"{n_controllers} controller(s)), more than the limit of {max_trials:,}; "
                              "shrink the protocols or raise the limit with --max-trials")
    return total


def build_schedule(protocols: list[Protocol], controllers: list[str], seed: int = 0,
                   max_trials: int = MAX_TRIALS, simulation: bool = False) -> list[Trial]:
    """The planned trials in run order (``order`` from 1); at most ``max_trials`` of them.

    ``simulation``: the campaign is planned for simulation, so push protocols with a
    ``search:`` section plan search slots (see the module docstring) instead of their grid.
    """
    check_trial_count(protocols, len(controllers), max_trials, simulation)
    rows: list[Trial] = []
    for k, cond in enumerate(conditions_for(protocols, seed, simulation)):
        block = controllers if k % 2 == 0 else list(reversed(controllers))
        for controller in block:
            for rep in range(1, cond.repeats + 1):
                tid = (ids.search_trial_id(controller, cond.condition_id, rep) if cond.search
                       else ids.trial_id(cond.test, controller, cond.condition_id, rep))
                rows.append(Trial(
                    order=len(rows) + 1, trial_id=tid,
                    test=cond.test, protocol=cond.protocol, controller=controller, repeat=rep,
                    condition_id=cond.condition_id, stop_rule=cond.stop_rule,
                    search_step=rep if cond.search else None, **cond.params))
    seen: dict[str, Trial] = {}
    for row in rows:
        first = seen.setdefault(row.trial_id, row)
        if first is not row:
            raise ValidationError(
                f"protocols {first.protocol!r} and {row.protocol!r} plan the same trial {row.trial_id!r}"
                if first.protocol != row.protocol else
                f"protocol {row.protocol!r} plans trial {row.trial_id!r} twice (two settings that are equal "
                "to 0.01 of their unit)")
    return rows


def read_schedule(path: Path) -> dict[str, np.ndarray]:
    """schedule.csv as typed columns, read in one pass by pyarrow's CSV reader.

    The columns and their kinds are those of :class:`~sawbench.trials.trial.Trial`; derived
    columns (impulse, commanded rotation and distance) are not read back. Text columns are
    object arrays ('' where empty), numbers float64 (NaN where empty), ``order`` and ``repeat``
    int64, ``measures_energy`` bool. A bad cell raises ``ValueError`` naming its line and
    column (found by reading the rows one by one, only when the fast read fails).
    """
    import pyarrow as pa
    import pyarrow.csv as pacsv

    all_kinds = column_kinds()
    absent = _absent_optional_columns(path)
    kinds = {c: k for c, k in all_kinds.items() if c not in absent}
    arrow = {"int": pa.int64(), "optional_int": pa.int64(), "float": pa.float64(), "bool": pa.string(),
             "text": pa.string()}
    try:
        table = pacsv.read_csv(path, convert_options=pacsv.ConvertOptions(
            column_types={c: arrow[k] for c, k in kinds.items()}, include_columns=list(kinds),
            null_values=[""], strings_can_be_null=False, quoted_strings_can_be_null=False))
        cols = {c: table.column(c).to_numpy(zero_copy_only=False) for c in kinds}
        for c in absent:  # a folder planned before the column existed: empty
            cols[c] = np.full(table.num_rows, np.nan)
        for c, k in kinds.items():
            if k == "optional_int":
                cols[c] = cols[c].astype(float)
                if (cols[c][~np.isnan(cols[c])] < 1).any():
                    raise ValueError(c)
        for c in ("order", "repeat"):
            if table.column(c).null_count:
                raise ValueError(c)
        energy = cols["measures_energy"]
        if not np.isin(energy, ["", "true", "false"]).all() or not np.isin(cols["test"], TESTS).all():
            raise ValueError("values")
        if any((cols[c] == "").any() for c in ("trial_id", "protocol", "controller", "condition_id")):
            raise ValueError("empty")
    except (pa.ArrowInvalid, KeyError, ValueError):
        _locate_bad_cell(path)  # raises with the line and column
        raise
    cols["measures_energy"] = energy == "true"
    cols["stop_rule"] = np.where(cols["stop_rule"] == "", "none", cols["stop_rule"]).astype(object)
    return cols


def _absent_optional_columns(path: Path) -> set[str]:
    """The optional schedule.csv columns (see ``OPTIONAL_COLUMNS``) the file's header lacks."""
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            header = next(csv.reader(fh), [])
    except (OSError, UnicodeDecodeError):
        return set()
    return {c for c in OPTIONAL_COLUMNS if c not in header}


def _locate_bad_cell(path: Path) -> None:
    """Parse schedule.csv row by row to name the first bad cell (raises ``ValueError``)."""
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in column_kinds() if c not in (reader.fieldnames or []) and c not in OPTIONAL_COLUMNS]
        if missing:
            raise ValueError(f"{path}:1: missing column(s) {', '.join(missing)}")
        for row in reader:
            Trial.from_row(row, f"{path}:{reader.line_num}")


def trials_of(columns: dict[str, np.ndarray]) -> list[Trial]:
    """The :class:`Trial` objects of typed schedule columns (see :func:`read_schedule`)."""
    kinds = column_kinds()
    lists = {}
    for c, kind in kinds.items():
        values = columns[c].tolist()
        if kind == "float":
            values = [None if v != v else v for v in values]  # NaN -> None
        elif kind == "optional_int":
            values = [None if v != v else int(v) for v in values]
        elif c == "direction":
            values = [v or None for v in values]
        lists[c] = values
    return trials_from_columns(lists)


def schedule_frame(columns: dict[str, np.ndarray]):
    """Typed schedule columns as a DataFrame with the schedule.csv columns, derived ones computed."""
    import pandas as pd
    df = pd.DataFrame({c: columns[c] for c in column_kinds()})
    df["impulse_ns"] = impulse_ns(df["force_n"], df["duration_ms"])
    df["commanded_rotation_deg"] = commanded_rotation_deg(df["omega_rad_s"], df["duration_s"])
    walk = df["test"].isin(WALK_TESTS).to_numpy()
    df["commanded_distance_m"] = np.where(walk, commanded_distance_m(df["velocity_x_m_s"], df["velocity_y_m_s"],
                                                                     df["duration_s"]), np.nan)
    return df[SCHEDULE_COLUMNS]


def schedule_text(trials: list[Trial]) -> str:
    """schedule.csv's text for ``trials`` (as ``plan`` writes it)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=SCHEDULE_COLUMNS, lineterminator="\n")
    w.writeheader()
    for t in trials:
        w.writerow(t.row())
    return buf.getvalue()
