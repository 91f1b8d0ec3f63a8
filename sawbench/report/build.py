"""Orchestrates a report: records -> metric tables -> figures, HTML, summary.json, CSVs.

``compute_metrics`` is the pure part (DataFrames in, DataFrames out);
``build_report`` loads campaign folders and writes everything to the output folder.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import pandas as pd

import sawbench
from sawbench.errors import CampaignError
from sawbench.report import output, summary
from sawbench.report.render import background
from sawbench.report.metrics import checks
from sawbench.report.verdict import compare
from sawbench.report.metrics import continuous
from sawbench.report.render import figure_jobs, figure_plan
from sawbench.report.render import figures
from sawbench.report.metrics import frame
from sawbench.report.render import html
from sawbench.report.metrics import push
from sawbench.report.metrics import tolerance
from sawbench.report.render import tradeoff
from sawbench.report.render import verdict_text as verdict_format
from sawbench.report.metrics.campaigns import campaign_headers, label_campaigns, status_counts
from sawbench.report.render.trace_links import trace_links
from sawbench.report.metrics import search_tolerance
from sawbench.report.render.reward_audit import reward_audit_section
from sawbench.report.stats.core import CONTINUOUS_TESTS

TABLES = ("push", "impulse_tolerance", "rotation", "velocity", "energy", "comparisons", "sim_vs_hardware")
MAX_WARNINGS_SHOWN = 50
MAX_TABLE_ROWS = 400


@dataclass
class ReportResult:
    """What ``build_report`` wrote, and the summary it wrote into ``summary.json``."""

    out_dir: Path
    html: Path
    summary: Path
    figures: list[Path] = field(default_factory=list)
    tables: dict[str, Path] = field(default_factory=dict)
    warnings: pd.DataFrame = field(default_factory=pd.DataFrame)
    summary_doc: dict = field(default_factory=dict)


def compute_metrics(records: pd.DataFrame, continuous_test: str = "welch",
                    searches: dict | None = None) -> dict[str, pd.DataFrame]:
    """All metric and comparison tables for a records DataFrame (see each module).

    ``searches``: push protocols with a ``search:`` section by hash (see
    :func:`sawbench.report.metrics.search_tolerance.search_protocols`), for the searched conditions' tolerance.
    The ``sim_vs_hardware`` table comes from the verdict's rows, computed here too."""
    _check_test(continuous_test)
    tables = metric_tables(records, searches)
    tables.update(comparison_tables(records))
    tables["sim_vs_hardware"] = compare.sim_vs_hardware(compute_verdict(records, continuous_test))
    return tables


def _check_test(continuous_test: str) -> None:
    if continuous_test not in CONTINUOUS_TESTS:
        raise ValueError(f"unknown continuous test {continuous_test!r}; available: {', '.join(CONTINUOUS_TESTS)}")


def metric_tables(records: pd.DataFrame, searches: dict | None = None) -> dict[str, pd.DataFrame]:
    """The tables the figures are drawn from: push, impulse_tolerance, rotation, velocity, energy.

    (:func:`compute_metrics` without the comparisons; a report starts drawing once these exist.)
    """
    return {
        "push": push.push_success(records),
        "impulse_tolerance": tolerance.impulse_tolerance(records, searches=searches),
        "rotation": continuous.rotation_accuracy(records),
        "velocity": continuous.velocity_accuracy(records),
        "energy": continuous.energy_efficiency(records),
    }


def comparison_tables(records: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """The descriptive ``comparisons`` table of :func:`compute_metrics` (push, condition by condition)."""
    return {"comparisons": compare.push_condition_comparisons(records)}


def load_campaign_records(campaign_dirs: list[Path], robot_mass_kg: float | None = None
                          ) -> tuple[pd.DataFrame, dict]:
    """Load and concatenate the records of several campaign folders."""
    from sawbench.campaign import load_campaign
    from sawbench.records import load_records

    frames, metas = [], {}
    with background.collector_paused():  # the records' rows are many objects and no cycles
        for d in campaign_dirs:
            d = Path(d)
            if not d.is_dir():
                raise CampaignError(f"campaign folder {str(d)!r} does not exist")
            meta = load_campaign(d, check=False)  # a changed folder is reported with warnings
            df = load_records(d, robot_mass_kg=robot_mass_kg, campaign=meta)
            metas[str(meta.campaign_id)] = meta
            frames.append(df)
    ids = [str(m) for m in metas]
    if len(set(ids)) < len(campaign_dirs):
        raise CampaignError("the same campaign was given twice: " + ", ".join(str(d) for d in campaign_dirs))
    return pd.concat(frames, ignore_index=True), metas


def build_report(campaign_dirs, out_dir: Path, *, continuous_test: str = "welch", pool_campaigns: bool = False,
                 robot_mass_kg: float | None = None, template_dir: Path | None = None, formats=("png",),
                 progress: Callable[[str], None] | None = None, parallel: bool = True) -> ReportResult:
    """Report on one or more campaign folders into ``out_dir``.

    Writes ``report.html``, ``summary.json``, ``figures/`` (PNG; SVG too with
    ``formats=("png", "svg")``) and ``tables/<table>.csv``. ``robot_mass_kg`` (when known)
    enables the cost of transport.
    """
    dirs = [Path(d) for d in ([campaign_dirs] if isinstance(campaign_dirs, (str, Path)) else campaign_dirs)]
    if not dirs:
        raise CampaignError("no campaign folder given")
    if progress:
        progress("loading records")
    records, metas = load_campaign_records(dirs, robot_mass_kg)
    return build_report_from_records(records, out_dir, campaigns=metas, continuous_test=continuous_test,
                                     pool_campaigns=pool_campaigns, template_dir=template_dir, formats=formats,
                                     progress=progress, parallel=parallel)


def _warning_groups(warn: pd.DataFrame) -> list[dict]:
    groups = []
    for cat, g in warn.groupby("category", sort=False):
        items = []
        for r in g.head(MAX_WARNINGS_SHOWN).itertuples(index=False):
            who = f"{r.controller} ({r.source})" if r.controller else ""
            where = " ".join(p for p in (who, r.test, r.condition) if p)
            items.append(f"{where}: {r.message}" if where else r.message)
        groups.append({"category": cat, "count": len(g), "entries": items, "truncated": len(g) > MAX_WARNINGS_SHOWN})
    return groups


def energy_counts(records: pd.DataFrame) -> dict | None:
    """The planned energy measurements of the records and how many are missing, for the first screen
    (:func:`sawbench.records.progress.energy_totals`); None when no campaign measures energy."""
    from sawbench.records.progress import energy_totals

    if not len(records) or not {"measures_energy", "positive_work_j"} <= set(records.columns):
        return None
    return energy_totals(None, records)


def compute_verdict(records: pd.DataFrame, continuous_test: str = "welch") -> list[dict]:
    """The verdict rows of :func:`sawbench.report.verdict.rows.verdict_rows`, as a list of dicts."""
    from sawbench.report.verdict.rows import verdict_rows

    rows = verdict_rows(records, continuous_test=continuous_test)
    return rows.to_dict("records") if isinstance(rows, pd.DataFrame) else list(rows)


def _columns(names: list[str]) -> list[tuple[str, str]]:
    return html.column_labels(names)


def _write_tables_and_summary(records, tables, out_dir, campaigns, verdict_rows, generated_at, step):
    """Warnings, campaign headers, the CSV tables, the verdict and ``summary.json``.

    ``verdict_rows()`` returns the verdict rows (computed meanwhile in another process).
    """
    warn = checks.report_warnings(records)
    heads = campaign_headers(records, campaigns)

    verdict = verdict_rows()
    tables["sim_vs_hardware"] = compare.sim_vs_hardware(verdict)
    step("writing tables")
    table_paths = {}
    for name in TABLES:
        path = out_dir / "tables" / f"{name}.csv"
        tables[name].to_csv(path, index=False)
        table_paths[name] = path
    warn_path = out_dir / "tables" / "warnings.csv"
    warn.to_csv(warn_path, index=False)
    table_paths["warnings"] = warn_path
    from sawbench.report.verdict.rows import why_no_verdict

    doc = summary.build_summary(tables, heads, warn, sawbench.__version__, generated_at, verdict=verdict,
                                verdict_empty_reason=None if verdict else why_no_verdict(records))
    summary_path = summary.write_summary(doc, out_dir / "summary.json")
    verdict_path = out_dir / "tables" / "verdict.csv"
    pd.DataFrame(doc["verdict"], columns=summary.VERDICT_FIELDS).to_csv(verdict_path, index=False)
    table_paths["verdict"] = verdict_path
    return warn, heads, table_paths, doc, summary_path


def build_report_from_records(records: pd.DataFrame, out_dir: Path, *, campaigns: dict | None = None,
                              continuous_test: str = "welch", pool_campaigns: bool = False,
                              template_dir: Path | None = None, formats=("png",),
                              progress: Callable[[str], None] | None = None,
                              generated_at: datetime | None = None, parallel: bool = True) -> ReportResult:
    """Report on an already loaded records DataFrame (see :func:`build_report`).

    ``formats``: the figure files to keep ("png", "svg"; the PNG is always drawn, for the HTML).
    With ``parallel`` (the default) the figures are drawn by forked processes while the
    warnings, tables, verdict and ``summary.json`` are computed here, and by this process
    when that is done (:mod:`sawbench.report.render.figure_jobs`); the files and numbers are the
    same either way. A figure whose inputs did not change since the last report into
    ``out_dir`` is taken from its files instead of drawn again.
    """
    step = progress or (lambda _msg: None)
    _check_test(continuous_test)
    out_dir = Path(out_dir)
    stage = output.begin(out_dir)  # built aside and moved into place whole (see sawbench.report.output)
    try:
        (stage / "tables").mkdir(parents=True, exist_ok=True)
        records = label_campaigns(records, pool_campaigns)
        # each test's rows prepared once for every table and the verdict, before the forks; no cyclic
        # garbage collection (here or in the forked processes) until the report is done
        with background.collector_paused(), frame.shared(records, eager=True):
            result = _build(records, stage, campaigns, continuous_test, template_dir, formats, step, generated_at,
                            parallel)
        output.finish(stage, out_dir)
    except BaseException:
        output.abandon(stage)
        raise
    moved = lambda p: out_dir / Path(p).relative_to(stage)  # noqa: E731
    return ReportResult(out_dir=out_dir, html=moved(result.html), summary=moved(result.summary),
                        figures=[moved(p) for p in result.figures],
                        tables={k: moved(p) for k, p in result.tables.items()}, warnings=result.warnings,
                        summary_doc=result.summary_doc)


def _comparison_display(comp: pd.DataFrame) -> pd.DataFrame:
    """The comparisons table as the report shows it: each side one "controller (source)" column and
    the trials of both in one, so that it fits a 1366 px screen and an A4 page."""
    if comp.empty:
        return comp.assign(side_a=[], side_b=[], n=[])
    return comp.assign(side_a=comp["controller_a"].astype(str) + " (" + comp["source_a"].astype(str) + ")",
                       side_b=comp["controller_b"].astype(str) + " (" + comp["source_b"].astype(str) + ")",
                       n=comp["n_a"].astype(str) + " vs " + comp["n_b"].astype(str))


def _html_tables(t: dict[str, pd.DataFrame]) -> dict[str, str]:
    """The report's metric and comparison tables as HTML, by table name."""
    return {
        "push": html.html_table(t["push"], _columns(push.PUSH_COLUMNS), max_rows=MAX_TABLE_ROWS),
        "impulse_tolerance": html.html_table(t["impulse_tolerance"], html.column_labels(
            ["controller", "source", "direction", "duration_ms", "status", "trials", "levels",
             "impulse_ns_50", "ci_low", "ci_high", "impulse_ns_90", "ci90_low", "ci90_high",
             "bracket_low_ns", "bracket_high_ns", "extrapolated_50", "extrapolated_90"], html.TOLERANCE_HEADERS),
            max_rows=MAX_TABLE_ROWS),
        "rotation": html.html_table(t["rotation"], _columns(continuous.ROTATION_COLUMNS), max_rows=MAX_TABLE_ROWS),
        "velocity": html.html_table(t["velocity"], _columns(continuous.VELOCITY_COLUMNS[:10]),
                                    max_rows=MAX_TABLE_ROWS),
        "energy": html.html_table(t["energy"], _columns(
            ["controller", "source", "commanded_m_s", "duration_s", "work_definition", "trials",
             "positive_work_j_mean", "positive_work_j_std", "energy_j_per_m_mean", "energy_j_per_m_std",
             "robot_mass_kg", "cost_of_transport_mean", "cost_of_transport_std"]), max_rows=MAX_TABLE_ROWS),
        "comparisons": html.html_table(_comparison_display(t["comparisons"]), [
            ("condition", "condition"), ("side_a", "a"), ("side_b", "b"), ("n", "trials (a vs b)"),
            ("value_a", "success a"), ("value_b", "success b"), ("difference", "difference (a − b)"),
            ("statistic", "odds ratio"), ("p_value", "Fisher p"), ("note", "note")],
            max_rows=MAX_TABLE_ROWS, sort_by=["condition", "side_a", "side_b"]),
        "sim_vs_hardware": html.html_table(t["sim_vs_hardware"], _columns(compare.SIM_HW_COLUMNS),
                                           max_rows=MAX_TABLE_ROWS, sort_by=["metric", "condition", "controller"]),
    }


def _build(records, out_dir, campaigns, continuous_test, template_dir, formats, step, generated_at, parallel):
    step("computing metrics")
    # the verdict needs only the records: a forked process computes it while the metric tables,
    # warnings and CSVs are computed here (and the figures drawn; see figure_jobs)
    verdict = background.start(lambda: compute_verdict(records, continuous_test), parallel)
    drawing = audit = None
    try:
        tables = metric_tables(records, search_tolerance.search_protocols(campaigns))
        colours = figures.controller_colours(records["controller"].astype(str).unique()) if len(records) else {}
        labels = figures.series_labels(records)
        dirs = {str(k): Path(m.path) for k, m in (campaigns or {}).items() if getattr(m, "path", None) is not None}
        # the figures are drawn by forked processes as soon as their tables exist, while the comparisons,
        # warnings, CSVs and summary are computed here; then here too (see figure_jobs)
        jobs = figure_plan.figure_jobs_for(tables, colours, labels, records, dirs)
        drawing = figure_jobs.Drawing(jobs, out_dir / "figures", formats, parallel)
        tables.update(comparison_tables(records))
        # the reward audit reads every simulated trace (tens of ms each): another forked process
        traced = any((d / "traces").is_dir() for d in dirs.values())
        audit = background.start(lambda: reward_audit_section(records, dirs), parallel and traced)

        generated_at = generated_at or datetime.now(timezone.utc)
        warn, heads, table_paths, doc, summary_path = _write_tables_and_summary(
            records, tables, out_dir, campaigns, verdict.result, generated_at, step)
        # the HTML tables are rendered while the forked processes still draw: the cores stay busy
        html_tables = _html_tables(tables)
        traces = trace_links(records, dirs, out_dir)
    except BaseException:
        verdict.cancel()
        if audit is not None:
            audit.cancel()
        if drawing is not None:
            drawing.cancel()
        raise

    step("drawing figures")
    figs, panels, fig_paths = figure_plan.figure_sections(drawing.finish(), jobs, formats)

    step("rendering HTML")
    t = tables
    context = {
        "title": verdict_format.title(doc["verdict"], heads),
        "generated_at": generated_at.strftime("%Y-%m-%d %H:%M UTC"),
        "sawbench_version": sawbench.__version__,
        "campaigns": heads,
        # a campaign folder that no longer matches what was planned: said on the first screen
        "folder_problems": [f"{cid}: {problem}" for cid, meta in (campaigns or {}).items()
                            for problem in getattr(meta, "problems", None) or []],
        "totals": status_counts(records) if len(records) else status_counts(pd.DataFrame({"status": []})),
        "energy_measurements": energy_counts(records),
        "controllers": [{"name": c, "colour": col} for c, col in colours.items()],
        "sources": sorted(records["source"].dropna().astype(str).unique()) if len(records) else [],
        "warnings": _warning_groups(warn),
        "warnings_total": len(warn),
        "verdict": {"rows": verdict_format.display_rows(doc["verdict"]), "panels": panels,
                    "headline": verdict_format.headline(doc["verdict"]),
                    "caption": tradeoff.CAPTION, "note": verdict_format.VERDICT_NOTE,
                    "empty": doc.get("verdict_empty_reason") or verdict_format.NO_VERDICT},
        "push": {
            "figures": figs["push"], "tolerance_figures": figs["tolerance"],
            "table": html_tables["push"], "tolerance_table": html_tables["impulse_tolerance"],
        },
        "rotation": {"figures": figs["rotation"], "table": html_tables["rotation"]},
        "velocity": {"figures": figs["walk"], "table": html_tables["velocity"]},
        "energy": {"power_figures": figs["power"], "power_note": figs["power_note"], "table": html_tables["energy"]},
        "comparisons": {
            "note": summary.METHODS["comparisons"][:1].upper() + summary.METHODS["comparisons"][1:] + ".",
            "table": html_tables["comparisons"],
        },
        "sim_hw": {
            "note": summary.METHODS["sim_vs_hardware"] + ".",
            "straddle": compare.velocity_command_straddle(t["velocity"]),
            "table": html_tables["sim_vs_hardware"],
        },
        "methods": [(k.replace("_", " "), v) for k, v in summary.METHODS.items()],
        "traces": traces,
        "reward_audit": audit.result(),
    }
    html_path = out_dir / "report.html"
    html_path.write_text(html.render_report(context, template_dir), encoding="utf-8")
    step("done")
    return ReportResult(out_dir=out_dir, html=html_path, summary=summary_path, figures=fig_paths,
                        tables=table_paths, warnings=warn, summary_doc=doc)
