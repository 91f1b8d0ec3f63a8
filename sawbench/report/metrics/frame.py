"""Checks and normalises the records DataFrame the metric functions work on.

The input is what :func:`sawbench.records.load_records` returns (one row per planned
trial), possibly concatenated over several campaigns. Metric functions call
:func:`prepare` so they also accept frames built by hand (tests, notebooks) as long as
the columns they need are present.
"""
from __future__ import annotations

import threading
from contextlib import contextmanager

import numpy as np
import pandas as pd

from sawbench.errors import ValidationError
from sawbench.trials.trial import WALK_TESTS, TestName, impulse_ns
from sawbench.trials.fields import EXCLUDED, NOT_RUN, PENDING, REQUIRED_OUTCOMES, RUN  # noqa: F401 (re-exported)

BASE_COLUMNS = ("campaign_id", "trial_id", "test", "controller", "source", "status")
#: The settings of each test's trials the report needs (from the schedule).
SETTING_COLUMNS = {
    TestName.PUSH: ("direction", "force_n", "duration_ms"),
    TestName.ROTATION: ("omega_rad_s", "duration_s"),
    TestName.VELOCITY: ("velocity_x_m_s", "velocity_y_m_s", "duration_s"),
    TestName.ENERGY: ("velocity_x_m_s", "velocity_y_m_s", "duration_s"),
}
#: Columns the report needs per test: the settings, then the outcomes a done record carries.
TEST_COLUMNS = {t: SETTING_COLUMNS[t] + REQUIRED_OUTCOMES[t] for t in SETTING_COLUMNS}
OPTIONAL_COLUMNS = (
    "impulse_ns", "measures_energy", "robot_mass_kg", "work_definition", "protocol",
    "protocol_hash", "recorded_at", "measured_force_n", "measured_duration_ms", "robot",
    "steps_taken", "search_step",
)


def _as_bool(series: pd.Series) -> pd.Series:
    """Map True/False/1/0/"true"/"false" to a nullable boolean; anything else is NA."""
    # 1/0 and 1.0/0.0 hash like True/False, so the bool keys cover them too.
    mapping = {True: True, False: False, "true": True, "false": False, "True": True, "False": False}
    try:
        return series.map(mapping).astype("boolean")  # values not in the mapping become NA
    except TypeError:  # an unhashable value somewhere: the slow path
        return series.map(lambda v: mapping.get(v, pd.NA) if not _isna(v) else pd.NA).astype("boolean")


def _isna(v) -> bool:
    try:
        return bool(pd.isna(v))
    except (TypeError, ValueError):
        return False


def prepare(records: pd.DataFrame, test: str | None = None) -> pd.DataFrame:
    """Return a copy of ``records`` with the columns the report needs, typed.

    Raises :class:`ValidationError` naming every missing column. Optional columns
    absent from the frame are added as NaN. When ``test`` is given only that test's rows
    are kept (velocity rows are also kept for ``test="energy"`` when they measure energy).
    Inside :func:`shared` for the same ``records`` object, each ``test`` is prepared once
    and every call gets its own copy of that result.
    """
    memo = getattr(_LOCAL, "memo", None)
    if memo is not None and memo[0] is records:
        cache = memo[1]
        if test not in cache:
            cache[test] = _prepare(records, test)
        # with copy-on-write (always on from pandas 3) a shallow copy is already independent
        return cache[test].copy(deep=not _COPY_ON_WRITE)
    return _prepare(records, test)


_LOCAL = threading.local()
_COPY_ON_WRITE = int(pd.__version__.split(".")[0]) >= 3


@contextmanager
def shared(records: pd.DataFrame, eager: bool = False):
    """Within the block, :func:`prepare` of ``records`` is computed once per test.

    A report prepares the same records a dozen times (each metric, comparison and the
    verdict asks for its test's rows); inside this block the first call does the work and
    later calls copy its result. ``records`` must not be changed inside the block. With
    ``eager``, every test present (and the energy rows, which velocity walks give too) is
    prepared on entering: a report does so before it forks, so that no forked process
    prepares the rows again. A test whose rows lack columns is left to raise where its
    table asks for it.
    """
    previous = getattr(_LOCAL, "memo", None)
    _LOCAL.memo = (records, {})
    try:
        if eager:
            tests = set(records["test"].dropna().astype(str).unique()) if "test" in records else set()
            for test in TEST_COLUMNS:
                if test in tests or (test == TestName.ENERGY and TestName.VELOCITY in tests):
                    try:
                        prepare(records, test)
                    except ValidationError:
                        pass
        yield records
    finally:
        _LOCAL.memo = previous


def _prepare(records: pd.DataFrame, test: str | None) -> pd.DataFrame:
    needed = list(BASE_COLUMNS)
    if test is not None:
        needed += list(TEST_COLUMNS[test])
    missing = [c for c in needed if c not in records.columns]
    if missing:
        raise ValidationError(
            "the records table lacks columns the report needs",
            [f"column {c!r} is missing (expected as in sawbench.records.load_records)" for c in missing],
        )
    # the rows of the test first, then the copy: copying all tests' rows to keep one is the slow part
    if test is not None:
        if test == TestName.ENERGY:
            walk = records["test"].isin(WALK_TESTS)
            work = records["positive_work_j"].notna() if "positive_work_j" in records.columns else False
            df = records[walk & (records["test"].eq(TestName.ENERGY) | work)]
        else:
            df = records[records["test"] == test]
        # selecting rows already made new columns; copying them again (without copy-on-write only
        # a copy is safe to change) costs as much as the selection
        df = df if _COPY_ON_WRITE else df.copy()
    else:
        df = records.copy(deep=not _COPY_ON_WRITE)
    for col in OPTIONAL_COLUMNS + tuple(c for cols in TEST_COLUMNS.values() for c in cols):
        if col not in df.columns:
            df[col] = np.nan
    df["status"] = df["status"].fillna(PENDING).astype(str)
    df["controller"] = df["controller"].astype(str)
    df["source"] = fill_source(df)
    for col in ("force_n", "duration_ms", "impulse_ns", "omega_rad_s", "duration_s",
                "angle_error_deg", "drift_m", "velocity_x_m_s", "velocity_y_m_s",
                "distance_m", "positive_work_j", "robot_mass_kg", "measured_force_n",
                "measured_duration_ms"):
        df[col] = pd.to_numeric(df[col], errors="coerce")
    df["fell"] = _as_bool(df["fell"])
    df["search_step"] = pd.to_numeric(df["search_step"], errors="coerce")
    # An adaptive search slot has no planned force (the search chose it when it ran): its force is
    # the one the record says was applied, and its impulse follows from it.
    searched = df["search_step"].notna() & df["force_n"].isna()
    if searched.any():
        df.loc[searched, "force_n"] = df.loc[searched, "measured_force_n"]
        df.loc[searched, "impulse_ns"] = np.nan
    # The impulse is F * dt (computed as the schedule computes it); recompute where the frame lacks it.
    computed = impulse_ns(df["force_n"], df["duration_ms"])
    df["impulse_ns"] = df["impulse_ns"].where(df["impulse_ns"].notna(), computed)
    return df


UNRECORDED = "unrecorded"


def fill_source(df: pd.DataFrame) -> pd.Series:
    """The source of each row; pending trials (no record yet) take their campaign's.

    A trial without a record has no source. It belongs with the recorded trials of the
    same campaign, controller and test, so it takes their source when that is unambiguous
    (else that of the campaign and controller, else the campaign's only source, else
    ``"unrecorded"``): that keeps an incomplete condition in the same table row as its
    recorded trials.
    """
    src = df["source"].astype(object).where(df["source"].notna(), None)
    if src.notna().all():
        return src.astype(str)
    known = df[src.notna()]
    levels = [["campaign_id", "controller", "test"], ["campaign_id", "controller"], ["campaign_id"]]
    lookups = [known.groupby(keys)["source"].unique() for keys in levels]
    out = src.copy()
    missing = src.isna()
    for idx, cid, ctrl, test in zip(df.index[missing], df["campaign_id"][missing], df["controller"][missing],
                                    df["test"][missing]):
        out[idx] = UNRECORDED
        for key, lookup in zip(((cid, ctrl, test), (cid, ctrl), cid), lookups):
            cands = lookup.get(key)
            if cands is not None and len(cands) == 1:
                out[idx] = str(cands[0])
                break
    return out.astype(str)


def status_counts(df: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """Per group of ``keys``: planned, run (done), not_run, pending and excluded counts."""
    s = df["status"]
    flags = pd.DataFrame({
        "planned": np.ones(len(df), dtype=int),
        "run": (s == RUN).astype(int).to_numpy(),
        "not_run": (s == NOT_RUN).astype(int).to_numpy(),
        "pending": (s == PENDING).astype(int).to_numpy(),
        "excluded": s.isin(EXCLUDED).astype(int).to_numpy(),
    }, index=df.index)
    for k in keys:
        flags[k] = df[k]
    return flags.groupby(keys, dropna=False, sort=True).sum().reset_index()
