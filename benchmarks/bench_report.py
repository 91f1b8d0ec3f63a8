"""Benchmark: a report over ~100 000 synthetic trial records.

Run: python benchmarks/bench_report.py [--records 100000] [--out DIR]

Prints the time of the metrics alone (the baseline, measured in the same run) and of the
full report (metrics, warnings, CSVs, summary.json, figures, HTML), and their ratio.
The target is about 10 s or less for the full report on a 2-core machine.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from sawbench.report.build import build_report_from_records, compute_metrics

CONTROLLERS = ["agility", "clock", "single-contact", "single-contact-pp"]
SOURCES = ["hardware", "sim"]


def synthetic_records(n_target: int = 100_000, seed: int = 0) -> pd.DataFrame:
    """Records shaped like load_records' output: push, rotation and velocity+energy trials."""
    rng = np.random.default_rng(seed)
    forces = [79.0, 100.0, 120.0, 150.0, 180.0, 214.0]
    durations = [200.0, 300.0, 400.0, 500.0]
    directions = ["+x", "-x", "+y", "-y"]
    groups = len(CONTROLLERS) * len(SOURCES)
    push_conditions = len(forces) * len(durations) * len(directions)
    # 80 % push, 12 % rotation, 8 % walks.
    reps_push = max(1, int(0.8 * n_target / groups / push_conditions))
    reps_rot = max(2, int(0.12 * n_target / groups / 3))
    reps_walk = max(2, n_target // groups - reps_push * push_conditions - reps_rot * 3)
    frames = []
    for ci, ctrl in enumerate(CONTROLLERS):
        tol = 40.0 + 12.0 * ci
        for src in SOURCES:
            base = dict(campaign_id="bench", controller=ctrl, source=src, protocol_hash="h" + src, robot="digit",
                        robot_mass_kg=48.0)
            f, t, d = np.meshgrid(forces, durations, directions, indexing="ij")
            f, t, d = (np.repeat(a.ravel(), reps_push) for a in (f, t, d))
            imp = f * t / 1000.0
            fell = rng.random(imp.size) > 1.0 / (1.0 + np.exp((imp - tol) / 6.0))
            status = np.where(rng.random(imp.size) < 0.03, "not_run", "done")
            frames.append(pd.DataFrame({**base, "test": "push", "protocol": "push", "direction": d, "force_n": f,
                                        "duration_ms": t, "impulse_ns": imp, "status": status,
                                        "fell": np.where(status == "done", fell, None)}))
            dur = np.repeat([1.0, 5.0, 30.0], reps_rot)
            frames.append(pd.DataFrame({**base, "test": "rotation", "protocol": "rotation", "omega_rad_s": 0.5,
                                        "duration_s": dur, "status": "done",
                                        "angle_error_deg": rng.normal(2.0 * ci, 3.0 + dur / 10, dur.size),
                                        "drift_m": np.abs(rng.normal(0.05 * dur / 5, 0.05, dur.size))}))
            speed = 1.0 + 0.05 * ci - (0.1 if src == "sim" else 0.0)
            dist = rng.normal(10 * speed, 0.3, reps_walk)
            frames.append(pd.DataFrame({**base, "test": "velocity", "protocol": "velocity", "velocity_x_m_s": 1.0,
                                        "velocity_y_m_s": 0.0, "duration_s": 10.0, "status": "done",
                                        "measures_energy": True, "distance_m": dist,
                                        "positive_work_j": dist * rng.normal(150 + 10 * ci, 8, reps_walk),
                                        "work_definition": "positive_per_joint"}))
    df = pd.concat(frames, ignore_index=True)
    df["trial_id"] = [f"T{i:06d}" for i in range(len(df))]
    df["recorded_at"] = pd.Timestamp("2025-01-01T00:00:00Z")
    return df


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", type=int, default=100_000)
    ap.add_argument("--out", type=Path, default=None, help="keep the report here (default: a temporary folder)")
    args = ap.parse_args(argv)
    records = synthetic_records(args.records)
    print(f"records: {len(records)}")
    t0 = time.perf_counter()
    compute_metrics(records)
    t_metrics = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "report"
        t0 = time.perf_counter()
        result = build_report_from_records(records, out)
        t_full = time.perf_counter() - t0
        size = result.html.stat().st_size
    print(f"metrics only (baseline): {t_metrics:.2f} s")
    print(f"full report:             {t_full:.2f} s  (report.html {size / 1e6:.1f} MB, {len(result.figures)} figure files)")
    print(f"ratio full / metrics:    {t_full / t_metrics:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
