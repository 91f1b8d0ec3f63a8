"""How long `sawbench serve` takes to be ready, on a 1000-trial campaign of two controllers.

Run:  python benchmarks/bench_serve_start.py  [--runs 5]

Plans the paper's push, rotation, velocity and energy protocols for controllers sc and sc_pp
(1000 trials) in a temporary folder, then starts `sawbench serve` as a new process each run and
times, from the start of the process:
- the port answering the first request (``/next``, a redirect to the next trial),
- the printed address (``/``, the overview with its progress tables) answering 200;
beside the start of `sawbench --version` (the Python interpreter and the command line loaded,
nothing served) as the baseline. Prints the median and the range of each, their ratio to the
baseline and to the target of 3 s, and the load average. Target: ready in at most 3 s.
"""
from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROTOCOLS = [ROOT / "protocols" / f"{n}.yaml" for n in ("push", "rotation", "velocity", "energy")]
TARGET_S = 3.0


def _sawbench() -> list[str]:
    return [sys.executable, "-m", "sawbench.cli.main"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _answered(url: str) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=30) as r:  # follows /next's redirect
            return r.status == 200
    except (urllib.error.URLError, ConnectionError, OSError):
        return False


def one_start(campaign: Path) -> tuple[float, float]:
    """(seconds to the first answer of /next, seconds to / answering 200) of one `sawbench serve` process."""
    port = _free_port()
    t0 = time.perf_counter()
    proc = subprocess.Popen(_sawbench() + ["serve", str(campaign), "--port", str(port), "--no-qr"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        while not _answered(f"http://127.0.0.1:{port}/next"):
            if proc.poll() is not None:
                raise RuntimeError(f"serve exited: {proc.stderr.read().decode()}")
            time.sleep(0.01)
        first = time.perf_counter() - t0
        while not _answered(f"http://127.0.0.1:{port}/"):
            time.sleep(0.01)
        return first, time.perf_counter() - t0
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def version_start() -> float:
    t0 = time.perf_counter()
    subprocess.run(_sawbench() + ["--version"], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="sawbench-bench-serve-") as tmp:
        campaign = Path(tmp) / "c"
        subprocess.run(_sawbench() + ["plan", *map(str, PROTOCOLS), "-c", "sc", "-c", "sc_pp", "--out", str(campaign)],
                       check=True, stdout=subprocess.DEVNULL)
        version_start()  # warm the file cache once; every figure below is a fresh process
        base, nxt, overview = [], [], []
        for _ in range(args.runs):  # side by side, interleaved
            base.append(version_start())
            a, b = one_start(campaign)
            nxt.append(a)
            overview.append(b)
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    med = statistics.median(base)
    print(f"sawbench serve on a 1000-trial campaign, {args.runs} runs (median, min..max), load average {load}")
    for name, xs in (("sawbench --version (baseline)", base), ("serve: /next answered", nxt),
                     ("serve: / answered (ready)", overview)):
        m = statistics.median(xs)
        print(f"  {name:32s} {m:5.2f} s  ({min(xs):.2f}..{max(xs):.2f})  x{m / med:4.1f} of the baseline, "
              f"{m / TARGET_S:4.0%} of the {TARGET_S:g} s target")
    if statistics.median(overview) > TARGET_S:
        sys.exit(f"over the target: ready after {statistics.median(overview):.2f} s")


if __name__ == "__main__":
    main()
