"""The shipped example reports (docs/digit-report, docs/default-biped-report): written with their records, checked.

:func:`write_example_report` reports on campaign folders as ``sawbench report`` does and
keeps, beside ``summary.json``, what the report was made from: ``records.parquet`` (the
records of every campaign, as loaded) and ``report-options.json`` (the report's options).
:func:`check_example_report` recomputes the report's numbers from those records with the
code as it is now and lists every difference from the shipped ``summary.json``, so a test
(``tests/test_example_reports.py``) fails as soon as a shipped report no longer is what the
code produces: its schema version, the verdict (every row's claim, values, effect,
interval, p-values) and the metric tables.

``docs/regenerate_reports.py`` rebuilds both reports from the current code and seeds.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd

RECORDS = "records.parquet"
OPTIONS = "report-options.json"
#: Relative tolerance of the recomputed numbers (the same code gives the same bits; the
#: tolerance only absorbs the float text of summary.json).
RTOL = 1e-9


def _portable(records: pd.DataFrame) -> pd.DataFrame:
    """Object columns as text where they mix types (parquet needs one type a column)."""
    out = records.copy()
    for col in out.columns:
        if out[col].dtype == object:
            kinds = {type(v) for v in out[col].dropna()}
            if len(kinds) > 1 or kinds & {list, dict, tuple}:
                out[col] = out[col].map(lambda v: None if v is None or (isinstance(v, float) and math.isnan(v))
                                        else json.dumps(v) if isinstance(v, (list, dict, tuple)) else str(v))
    return out


def write_example_report(folders: list[Path], report_dir: Path, keep: tuple[str, ...] = (), **options) -> None:
    """``build_report(folders, report_dir, **options)``, then its records and options beside it.

    ``keep``: files of the calling script in ``report_dir`` (a report replaces only a folder
    of its own), set aside while the report is built and put back after it."""
    from sawbench.report import build_report
    from sawbench.report.build import load_campaign_records

    report_dir = Path(report_dir)
    kept = {name: (report_dir / name).read_bytes() for name in keep if (report_dir / name).exists()}
    for name in (*keep, RECORDS, OPTIONS):  # RECORDS and OPTIONS: written again below
        (report_dir / name).unlink(missing_ok=True)
    build_report(folders, report_dir, **options)
    for name, data in kept.items():
        (report_dir / name).write_bytes(data)
    records, _ = load_campaign_records(folders, options.get("robot_mass_kg"))
    _portable(records).to_parquet(Path(report_dir) / RECORDS, index=False)
    kept = {k: v for k, v in options.items() if k in ("pool_campaigns", "robot_mass_kg", "continuous_test")}
    (Path(report_dir) / OPTIONS).write_text(json.dumps(kept, indent=1) + "\n", encoding="utf-8")


def _same(a, b) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return math.isclose(float(a), float(b), rel_tol=RTOL, abs_tol=1e-12)
    return a == b


def check_example_report(report_dir: Path) -> list[str]:
    """Every difference between a shipped report's summary.json and what the code computes now."""
    from sawbench.report import summary
    from sawbench.report.build import compute_metrics, compute_verdict, label_campaigns

    report_dir = Path(report_dir)
    doc = json.loads((report_dir / "summary.json").read_text(encoding="utf-8"))
    problems = []
    if doc.get("schema_version") != summary.SCHEMA_VERSION:
        return [f"{report_dir.name}: summary.json has schema version {doc.get('schema_version')}, the code writes "
                f"{summary.SCHEMA_VERSION}: regenerate it (docs/regenerate_reports.py)"]
    options = json.loads((report_dir / OPTIONS).read_text(encoding="utf-8"))
    records = label_campaigns(pd.read_parquet(report_dir / RECORDS), options.get("pool_campaigns", False))
    test = options.get("continuous_test", "welch")
    verdict = summary.verdict_rows(compute_verdict(records, test))
    shipped = {(r["metric"], r["group"], r["a"], r["b"]): r for r in doc["verdict"]}
    now = {(r["metric"], r["group"], r["a"], r["b"]): r for r in verdict}
    for key in sorted(set(shipped) | set(now), key=str):
        if key not in now or key not in shipped:
            problems.append(f"{report_dir.name}: verdict row {key} is {'gone' if key not in now else 'new'}")
            continue
        for field in summary.VERDICT_FIELDS:
            if not _same(shipped[key].get(field), now[key].get(field)):
                problems.append(f"{report_dir.name}: verdict {key} {field}: shipped {shipped[key].get(field)!r}, "
                                f"now {now[key].get(field)!r}")
    tables = compute_metrics(records, test)
    for name in ("push", "impulse_tolerance", "rotation", "velocity", "energy"):
        rows = summary.table_rows(name, tables[name])
        if len(rows) != len(doc[name]):
            problems.append(f"{report_dir.name}: {name} has {len(doc[name])} rows shipped, {len(rows)} now")
            continue
        for i, (old, new) in enumerate(zip(doc[name], rows)):
            for field in summary.CONTRACT_FIELDS[name]:
                if not _same(old.get(field), new.get(field)):
                    problems.append(f"{report_dir.name}: {name}[{i}] {field}: shipped {old.get(field)!r}, "
                                    f"now {new.get(field)!r}")
    return problems
