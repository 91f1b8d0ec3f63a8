"""The demo campaign: all four tests planned, simulated on the embedded default robot, reported.

This is what ``sawbench demo`` (the README's main command) runs. The protocols are
the reduced grid in ``protocols/demo/``; the robot and controller are the embedded
default biped and its model-based controller, so nothing needs downloading.
"""
from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from .campaign import plan_campaign

_HERE = Path(__file__).resolve().parent
DEMO_TESTS = ("push", "rotation", "velocity", "energy")


def demo_protocols() -> list[Path]:
    """Paths of the demo protocols (shipped with the package)."""
    for base in (_HERE.parent / "protocols" / "demo", _HERE / "_protocols" / "demo"):
        if base.is_dir():
            return [base / f"{t}.yaml" for t in DEMO_TESTS]
    raise FileNotFoundError("the demo protocols are missing from this installation")


@dataclass
class DemoResult:
    """Where the demo wrote its campaign and report, and what it ran."""

    campaign_dir: Path
    report_dir: Path
    report_html: Path
    trials_run: int


def run_demo(out_dir: str | Path, *, workers: int = 2, seed: int = 0, force: bool = False,
             progress: bool = True, tests: tuple[str, ...] = DEMO_TESTS) -> DemoResult:
    """Plan the demo campaign in ``out_dir/campaign``, simulate it, report to ``out_dir/report``.

    Running it again resumes the campaign; ``force`` moves the old campaign aside to
    ``out_dir/campaign-<UTC time>`` and starts a new one.
    """
    from .report import build_report
    from .sim.runner import simulate_campaign

    out = Path(out_dir)
    protocols = [p for p in demo_protocols() if p.stem in tests]
    campaign_dir = out / "campaign"
    # An existing demo campaign is resumed (simulate skips recorded trials); ``force`` starts
    # again after moving the old campaign aside (records are never deleted).
    if force and campaign_dir.exists():
        stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S")
        campaign_dir.rename(out / f"campaign-{stamp}")
    if not (campaign_dir / "campaign.yaml").exists():
        plan_campaign(protocols, ["default"], campaign_dir, seed=seed, robot="default-biped")
    summary = simulate_campaign(campaign_dir, workers=workers, progress=progress)
    report = build_report([campaign_dir], out / "report")
    return DemoResult(campaign_dir, report.out_dir, report.html, summary.trials_run)
