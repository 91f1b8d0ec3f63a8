"""The paper's push campaign's trial sheets printed by Chromium: pages, and that nothing is cut off.

Run:  python benchmarks/bench_sheets.py  [--protocols push.yaml ...]

Plans protocols/push.yaml (480 trials per controller, the paper's grid) for controllers a and
b, then prints each sheet (push-a.html, push-b.html, run_order.html) to PDF in A4 and in US
Letter with Debian's Chromium (``/usr/bin/chromium``, through playwright), and prints per sheet
and paper: the pages the sheet states, the pages printed, the seconds it took, and the checks
the tests make on a small campaign (no page taller than 254 mm or overflowing, no cell cut off,
the widest table at most 190 mm, writing boxes at least 20 x 8 mm, no page two-thirds empty).
Exits non-zero if a check fails. The tests print a small campaign (tests/campaign/test_sheets.py);
this is the full-size run (about a minute).
"""
from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from campaign.test_sheets import MEASURE  # noqa: E402  the same measurements as the tests

from sawbench.campaign import plan_campaign  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--no-first-run", "--disable-sync", "--disable-quic"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--protocols", nargs="+", default=["push.yaml"])
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright
    failed = []
    with tempfile.TemporaryDirectory(prefix="sawbench-bench-sheets-") as tmp:
        c = plan_campaign([ROOT / "protocols" / p for p in args.protocols], ["a", "b"], Path(tmp) / "c")
        print(f"{c.n_trials} trials ({', '.join(args.protocols)}), controllers a and b; "
              f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)
            for sheet in sorted((c.path / "sheets").iterdir()):
                page = browser.new_page()
                page.goto(sheet.as_uri())
                page.emulate_media(media="print")
                stated = page.evaluate("document.querySelectorAll('section.page').length")
                m = page.evaluate(MEASURE)
                for fmt in ("A4", "Letter"):
                    t0 = time.perf_counter()
                    pdf = page.pdf(format=fmt)
                    took = time.perf_counter() - t0
                    printed = len(re.findall(rb"/Type\s*/Page(?![a-zA-Z])", pdf))
                    ok = (printed == stated and not m["overflowing_pages"] and not m["clipped"]
                          and m["widest_table"] <= 190.5 and m["tallest_page"] <= 254.5 and m["smallest_box"] >= 19.9
                          and m["lowest_row"] >= 8.0 and (stated == 1 or min(m["fill"]) >= 1 / 3))
                    print(f"  {sheet.name:16s} {fmt:6s} stated {stated:3d}  printed {printed:3d}  {took:5.1f} s  "
                          f"fullest/emptiest page {max(m['fill']):.0%}/{min(m['fill']):.0%}  "
                          f"{'ok' if ok else 'FAILED ' + repr(m)[:300]}")
                    if not ok:
                        failed.append(f"{sheet.name} {fmt}")
                page.close()
            browser.close()
    if failed:
        sys.exit(f"failed: {', '.join(failed)}")


if __name__ == "__main__":
    main()
