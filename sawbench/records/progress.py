"""Campaign progress (``sawbench status``) and exports (``sawbench export``)."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import pandas as pd

from ..errors import ValidationError
from ..outputs import check_output
from ..store import Store
from ..trials.fields import PROGRESS_STATUSES, fields_of
from ..trials.trial import TESTS, TestName
from .frame import load_records

EXPORT_FORMATS = ("csv", "parquet", "jsonl")


def progress_table(campaign_dir: str | Path) -> pd.DataFrame:
    """Counts of trials per test and controller by status (done, pending, not_run, ...); tests
    and controllers in the order the schedule first names them."""
    df = load_records(campaign_dir)
    table = (df.groupby(["test", "controller", "status"]).size().unstack("status", fill_value=0)
             .reindex(columns=list(PROGRESS_STATUSES), fill_value=0))
    planned = set(table.index)
    table = table.reindex(pd.MultiIndex.from_tuples(
        [(t, c) for t in df["test"].unique() for c in df["controller"].unique() if (t, c) in planned],
        names=["test", "controller"]))
    table["total"] = table.sum(axis=1)
    if TestName.PUSH in set(df["test"]):
        push = df[(df.test == TestName.PUSH) & (df.status == "done")]
        fell = push.groupby("controller")["fell"].apply(lambda s: int(s.astype(bool).sum()))
        table["falls"] = [int(fell.get(c, 0)) if t == TestName.PUSH else 0 for t, c in table.index]
    return table.reset_index()


#: Columns of :func:`energy_progress`, after ``controller``.
ENERGY_COLUMNS = ("planned", "measured", "walked_without_log", "to_walk", "not_walked")


def energy_progress(campaign_dir: str | Path, frame: pd.DataFrame | None = None) -> pd.DataFrame:
    """The planned energy measurements per controller, and how many are taken.

    A planned energy measurement is a walk whose protocol measures energy (an energy trial,
    or a velocity walk an energy protocol shares). Per controller: ``planned``; ``measured``
    (done, its energy computed from a motor log); ``walked_without_log`` (done, no energy:
    its log is still to be given, ``record --trial ID --log FILE --reason ...``); ``to_walk``
    (no record yet); ``not_walked`` (aborted, invalid or not run). Empty (no rows) when the
    campaign measures no energy. ``frame``: the campaign's :func:`load_records` frame, if
    already read.
    """
    df = load_records(campaign_dir) if frame is None else frame
    walks = df[energy_walks(df)]
    done = walks["status"] == "done"
    measured = done & pd.to_numeric(walks["positive_work_j"], errors="coerce").notna()
    parts = {"planned": pd.Series(True, index=walks.index), "measured": measured,
             "walked_without_log": done & ~measured, "to_walk": walks["status"] == "pending",
             "not_walked": ~done & (walks["status"] != "pending")}
    counts = pd.DataFrame({k: v.astype(int) for k, v in parts.items()}).assign(controller=walks["controller"])
    order = list(dict.fromkeys(walks["controller"]))
    table = counts.groupby("controller", sort=False)[list(ENERGY_COLUMNS)].sum().reindex(order)
    return table.reset_index()


def energy_walks(frame: pd.DataFrame) -> pd.Series:
    """Which rows of a :func:`load_records` frame are walks that measure energy."""
    shared = frame["measures_energy"].fillna(False).astype(bool)
    return (frame["test"] == TestName.ENERGY) | ((frame["test"] == TestName.VELOCITY) & shared)


def walks_without_log(frame: pd.DataFrame) -> list[str]:
    """Ids of the energy walks recorded done without an energy value (their motor log is still to be given), in run order."""
    done = frame[energy_walks(frame) & (frame["status"] == "done")]
    lacking = done[pd.to_numeric(done["positive_work_j"], errors="coerce").isna()]
    return list(lacking.sort_values("order")["trial_id"])


def energy_totals(campaign_dir: str | Path | None, frame: pd.DataFrame | None = None) -> dict[str, int] | None:
    """:func:`energy_progress` summed over controllers, with ``missing`` (planned minus
    measured); None when the campaign measures no energy."""
    table = energy_progress(campaign_dir, frame)
    if not len(table):
        return None
    totals = {k: int(table[k].sum()) for k in ENERGY_COLUMNS}
    return {**totals, "missing": totals["planned"] - totals["measured"]}


def missing_energy_measurements(campaign_dir: str | Path, frame: pd.DataFrame | None = None) -> int:
    """How many planned energy measurements are not taken yet (every planned one without an energy value).

    What the report's first screen states; the detail per controller is :func:`energy_progress`.
    """
    totals = energy_totals(campaign_dir, frame)
    return totals["missing"] if totals else 0


def export_records(campaign_dir: str | Path, fmt: str, out: str | Path | None = None,
                   all_versions: bool = False, overwrite: bool = False) -> Path:
    """Write the records (current, or every version) as CSV, Parquet or JSON Lines.

    Current records are joined with the schedule (the columns of
    :func:`sawbench.records.load_records`); ``all_versions`` writes every stored
    version as it was recorded (one JSON object per line for jsonl).
    """
    if fmt not in EXPORT_FORMATS:
        raise ValidationError(f"--format: expected one of {', '.join(EXPORT_FORMATS)}, got {fmt!r}")
    campaign_dir = Path(campaign_dir)
    suffix = "_history" if all_versions else ""
    out = check_output(Path(out) if out else campaign_dir / f"records{suffix}.{fmt}", overwrite=overwrite)
    if all_versions:
        with Store.open(campaign_dir, read_only=True) as store:
            rows = store.all_versions()
        df = pd.DataFrame(rows)
        if "sim" in df:
            df["sim"] = df["sim"].map(lambda v: json.dumps(v) if v is not None else None)
    else:
        df = load_records(campaign_dir)
    df = whole_numbers(df)
    tmp = out.with_name(out.name + ".part")
    try:
        if fmt == "csv":
            # every text cell quoted: a note keeps any character (CR, LF, NUL, quotes, commas), and a
            # line break inside it never starts a row
            csv_safe(df).to_csv(tmp, index=False, quoting=csv.QUOTE_NONNUMERIC, lineterminator="\r\n")
        elif fmt == "parquet":
            df.astype({c: "string" for c in df.columns if df[c].dtype == object}).to_parquet(tmp, index=False)
        else:
            df.to_json(tmp, orient="records", lines=True, date_format="iso")
        tmp.replace(out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return out


#: Columns that hold whole numbers (exported as ``2``, never ``2.0``, even beside empty cells).
INTEGER_COLUMNS = ("order", "repeat", "version", "search_step", "schema_version",
                   *dict.fromkeys(f.name for t in TESTS for f in fields_of(t) if f.kind == "integer"))
#: Columns of names sawbench makes and checks (never a formula, so never given an apostrophe).
IDENTIFIER_COLUMNS = ("campaign_id", "trial_id", "test", "protocol", "controller", "condition_id", "direction",
                      "stop_rule", "source", "status", "protocol_hash", "log_sha256", "log_file", "recorded_at")


def whole_numbers(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` with the :data:`INTEGER_COLUMNS` as nullable integers (where every value is whole)."""
    out = df.copy()
    for col in INTEGER_COLUMNS:
        if col in out and out[col].dtype != object:
            values = pd.to_numeric(out[col], errors="coerce")
            known = values.dropna()
            if len(known) == values.notna().sum() and (known == known.round()).all():
                out[col] = values.astype("Int64")
    return out


#: Text that a spreadsheet would run as a formula when the CSV is opened.
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def csv_safe(df: pd.DataFrame) -> pd.DataFrame:
    """A copy whose text cells cannot run as spreadsheet formulas: those starting with
    ``= + - @``, a tab or a carriage return get a leading apostrophe (numbers, and the
    names sawbench makes such as the direction ``+x``, are left alone)."""
    out = df.copy()
    for col in out.columns:
        if col in IDENTIFIER_COLUMNS:
            continue
        if pd.api.types.is_object_dtype(out[col]) or pd.api.types.is_string_dtype(out[col]):
            out[col] = out[col].map(lambda v: "'" + v if isinstance(v, str) and v.startswith(FORMULA_START) else v)
    return out
