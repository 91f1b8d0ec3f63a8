"""Campaign progress (``sawbench status``) and exports (``sawbench export``)."""
from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from ..errors import ValidationError
from ..outputs import check_output
from ..store import Store
from ..trials.fields import PROGRESS_STATUSES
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
    if "push" in set(df["test"]):
        push = df[(df.test == "push") & (df.status == "done")]
        fell = push.groupby("controller")["fell"].apply(lambda s: int(s.astype(bool).sum()))
        table["falls"] = [int(fell.get(c, 0)) if t == "push" else 0 for t, c in table.index]
    return table.reset_index()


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
    tmp = out.with_name(out.name + ".part")
    if fmt == "csv":
        csv_safe(df).to_csv(tmp, index=False)
    elif fmt == "parquet":
        df.astype({c: "string" for c in df.columns if df[c].dtype == object}).to_parquet(tmp, index=False)
    else:
        df.to_json(tmp, orient="records", lines=True, date_format="iso")
    tmp.replace(out)
    return out


#: Text that a spreadsheet would run as a formula when the CSV is opened.
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def csv_safe(df: pd.DataFrame) -> pd.DataFrame:
    """A copy whose text cells cannot run as spreadsheet formulas: those starting with
    ``= + - @``, a tab or a carriage return get a leading apostrophe (numbers are left alone)."""
    out = df.copy()
    for col in out.columns:
        if pd.api.types.is_object_dtype(out[col]) or pd.api.types.is_string_dtype(out[col]):
            out[col] = out[col].map(lambda v: "'" + v if isinstance(v, str) and v.startswith(FORMULA_START) else v)
    return out
