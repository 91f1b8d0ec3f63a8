"""Benchmark: the full report of about 100 000 trial records read from real stores.

Run: python benchmarks/bench_report.py [--records 100000] [--stores DIR] [--profile FILE] [--serial] [--svg]
     [--repeat N]

Plans two campaign folders (hardware and simulation, five controllers, all four tests),
fills their record stores with synthetic outcomes of a known shape (fixed seed), then
times, in the same run:

- the baseline: reading the same stores into pandas without sawbench (``pd.read_sql``
  of the current payloads, one ``json.loads`` per record, ``pd.DataFrame``);
- the full report: ``build_report`` on the two folders into a new folder (load, metrics,
  verdict, warnings, CSVs, summary.json, the figures as PNG (``--svg``: and SVG), report.html);
- the same report again into the same folder, where the figure cache holds every figure
  (nothing changed, so nothing is redrawn).

It prints the times, their ratios to the baseline, the CPU time of the report (this process
and the forked processes that compute the verdict and draw figures; ``--serial`` draws them
here), that CPU time per core (the least wall time the report could take on idle cores) and
the load average (the machine is shared, so a time means little without it). ``--repeat N``
measures N times and prints each run, the best and the median. The target is 3 s or less for the full report
on a 2-core machine. ``--stores DIR`` keeps the campaign folders there and reuses them on the
next run (building them takes a minute); ``--profile FILE`` writes a cProfile of the first
full report.
"""
from __future__ import annotations

import argparse
import cProfile
import json
import os
import resource
import shutil
import sqlite3
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from sawbench.campaign import load_campaign, plan_campaign
from sawbench.report.build import build_report
from sawbench.store import Store
from sawbench.trials.models import RECORD_TYPES

CONTROLLERS = ["agility", "clock", "single_contact", "single_contact_pp", "walk_only"]
SOURCES = ["hardware", "sim"]
ROBOT_MASS_KG = 48.0
#: Shares of the trials: push, rotation, velocity walks, energy walks (protocols allow at most
#: 100 repeats per condition, so 100 000 trials need five controllers in two campaigns).
SHARES = {"push": 0.95, "rotation": 0.03, "velocity": 0.01, "energy": 0.01}
PUSH_CONDITIONS = 4 * 6 * 4  # directions x forces x durations of protocols/push.yaml
ROTATION_CONDITIONS = 3


def _protocols(folder: Path, per_campaign: int) -> list[Path]:
    """The shipped protocols with repeats scaled so a campaign holds about ``per_campaign`` trials."""
    import yaml

    root = Path(__file__).resolve().parents[1] / "protocols"
    per_controller = per_campaign / len(CONTROLLERS)
    repeats = {"push": ("trials_per_condition", per_controller * SHARES["push"] / PUSH_CONDITIONS),
               "rotation": ("trials", per_controller * SHARES["rotation"] / ROTATION_CONDITIONS),
               "velocity": ("trials", per_controller * SHARES["velocity"]),
               "energy": ("trials", per_controller * SHARES["energy"])}
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, (key, n) in repeats.items():
        doc = yaml.safe_load((root / f"{name}.yaml").read_text(encoding="utf-8"))
        doc[key] = min(100, max(2, int(round(n))))
        if name == "energy":
            doc["share_velocity_walk"] = False  # its own walks, so every walk carries one kind of record
        path = folder / f"{name}.yaml"
        path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
        paths.append(path)
    return paths


def _outcome(trial, ci: int, source: str, rng: np.random.Generator) -> dict:
    """A synthetic outcome: controller ``ci`` tolerates more impulse, walks a little faster."""
    if trial.test == "push":
        if rng.random() < 0.03:
            return {"status": "not_run", "reason": None}
        tol = 40.0 + 12.0 * ci
        p_stand = 1.0 / (1.0 + np.exp((trial.impulse_ns - tol) / 6.0))
        return {"fell": bool(rng.random() > p_stand), "steps_taken": int(rng.integers(0, 4))}
    if trial.test == "rotation":
        return {"angle_error_deg": float(rng.normal(2.0 * ci, 3.0 + trial.duration_s / 10)),
                "drift_m": float(abs(rng.normal(0.05 * trial.duration_s / 5, 0.05)))}
    speed = 1.0 + 0.05 * ci - (0.1 if source == "sim" else 0.0)
    dist = float(rng.normal(10 * speed, 0.3))
    out = {"distance_m": dist, "lateral_offset_m": float(rng.normal(0, 0.1))}
    if trial.test == "energy":
        out.update(positive_work_j=float(dist * rng.normal(150 + 10 * ci, 8)), work_definition="positive_per_joint")
    return out


def build_stores(folder: Path, n_target: int = 100_000, seed: int = 0) -> list[Path]:
    """Plan the two campaigns in ``folder`` and fill their stores (reused when already there)."""
    dirs = [folder / src for src in SOURCES]
    if all((d / "store.sqlite").exists() for d in dirs):
        return dirs
    rng = np.random.default_rng(seed)
    protos = _protocols(folder / "protocols", n_target // len(SOURCES))
    for src, d in zip(SOURCES, dirs):
        campaign = plan_campaign(protos, CONTROLLERS, d, seed=seed, robot="digit", force=True)
        hashes = campaign.protocol_hashes
        records = []
        for t in campaign.schedule:
            outcome = _outcome(t, CONTROLLERS.index(t.controller), src, rng)
            sim = {"robot_mass_kg": float(ROBOT_MASS_KG * rng.uniform(0.97, 1.03)), "seed": int(t.order)} \
                if src == "sim" else None
            records.append(RECORD_TYPES[t.test].model_validate({
                "campaign_id": campaign.campaign_id, "trial_id": t.trial_id, "test": t.test,
                "controller": t.controller, "source": src, "robot": "digit", "protocol_hash": hashes[t.protocol],
                "recorded_at": "2025-01-01T00:00:00+00:00", "sim": sim, **outcome}))
        with Store.open(d) as store:
            store.append_many(records)
    return dirs


def baseline_read(dirs: list[Path]) -> pd.DataFrame:
    """The same stores read into pandas without sawbench: SQL, one json.loads per payload."""
    frames = []
    for d in dirs:
        with sqlite3.connect(d / "store.sqlite") as conn:
            raw = pd.read_sql("SELECT r.payload FROM records r JOIN (SELECT trial_id, MAX(version) v FROM records "
                              "GROUP BY trial_id) m ON r.trial_id = m.trial_id AND r.version = m.v", conn)
        frames.append(pd.DataFrame([json.loads(p) for p in raw["payload"]]))
    return pd.concat(frames, ignore_index=True)


def _cpu() -> tuple[float, float]:
    """CPU seconds (user + system) used so far by this process and by its finished children."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime, kids.ru_utime + kids.ru_stime


def _time_report(dirs, out, *, serial: bool, formats, profile: cProfile.Profile | None = None) -> dict:
    """One full report into ``out``: wall and CPU seconds, stages, load average before and after."""
    marks: list[tuple[str, float]] = []
    load_before = os.getloadavg()
    cpu0 = _cpu()
    t0 = time.perf_counter()
    if profile:
        profile.enable()
    result = build_report(dirs, out, robot_mass_kg=ROBOT_MASS_KG, parallel=not serial, formats=formats,
                          progress=lambda step: marks.append((step, time.perf_counter())))
    if profile:
        profile.disable()
    wall = time.perf_counter() - t0
    cpu = [b - a for a, b in zip(cpu0, _cpu())]
    stages = [(name, end - start) for (name, start), (_, end) in zip(marks, marks[1:])]
    return {"wall": wall, "cpu": cpu, "stages": stages, "load": (load_before, os.getloadavg()),
            "size": result.html.stat().st_size, "files": len(result.figures)}


def _print_run(label: str, r: dict, t_base: float, serial: bool) -> None:
    print(f"{label}: {r['wall']:.2f} s (ratio to the baseline {r['wall'] / t_base:.2f})"
          + ("" if r["wall"] <= 3.0 else "  [over the 3 s target]"))
    total = sum(r["cpu"])
    cores = os.cpu_count() or 1
    print(f"  CPU: {r['cpu'][0]:.2f} s in this process, {r['cpu'][1]:.2f} s in the forked processes (verdict, "
          f"figures), {total:.2f} s in all" + (" (figures drawn here: --serial)" if serial else "")
          + f"; {total / cores:.2f} s of it per core on {cores} cores")
    print("  stages: " + ", ".join(f"{name} {dt:.2f} s" for name, dt in r["stages"]))
    (b1, b5, b15), (a1, a5, a15) = r["load"]
    print(f"  load average (1, 5, 15 min): before {b1:.2f} {b5:.2f} {b15:.2f}, after {a1:.2f} {a5:.2f} {a15:.2f} "
          f"on {os.cpu_count()} cores")


def main(argv: list[str] | None = None) -> int:
    """Build (or reuse) the stores, time baseline, full report and re-run; print times, ratios and load."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", type=int, default=100_000)
    ap.add_argument("--stores", type=Path, default=None,
                    help="keep the campaign folders here and reuse them (default: a temporary folder)")
    ap.add_argument("--out", type=Path, default=None,
                    help="keep the last report here (default: a temporary folder; replaced when it exists)")
    ap.add_argument("--profile", type=Path, default=None, help="write a cProfile of the first full report here")
    ap.add_argument("--serial", action="store_true",
                    help="draw the figures in this process (default: forked processes, beside the verdict)")
    ap.add_argument("--svg", action="store_true", help="write the figures as SVG too (the CLI's --svg)")
    ap.add_argument("--repeat", type=int, default=1, help="measure this many times (best and median printed)")
    args = ap.parse_args(argv)
    formats = ("png", "svg") if args.svg else ("png",)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        dirs = build_stores(args.stores or Path(tmp) / "stores", args.records)
        t_build = time.perf_counter() - t0
        n = sum(len(load_campaign(d).schedule) for d in dirs)
        print(f"records: {n} in {len(dirs)} campaign stores (ready in {t_build:.1f} s)")
        prof = cProfile.Profile() if args.profile else None
        fulls, warms, bases = [], [], []
        for k in range(max(1, args.repeat)):
            t0 = time.perf_counter()
            base = baseline_read(dirs)
            t_base = time.perf_counter() - t0
            bases.append(t_base)
            out = Path(tmp) / f"report-{k}"
            full = _time_report(dirs, out, serial=args.serial, formats=formats, profile=prof if k == 0 else None)
            warm = _time_report(dirs, out, serial=args.serial, formats=formats)
            fulls.append(full)
            warms.append(warm)
            print(f"run {k + 1}: baseline (pd.read_sql + json.loads of {len(base)} payloads): {t_base:.2f} s")
            _print_run(f"  full report ({full['files']} figure files, report.html {full['size'] / 1e6:.1f} MB)",
                       full, t_base, args.serial)
            _print_run("  re-run into the same folder (figure cache: nothing redrawn)", warm, t_base, args.serial)
            if args.out and k == max(1, args.repeat) - 1:
                shutil.rmtree(args.out, ignore_errors=True)
                shutil.copytree(out, args.out)
        if prof:
            prof.dump_stats(str(args.profile))
    if len(fulls) > 1:
        for label, runs in (("full report", fulls), ("re-run", warms)):
            walls = sorted(r["wall"] for r in runs)
            print(f"{label}: best {walls[0]:.2f} s, median {statistics.median(walls):.2f} s over {len(walls)} runs "
                  f"(baseline best {min(bases):.2f} s, median {statistics.median(bases):.2f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
