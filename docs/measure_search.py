"""Compare the adaptive push search with the full grid on the shipped robots; write the table
of docs/search.md (section "Proof on the shipped robots").

For each robot (the embedded ``default-biped`` with its default controller, and Digit with the
single-contact policy) two campaigns are simulated:

1. ``<robot>-grid``: ``protocols/push.yaml`` with ``stop_rule: none``: every cell of the grid
   (4 directions x 6 forces x 4 durations) five times, 480 trials;
2. ``<robot>-search``: ``protocols/push-search.yaml`` planned for simulation: per direction x
   duration at most ``budget`` (7) pushes chosen by the search, at most 112 trials;

then, per direction x duration, the grid's impulse tolerance (the report's logistic fit with
its 95 % Fieller interval; where the grid separates successes from falls, its bracket) is
set against the search's posterior J50 with its 95 % credible interval, and the criterion
"the search's J50 lies inside the grid's 95 % interval (or bracket)" is checked. The table,
the trial counts and the command go to docs/search.md (``--no-docs``: printed only).

Example (from the repository root)::

    .venv/bin/python docs/measure_search.py --digit-dir ../shared/third_party/roadrunner-digit \\
        --campaigns out/search --workers 2

Campaign folders that already exist are resumed (recorded trials are not run again);
``--only`` runs some of the parts (a campaign name, or ``table``).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "search.md"
SECTION = "## Proof on the shipped robots"
#: Robot label -> (robot profile, campaign controller name, controller spec).
ROBOTS = {
    "biped": ("default-biped", "default", "default"),
    "digit": ("digit", "single_contact", "single-contact"),
}
CAMPAIGNS = [f"{r}-{kind}" for r in ROBOTS for kind in ("grid", "search")]
PARTS = [*CAMPAIGNS, "table"]
COMMAND = ("`.venv/bin/python docs/measure_search.py --digit-dir ../shared/third_party/roadrunner-digit "
           "--campaigns out/search --workers 2`")


def plan(name: str, folder: Path) -> None:
    """Plan campaign ``name`` (``<robot>-grid`` or ``<robot>-search``) into ``folder``."""
    from sawbench.campaign import plan_campaign
    from sawbench.protocols import load_protocol

    robot_label, kind = name.split("-")
    robot, controller, _ = ROBOTS[robot_label]
    if kind == "grid":
        grid = load_protocol(ROOT / "protocols" / "push.yaml").model_copy(update={"stop_rule": "none"})
        plan_campaign([], [controller], folder, seed=0, robot=robot, protocols=[grid])
    else:
        plan_campaign([ROOT / "protocols" / "push-search.yaml"], [controller], folder, seed=0, robot=robot,
                      simulation=True)


def run_campaign(name: str, folder: Path, workers: int) -> dict:
    """Plan (unless it exists) and simulate (or resume) campaign ``name``; the run's summary."""
    from sawbench.sim.runner import simulate_campaign

    if not (folder / "campaign.yaml").exists():
        plan(name, folder)
    robot, controller, spec = ROBOTS[name.split("-")[0]]
    return simulate_campaign(folder, robot=robot, controller={controller: spec}, workers=workers).model_dump()


def tolerance_rows(folder: Path) -> list[dict]:
    """The ``impulse_tolerance`` rows (per direction x duration) the report computes for ``folder``,
    each with the report's ``push`` rows of its direction and duration under ``cells``."""
    from sawbench.report import compute_metrics
    from sawbench.report.build import load_campaign_records
    from sawbench.report.metrics.search_tolerance import search_protocols

    records, metas = load_campaign_records([folder])
    tables = compute_metrics(records, searches=search_protocols(metas))
    push = tables["push"]
    out = []
    for r in tables["impulse_tolerance"].to_dict("records"):
        if r["duration_ms"] == r["duration_ms"]:  # per duration (pooled rows have NaN)
            cells = push[(push["direction"] == r["direction"]) & (push["duration_ms"] == r["duration_ms"])]
            out.append({**r, "cells": cells.sort_values("impulse_ns").to_dict("records")})
    return out


def crossing_bracket(cells: list[dict]) -> tuple[float, float, str] | None:
    """Where the grid's success rate crosses 50 %: the largest impulse with rate >= 50 % and the
    next stronger one with rate < 50 % (impulses, and the two cells as text); None if it does not cross."""
    run = [c for c in cells if c["trials"]]
    for a, b in zip(run, run[1:]):
        if a["success_rate"] >= 0.5 > b["success_rate"] and all(c["success_rate"] < 0.5 for c in run[run.index(b):]):
            return (a["impulse_ns"], b["impulse_ns"], f"{a['force_n']:g} N: {a['successes']}/{a['trials']}, "
                    f"{b['force_n']:g} N: {b['successes']}/{b['trials']}")
    return None


def run_trials(folder: Path) -> int:
    """Trials run (recorded ``done``) in ``folder``."""
    from sawbench.store import Store
    with Store.open(folder) as store:
        return sum(1 for r in store.current().values() if r.status == "done")


def _num(x) -> bool:
    return x is not None and isinstance(x, (int, float)) and math.isfinite(x)


def grid_interval(g: dict) -> tuple[float, float, str]:
    """The grid's range for J50 and how it reads: the Fieller interval, or the bracket of a
    separated or one-sided grid (an open end is infinite)."""
    status = g["status"]
    if status == "ok" and _num(g["ci_low"]) and _num(g["ci_high"]):
        return g["ci_low"], g["ci_high"], f"{g['impulse_ns_50']:.1f} ({g['ci_low']:.1f}–{g['ci_high']:.1f})"
    if status == "ok":
        return -math.inf, math.inf, f"{g['impulse_ns_50']:.1f} (no finite interval)"
    if status == "separated" and g["bracket_high_ns"] > g["bracket_low_ns"]:
        return (g["bracket_low_ns"], g["bracket_high_ns"],
                f"separated: {g['bracket_low_ns']:.1f}–{g['bracket_high_ns']:.1f}")
    if status == "separated":
        # the report's bracket has no width: one force had both outcomes and every stronger one only
        # falls; the grid then places J50 between that force and the next (where its rate crosses 50 %)
        found = crossing_bracket(g.get("cells", []))
        if found is not None:
            lo, hi, cells = found
            return lo, hi, f"separated at {g['bracket_low_ns']:.1f}; 50 % crossed {lo:.1f}–{hi:.1f} ({cells})"
        return (g["bracket_low_ns"], g["bracket_high_ns"],
                f"separated: {g['bracket_low_ns']:.1f}–{g['bracket_high_ns']:.1f}")
    if status == "no_failures":
        return g["bracket_low_ns"], math.inf, f"no falls: ≥ {g['bracket_low_ns']:.1f}"
    if status in ("no_successes", "below_tested_range"):
        return 0.0, g["bracket_high_ns"], f"all fell: ≤ {g['bracket_high_ns']:.1f}"
    return -math.inf, math.inf, status


def compare(grid: list[dict], search: list[dict]) -> list[dict]:
    """Per direction x duration: the grid's J50 range, the search's J50 and whether it lies inside."""
    by = {(r["direction"], r["duration_ms"]): r for r in search}
    out = []
    for g in sorted(grid, key=lambda r: ("+x -x +y -y".split().index(r["direction"]), r["duration_ms"])):
        s = by.get((g["direction"], g["duration_ms"]))
        lo, hi, text = grid_interval(g)
        row = {"direction": g["direction"], "duration_ms": g["duration_ms"], "grid": text, "grid_status": g["status"],
               "grid_low": lo, "grid_high": hi, "grid_trials": g["trials"]}
        if s is None or not _num(s.get("impulse_ns_50")):
            row.update(search="–", search_trials=0 if s is None else s["trials"], inside=None, stopped=None)
        else:
            j = s["impulse_ns_50"]
            if g["status"] in ("no_failures", "no_successes", "below_tested_range"):
                # the grid only bounds J50 from one side (beyond the tested range): the search agrees
                # when its credible interval reaches that side too
                inside = bool(s["ci_high"] >= lo) if g["status"] == "no_failures" else bool(s["ci_low"] <= hi)
                how = "censored"
            else:
                inside, how = bool(lo <= j <= hi), "point"
            row.update(search=f"{j:.1f} ({s['ci_low']:.1f}–{s['ci_high']:.1f})", search_j50=j,
                       search_trials=s["trials"], stopped=s.get("search_stopped"), inside=inside, how=how,
                       search_note=s.get("note", ""))
        out.append(row)
    return out


def markdown(results: dict, counts: dict) -> str:
    """The section of docs/search.md: the command, the trial counts and one table per robot."""
    lines = [SECTION, "",
             "Made by `docs/measure_search.py` (run from the repository root):", "", COMMAND, "",
             "Per robot, the full grid (`protocols/push.yaml` with `stop_rule: none`: 4 directions × 6 forces × "
             "4 durations × 5 trials) against the search (`protocols/push-search.yaml`, at most 7 trials per "
             "direction × duration). *Grid J50*: the report's logistic fit per direction × duration with its "
             "95 % Fieller interval, or, where the grid's successes and falls are separated (no finite fit), "
             "the bracket between the largest impulse without a fall and the smallest with one; *search J50*: "
             "the posterior median with its 95 % credible interval; *inside*: the search's J50 lies in the "
             "grid's interval (or bracket). Where the grid fell at every force of a duration (or stood at "
             "every one), it only bounds J50 by the range end (*all fell: ≤* the lowest impulse tested, *no "
             "falls: ≥* the highest); the search's range has the same ends, so its median cannot lie beyond "
             "them: there the criterion is that its credible interval reaches that end (*interval reaches "
             "it*). Where the report's separated bracket has no width (one force had both outcomes and "
             "every stronger force only falls), the grid's 50 % crossing lies between that force (success "
             "rate ≥ 50 %) and the next (< 50 %): that is the interval used, with both cells' counts. "
             "Impulses in N·s.", ""]
    lines += ["| robot | grid trials | search trials | ratio | cells inside |", "|---|---|---|---|---|"]
    for robot, rows in results.items():
        c = counts.get(robot, {})
        inside = sum(1 for r in rows if r["inside"])
        ratio = c["search"] / c["grid"] if c.get("grid") else math.nan
        lines.append(f"| {robot} | {c.get('grid', '–')} | {c.get('search', '–')} | {ratio:.1%} | {inside}/{len(rows)} |")
    for robot, rows in results.items():
        lines += ["", f"### {robot}", "",
                  "| direction | duration, ms | grid J50 (95 % interval) | search J50 (95 % credible) | "
                  "search trials | stopped | inside |", "|---|---|---|---|---|---|---|"]
        for r in rows:
            mark = "–" if r["inside"] is None else ("yes" if r["inside"] else "**no**")
            if r.get("how") == "censored" and r["inside"] is not None:
                mark += " (interval reaches it)"
            lines.append(f"| {r['direction']} | {r['duration_ms']:g} | {r['grid']} | {r['search']} | "
                         f"{r['search_trials']} | {r['stopped'] or '–'} | {mark} |")
        kinds = {"ok": 0, "separated": 0, "censored": 0, "other": 0}
        for r in rows:
            st = r["grid_status"]
            kinds["ok" if st == "ok" else "separated" if st == "separated" else
                  "censored" if st in ("no_failures", "no_successes", "below_tested_range") else "other"] += 1
        lines += ["", f"Grid per direction × duration: {kinds['ok']} logistic fits, {kinds['separated']} separated "
                  f"(bracket), {kinds['censored']} censored at a range end"
                  + (f", {kinds['other']} other" if kinds["other"] else "")
                  + f"; the search's J50 agrees in {sum(1 for r in rows if r['inside'])} of {len(rows)}."]
        missed = [r for r in rows if r["inside"] is False]
        if missed:
            lines += ["", "Cells outside: " + "; ".join(
                f"{r['direction']} {r['duration_ms']:g} ms (search {r['search']}, grid {r['grid']})" for r in missed)
                + "."]
    every = [r for rows in results.values() for r in rows]
    fits = sum(1 for r in every if r["grid_status"] == "ok")
    censored = sum(1 for r in every if r.get("how") == "censored")
    crossed = sum(1 for r in every if "50 % crossed" in r["grid"])
    lines += ["", "What this does and does not show: the grid gave a finite logistic fit in "
              f"{fits} of {len(every)} cells (simulated pushes are nearly deterministic, so successes and falls "
              "separate), so the criterion is checked against the grid's bracket; in "
              f"{censored} cells the boundary lies at or beyond an end of the force range for both methods, and "
              "agreement there says only that both find it beyond the range"
              + (f"; in {crossed} cells the report's own bracket has no width and the 50 % crossing of the "
                 "grid's success rates is used (by the zero-width bracket itself those cells would count as "
                 "outside)" if crossed else "") + "."]
    return "\n".join(lines) + "\n"


def write_section(text: str, doc: Path = DOC) -> None:
    """Replace the proof section of ``doc`` (from its heading to the end) with ``text``."""
    body = doc.read_text(encoding="utf-8") if doc.exists() else ""
    at = body.find(SECTION)
    head = body[:at] if at >= 0 else body + ("\n" if body and not body.endswith("\n\n") else "")
    doc.write_text(head + text, encoding="utf-8")


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--digit-dir", type=Path, required=True, help="folder with model/ and policies/ of Digit")
    parser.add_argument("--campaigns", type=Path, default=ROOT / "out" / "search",
                        help="where the campaign folders go (default: out/search)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--only", action="append", choices=PARTS, help="run only this part (repeatable)")
    parser.add_argument("--no-docs", action="store_true", help="print the table; leave docs/search.md alone")
    args = parser.parse_args()
    os.environ["SAWBENCH_DIGIT_DIR"] = str(args.digit_dir.resolve())  # worker processes inherit it
    parts = args.only or PARTS
    args.campaigns.mkdir(parents=True, exist_ok=True)
    runs_path = args.campaigns / "runs.json"
    runs = json.loads(runs_path.read_text()) if runs_path.exists() else {}
    for name in CAMPAIGNS:
        if name in parts:
            runs[name] = run_campaign(name, args.campaigns / name, args.workers)
            runs_path.write_text(json.dumps(runs, indent=1) + "\n")
            print(f"{name}: {runs[name]['trials_run']} trials run in {runs[name]['wall_time_s']:.0f} s", flush=True)
    if "table" not in parts:
        return
    results, counts = {}, {}
    for robot in ROBOTS:
        grid, search = args.campaigns / f"{robot}-grid", args.campaigns / f"{robot}-search"
        if not (grid / "campaign.yaml").exists() or not (search / "campaign.yaml").exists():
            print(f"{robot}: campaigns missing, no table", file=sys.stderr)
            continue
        label = f"{ROBOTS[robot][0]} ({ROBOTS[robot][2]})"
        results[label] = compare(tolerance_rows(grid), tolerance_rows(search))
        counts[label] = {"grid": run_trials(grid), "search": run_trials(search)}
    text = markdown(results, counts)
    print(text)
    if not args.no_docs:
        write_section(text)


if __name__ == "__main__":
    main()
