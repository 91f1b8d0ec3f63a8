"""Run the hostile-input corpus and print each case and the counts.

Run: python tests/hostile/run_corpus.py [CASE_ID ...]

Exit code 0 when every case gives its expected outcome, 1 otherwise.
"""
from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hostile.corpus import MAX_RSS_MIB, TIMEOUT_S, counts, load_cases, run_all  # noqa: E402


def main(argv: list[str]) -> int:
    cases = load_cases()
    if argv:
        cases = [c for c in cases if c["id"] in argv]
    load = os.getloadavg()[0]
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        outcomes = run_all(Path(tmp), cases)
    seconds = time.perf_counter() - start
    width = max(len(o.case) for o in outcomes)
    for o in outcomes:
        print(f"{o.case:<{width}}  exit {o.exit_code!s:>4}  {o.seconds:5.1f} s  {o.max_rss_mib:6.0f} MiB  {o.verdict}")
        if not o.ok:
            print("    " + "\n    ".join(o.output.strip().splitlines()[-6:]))
    c = counts(outcomes)
    print(", ".join(f"{k}: {v}" for k, v in c.items())
          + f" (timeout {TIMEOUT_S:g} s, memory limit {MAX_RSS_MIB} MiB per case)")
    own = [o for o in outcomes if o.own_process]
    print(f"{len(outcomes) - len(own)} in this process, {len(own)} in their own; largest peak of those "
          f"{max((o.max_rss_mib for o in own), default=0):.0f} MiB; {seconds:.0f} s in all "
          f"(load average {load:.2f} before, {os.getloadavg()[0]:.2f} after)")
    return 0 if all(o.ok for o in outcomes) else 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
