"""Ingest speed of motor logs: a 10-minute, 1 kHz, 20-motor log in CSV and in Parquet.

Run:  python benchmarks/bench_log_ingest.py  [--minutes 10] [--rate-hz 1000] [--motors 20]

Writes the log to a temporary folder (removed afterwards), then times, per format:
- sawbench ingest: ``read_motor_log`` (read, convert to SI, check time);
- energy: ``compute_energy`` end to end (ingest + checks + work integration + file hash);
- plain pandas ``read_csv`` / ``read_parquet`` of the same file, as the baseline;
and prints them side by side with the overhead ratio (sawbench ingest / pandas) and the
samples per second of the end-to-end energy computation. Target: a few seconds at most.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from sawbench.logs import compute_energy, read_motor_log


def make_table(minutes: float, rate_hz: float, motors: int, seed: int = 0) -> pa.Table:
    """A log in the default layout with gait-like torques and velocities, walk in the middle."""
    rng = np.random.default_rng(seed)
    n = round(minutes * 60 * rate_hz)
    t = np.arange(n) / rate_hz
    # A little timestamp jitter, as real loggers have; keeps time strictly increasing.
    t = np.round(t + rng.uniform(0, 0.2 / rate_hz, n), 6)
    cols: dict[str, np.ndarray] = {"time_s": t}
    gait = 2 * np.pi * 1.4 * t
    for j in range(motors):
        phase = rng.uniform(0, 2 * np.pi)
        # Four decimals, like a logger printing mN·m / mrad/s resolution.
        cols[f"m{j:02d}.torque_nm"] = np.round(40 * np.sin(gait + phase) + rng.normal(0, 1, n), 4)
        cols[f"m{j:02d}.velocity_rad_s"] = np.round(3 * np.sin(gait + phase + 0.8) + rng.normal(0, 0.1, n), 4)
    walking = (t >= 0.1 * t[-1]) & (t <= 0.9 * t[-1])
    cols["command"] = np.where(walking, "walk", "stand")
    return pa.table(cols)


def _best_of(repeats: int, fn) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--rate-hz", type=float, default=1000.0)
    parser.add_argument("--motors", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=2, help="best of this many runs per measurement")
    args = parser.parse_args()

    table = make_table(args.minutes, args.rate_hz, args.motors)
    n = table.num_rows
    print(f"log: {args.minutes:g} min at {args.rate_hz:g} Hz, {args.motors} motors = {n} samples, "
          f"{table.num_columns} columns")
    with tempfile.TemporaryDirectory() as tmp:
        csv_path, pq_path = Path(tmp) / "walk.csv", Path(tmp) / "walk.parquet"
        t0 = time.perf_counter()
        pacsv.write_csv(table, csv_path)
        pq.write_table(table, pq_path)
        print(f"written in {time.perf_counter() - t0:.1f} s (not part of the timings)\n")

        rows = []
        for label, path, baseline in (("CSV", csv_path, pd.read_csv), ("Parquet", pq_path, pd.read_parquet)):
            ingest = _best_of(args.repeats, lambda p=path: read_motor_log(p))
            energy = _best_of(args.repeats, lambda p=path: compute_energy(p))
            plain = _best_of(args.repeats, lambda p=path, read=baseline: read(p))
            rows.append((label, path.stat().st_size / 1e6, ingest, energy, plain))
        result = compute_energy(pq_path)

    header = f"{'format':<8} {'size MB':>8} {'ingest s':>9} {'energy s':>9} {'pandas s':>9} " \
             f"{'overhead':>9} {'samples/s':>11}"
    print(header)
    print("-" * len(header))
    for label, size, ingest, energy, plain in rows:
        print(f"{label:<8} {size:8.1f} {ingest:9.3f} {energy:9.3f} {plain:9.3f} {ingest / plain:8.2f}x "
              f"{n / energy:11.3g}")
    print("\noverhead = sawbench ingest / plain pandas read of the same file; samples/s = samples / energy s")
    print(f"positive work over the walk: {result.work_j:.1f} J in {result.duration_s:.1f} s "
          f"({result.n_samples} samples)")


if __name__ == "__main__":
    main()
