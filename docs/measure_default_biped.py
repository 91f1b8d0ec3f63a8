"""Measure the default biped against its targets with sawbench itself; regenerate the report.

Runs, on the embedded default biped and its controller ``default``:

1. the shipped protocols, planned into two campaigns, ``push`` (``protocols/push.yaml``,
   the paper's full grid with its stop rule) and ``walk`` (``rotation.yaml``,
   ``velocity.yaml``, ``energy.yaml``), exactly as ``sawbench simulate PROTOCOL... --out
   DIR`` plans them (controller ``default``, seed 0), simulated with ``simulate``'s
   library call and reported together with ``report``'s into
   ``docs/default-biped-report/`` (PNG figures only);
2. two targets the protocols do not cover, with the same simulated robot, variation,
   episode loop and fall criteria as the procedures: standing for 60 s, and a sequence
   of stand -> walk -> stand transitions (``standing-and-transitions.json``).

Example (from the repository root; about 15 minutes on two cores)::

    .venv/bin/python docs/measure_default_biped.py --campaigns out/default-biped --workers 2

Existing campaign folders (``out/default-biped/push``, ``.../walk``) are resumed
(recorded trials are not run again), so a campaign made by ``sawbench simulate
protocols/push.yaml --out out/default-biped/push`` counts too; ``--force`` plans them
afresh.
"""
from __future__ import annotations

import argparse
import sys
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs"))  # example_reports.py, beside this script
#: Campaign folder name -> its protocols.
CAMPAIGNS = {"push": ["push"], "walk": ["rotation", "velocity", "energy"]}
REPORT_DIR = ROOT / "docs" / "default-biped-report"

#: Stand -> walk -> stand: (command vx m/s, vy m/s, yaw rate rad/s, seconds), each walk followed by a stand.
TRANSITIONS = [
    ((0.5, 0.0, 0.0), 4.0),
    ((0.0, 0.2, 0.0), 4.0),
    ((-0.3, 0.0, 0.0), 4.0),
    ((1.0, 0.0, 0.0), 5.0),
    ((0.8, 0.0, 0.3), 4.0),
    ((0.0, 0.0, -0.5), 3.0),
]
STAND_BETWEEN_S = 3.0
LONG_STAND_S = 60.0
#: Seeds of the standing and transition runs; each draws its variation like a trial.
SEEDS = (1, 2, 3)


def _robot_and_controller(seed: int):
    """The default biped with the velocity protocol's variation drawn from ``seed``."""
    from sawbench.protocols import load_protocol
    from sawbench.sim.registry import resolve_controller
    from sawbench.sim.robot import SimRobot
    from sawbench.sim.variation import Variation

    protocol = load_protocol(ROOT / "protocols" / "velocity.yaml")
    variation = Variation.draw(protocol.sim, seed)
    robot = SimRobot.from_profile("default-biped", variation)
    return robot, resolve_controller("default", robot), variation


def measure_long_stand(seed: int) -> dict:
    """Stand for 60 s; the largest horizontal base movement after the first second."""
    from sawbench.sim.procedures import Episode, TrialError

    robot, controller, variation = _robot_and_controller(seed)
    ep = Episode(robot, controller, seed)
    ep.stand_checked(1.0, "while settling")
    start = robot.base_position()[:2].copy()
    moved = [0.0]

    def track(e) -> None:
        moved[0] = max(moved[0], float(np.linalg.norm(e.robot.base_position()[:2] - start)))

    result = {"seed": seed, "variation": variation.as_dict(), "stood_s": LONG_STAND_S}
    try:
        ep.stand_checked(LONG_STAND_S - 1.0, "while standing", track)
        result.update(fell=False, max_base_movement_m=moved[0])
    except TrialError as exc:
        result.update(fell=True, error=str(exc))
    return result


def measure_transitions(seed: int) -> dict:
    """The :data:`TRANSITIONS` sequence; no fall anywhere, and the robot at rest at the end."""
    from sawbench.sim.controller import STAND, Command
    from sawbench.sim.procedures import Episode, TrialError

    robot, controller, variation = _robot_and_controller(seed)
    ep = Episode(robot, controller, seed)
    result: dict = {"seed": seed, "variation": variation.as_dict(), "segments": []}
    try:
        ep.stand_checked(2.0, "while standing at the start")
        for (vx, vy, wz), seconds in TRANSITIONS:
            ep.command = Command(vx_m_s=vx, vy_m_s=vy, yaw_rate_rad_s=wz)
            ep.stand_checked(seconds, f"while walking ({vx}, {vy}, {wz})")
            ep.command = STAND
            ep.stand_checked(STAND_BETWEEN_S, f"after the stand command following ({vx}, {vy}, {wz})")
            result["segments"].append({"command": [vx, vy, wz], "seconds": seconds,
                                       "base_speed_after_stand_m_s": float(np.linalg.norm(robot.data.qvel[:2]))})
        result["fell"] = False
    except TrialError as exc:
        result.update(fell=True, error=str(exc))
    result["at_rest_at_end"] = bool(not result["fell"] and np.linalg.norm(robot.data.qvel[:2]) < 0.05)
    return result


def run(campaigns_dir: Path, workers: int, force: bool, report_dir: Path = REPORT_DIR) -> dict:
    """Plan (or resume), simulate and report the campaigns, then the standing runs; returns
    what ``standing-and-transitions.json`` holds."""
    from example_reports import write_example_report

    from sawbench.campaign import plan_campaign
    from sawbench.sim.runner import simulate_campaign

    dirs = []
    for name, tests in CAMPAIGNS.items():
        folder = campaigns_dir / name
        if force or not (folder / "campaign.yaml").exists():
            paths = [ROOT / "protocols" / f"{t}.yaml" for t in tests]
            plan_campaign(paths, ["default"], folder, seed=0, robot="default-biped", force=force)
        summary = simulate_campaign(folder, workers=workers, progress=True)
        print(f"{name}: {summary.trials_run} trials simulated in {summary.wall_time_s:.0f} s "
              f"({summary.simulated_time_s:.0f} s simulated)")
        dirs.append(folder)
    robot, _, _ = _robot_and_controller(0)
    mass = float(np.sum(robot.model.body_mass))
    report_dir.mkdir(parents=True, exist_ok=True)
    write_example_report(dirs, report_dir, keep=("standing-and-transitions.json",), pool_campaigns=True,
                         robot_mass_kg=mass, formats=("png",))
    extra = {"long_stand": [measure_long_stand(s) for s in SEEDS],
             "transitions": [measure_transitions(s) for s in SEEDS],
             "transition_sequence": [{"command": list(c), "seconds": s} for c, s in TRANSITIONS],
             "stand_between_s": STAND_BETWEEN_S}
    (report_dir / "standing-and-transitions.json").write_text(json.dumps(extra, indent=1) + "\n")
    return extra


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--campaigns", type=Path, default=ROOT / "out" / "default-biped",
                        help="folder of the campaign folders to plan or resume (default: out/default-biped)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--report", type=Path, default=REPORT_DIR, help="report folder (default: docs/default-biped-report)")
    parser.add_argument("--force", action="store_true", help="plan the campaign afresh")
    args = parser.parse_args()
    extra = run(args.campaigns, args.workers, args.force, args.report)
    stand = extra["long_stand"]
    trans = extra["transitions"]
    print(f"stand {LONG_STAND_S:g} s: {sum(not s['fell'] for s in stand)}/{len(stand)} without a fall")
    print(f"transitions: {sum(not t['fell'] for t in trans)}/{len(trans)} without a fall, "
          f"{sum(t['at_rest_at_end'] for t in trans)} at rest at the end")
    print(f"report: {args.report / 'report.html'}")


if __name__ == "__main__":
    main()
