"""Rebuild the shipped example reports from the current code and seeds, and the numbers docs/digit.md quotes.

Runs ``docs/measure_default_biped.py`` (the default biped's push and walk campaigns, its
report in ``docs/default-biped-report/``) and ``docs/measure_digit.py`` (the paper's two
Digit policies and the Booster T1, their report in ``docs/digit-report/``), each writing
the records its report was made from beside it, then replaces the generated results
section of ``docs/digit.md`` (between the ``results:begin`` and ``results:end`` marks) with
``docs/digit-report/results.md``. ``tests/test_example_reports.py`` fails when a shipped
report no longer is what the code produces.

Example (from the repository root; the third-party models from a roadrunner and a Booster
checkout, here the ones beside the repository; about 45 minutes on two free cores)::

    .venv/bin/python docs/regenerate_reports.py --digit-dir ../shared/third_party/roadrunner-digit \\
        --t1-dir ../shared/third_party/booster-t1 --campaigns out/examples --workers 2 --force
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- results:begin (docs/regenerate_reports.py writes this section) -->", "<!-- results:end -->"


def splice_results(doc: Path, results: str) -> None:
    """Replace the text between the marks in ``doc`` with ``results``."""
    text = doc.read_text(encoding="utf-8")
    pattern = re.compile(re.escape(BEGIN) + r".*?" + re.escape(END), re.S)
    if not pattern.search(text):
        raise SystemExit(f"{doc}: no results section marked with {BEGIN!r} ... {END!r}")
    doc.write_text(pattern.sub(lambda _m: f"{BEGIN}\n\n{results.strip()}\n\n{END}", text), encoding="utf-8")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--digit-dir", type=Path, required=True)
    ap.add_argument("--t1-dir", type=Path, required=True)
    ap.add_argument("--campaigns", type=Path, default=ROOT / "out" / "examples")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--force", action="store_true", help="plan the campaigns afresh (else resume them)")
    args = ap.parse_args(argv)
    force = ["--force"] if args.force else []
    py = sys.executable
    subprocess.run([py, str(ROOT / "docs" / "measure_default_biped.py"), "--campaigns",
                    str(args.campaigns / "default-biped"), "--workers", str(args.workers), *force], check=True)
    subprocess.run([py, str(ROOT / "docs" / "measure_digit.py"), "--digit-dir", str(args.digit_dir), "--t1-dir",
                    str(args.t1_dir), "--campaigns", str(args.campaigns / "digit"), "--workers", str(args.workers),
                    *force], check=True)
    splice_results(ROOT / "docs" / "digit.md", (ROOT / "docs" / "digit-report" / "results.md").read_text())
    print("regenerated docs/default-biped-report, docs/digit-report and the results of docs/digit.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
