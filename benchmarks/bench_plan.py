"""Memory and time of ``sawbench plan`` per trial: what bounds ``MAX_PLANNABLE``.

Run:  python benchmarks/bench_plan.py  [--trials 10000 40000]

Plans a push campaign of each size (two controllers, a grid of 4 directions x 10 durations
and as many forces as the size needs, 50 trials per condition) with ``sawbench plan`` in a
process of its own, and prints its peak resident memory (``wait4``) and wall time side by
side, and the memory and time each trial adds (the slope between the smallest and the largest
size). ``sawbench.campaign.schedule.MAX_PLANNABLE`` (1,000,000 trials) times that slope is what
planning the largest campaign needs.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def protocol(trials: int) -> tuple[str, int]:
    """The text of a push protocol of about ``trials`` trials for two controllers, and its exact count."""
    per_force = 4 * 10 * 50 * 2
    forces = max(1, trials // per_force)
    return ("test: push\nname: push\ndirections: ['+x', '-x', '+y', '-y']\n"
            "forces: [" + ", ".join(f"{{force_n: {79 + i}}}" for i in range(forces)) + "]\n"
            "durations_ms: [" + ", ".join(str(200 + 10 * i) for i in range(10)) + "]\n"
            "trials_per_condition: 50\n"), forces * per_force


def plan_once(folder: Path, trials: int) -> tuple[int, float, float]:
    """(trials planned, peak RSS in MiB, seconds) of one ``sawbench plan`` process into ``folder``."""
    text, n = protocol(trials)
    folder.mkdir()
    (folder / "p.yaml").write_text(text)
    script = Path(sys.executable).parent / "sawbench"
    start = time.perf_counter()
    proc = subprocess.Popen([str(script), "plan", str(folder / "p.yaml"), "-c", "a", "-c", "b",
                             "--out", str(folder / "c")], stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"plan of {n} trials failed")
    return n, usage.ru_maxrss / 1024, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, nargs="+", default=[10_000, 40_000])
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, trials in enumerate(args.trials):
            rows.append(plan_once(Path(tmp) / str(k), trials))
            n, mib, s = rows[-1]
            print(f"{n:>9,} trials  peak {mib:8.0f} MiB  {s:6.1f} s")
    (n0, m0, s0), (n1, m1, s1) = rows[0], rows[-1]
    if n1 > n0:
        kib = (m1 - m0) * 1024 / (n1 - n0)
        print(f"per trial: {kib:.1f} KiB and {1e6 * (s1 - s0) / (n1 - n0):.0f} µs; 1,000,000 trials: about "
              f"{(m0 + (1_000_000 - n0) * kib / 1024) / 1024:.1f} GiB")
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}")


if __name__ == "__main__":
    main()
