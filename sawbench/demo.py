"""The demo campaign: all four tests planned, simulated on the embedded default robot, reported.

This is what ``sawbench demo`` (the README's main command) runs. The protocols are
the reduced grid in ``protocols/demo/``; the robot is the embedded default biped, and
the campaign compares two configurations of its model-based controller
(:data:`DEMO_CONTROLLERS`) that trade push tolerance against speed tracking, so the
report has controller-against-controller findings on both sides and nothing needs
downloading.
"""
from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from .campaign import plan_campaign
from .trials.trial import TESTS

_HERE = Path(__file__).resolve().parent
DEMO_TESTS = TESTS

#: The demo's controllers: campaign controller name (part of the trial ids) -> controller
#: spec of the default biped (``sawbench/robots/default_biped/profile.yaml``). ``base`` walks
#: with 0.40 s steps and catches a push with a recovery step; ``quick`` walks with 0.36 s
#: steps and absorbs a push with its ankles and hips alone; see docs/default-biped.md.
DEMO_CONTROLLERS: dict[str, str] = {"base": "default", "quick": "default-quick-ankle"}
DEMO_ROBOT = "default-biped"


def demo_protocols() -> list[Path]:
    """Paths of the demo protocols (shipped with the package)."""
    for base in (_HERE.parent / "protocols" / "demo", _HERE / "_protocols" / "demo"):
        if base.is_dir():
            return [base / f"{t}.yaml" for t in DEMO_TESTS]
    raise FileNotFoundError("the demo protocols are missing from this installation")


@dataclass
class DemoResult:
    """Where the demo wrote its campaign and report, and what it ran.

    ``trials_run`` counts the trials simulated by this call (a resumed demo runs only
    the missing ones); ``trials_not_run`` counts the campaign's trials that the stop rule
    skipped (status ``not_run``), taken from the report's campaign counts.
    """

    campaign_dir: Path
    report_dir: Path
    report_html: Path
    trials_run: int
    trials_not_run: int = 0
    controllers: dict[str, str] | None = None


def run_demo(out_dir: str | Path, *, workers: int = 2, seed: int = 0, force: bool = False,
             progress=None, tests: tuple[str, ...] = DEMO_TESTS,
             controllers: dict[str, str] | None = None) -> DemoResult:
    """Plan the demo campaign in ``out_dir/campaign``, simulate it, report to ``out_dir/report``.

    ``controllers`` maps campaign controller names to controller specs (default
    :data:`DEMO_CONTROLLERS`); ``progress`` is the simulation's ``progress(finished, total)``
    callback (:data:`sawbench.sim.runner.ProgressCallback`). Running it again resumes the campaign; ``force`` moves the
    old campaign aside to ``out_dir/campaign-<UTC time>`` and starts a new one.
    """
    from .report import build_report
    from .sim.runner import simulate_campaign

    controllers = dict(DEMO_CONTROLLERS if controllers is None else controllers)
    out = Path(out_dir)
    protocols = [p for p in demo_protocols() if p.stem in tests]
    campaign_dir = out / "campaign"
    # An existing demo campaign is resumed (simulate skips recorded trials); ``force`` starts
    # again after moving the old campaign aside (records are never deleted).
    if force and campaign_dir.exists():
        stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S")
        campaign_dir.rename(out / f"campaign-{stamp}")
    if not (campaign_dir / "campaign.yaml").exists():
        plan_campaign(protocols, list(controllers), campaign_dir, seed=seed, robot=DEMO_ROBOT)
    summary = simulate_campaign(campaign_dir, controller=controllers, workers=workers, progress=progress)
    report = build_report([campaign_dir], out / "report")
    not_run = sum(int(c.get("counts", {}).get("not_run", 0)) for c in report.summary_doc.get("campaigns", []))
    return DemoResult(campaign_dir, report.out_dir, report.html, summary.trials_run, not_run, controllers)
