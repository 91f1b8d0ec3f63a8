"""Measure the paper's two Digit policies and the Booster T1 with sawbench; regenerate docs/digit-report/.

Runs, with the third-party models and weights read from the folders given:

1. ``digit-push``: the shipped ``protocols/push.yaml`` (the full paper grid, four
   directions, the stop rule) for both Digit policies in one campaign, so the report
   compares them condition by condition with Fisher's exact tests;
2. ``digit-walk``: ``velocity.yaml``, ``energy.yaml`` and ``rotation.yaml`` for both
   Digit policies in one campaign;
3. ``t1-walk``: the same three protocols for the Booster T1 walking policy;
4. a stand check: each policy is given the stand command for 10 s straight after reset,
   once on the nominal robot and on three robots varied as a trial is; base drift,
   height, tilt, steps and foot lift are written to ``stand.json``;

then reports on the three campaigns with ``sawbench report``'s library call into
``docs/digit-report/`` (PNG figures only) and prints the tables of ``docs/digit.md``
(also written to ``docs/digit-report/results.md``).

Example (from the repository root; about 30 minutes on two free cores)::

    .venv/bin/python docs/measure_digit.py --digit-dir ../shared/third_party/roadrunner-digit \\
        --t1-dir ../shared/third_party/booster-t1 --campaigns out/digit --workers 2

Campaign folders that already exist are resumed (recorded trials are not run again);
``--force`` plans them afresh. ``--only`` runs some of the parts (``stand``, a campaign
name, ``report``).
"""
from __future__ import annotations

import argparse
import sys
import json
import math
import os
import shutil
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs"))  # example_reports.py, beside this script
REPORT_DIR = ROOT / "docs" / "digit-report"
DIGIT_POLICIES = {"single_contact": "single-contact", "clock": "clock"}
T1_POLICIES = {"t1_walk": "walk"}
#: Campaign name -> (protocols, robot profile, controller name -> spec).
CAMPAIGNS = {
    "digit-push": (["push"], "digit", DIGIT_POLICIES),
    "digit-walk": (["velocity", "energy", "rotation"], "digit", DIGIT_POLICIES),
    "t1-walk": (["velocity", "energy", "rotation"], "booster_t1", T1_POLICIES),
}
PARTS = ["stand", *CAMPAIGNS, "report"]
STAND_S = 10.0
#: Seeds of the varied stand runs; seed None is the nominal robot (no variation, no noise).
STAND_SEEDS = (None, 1, 2, 3)


# ---------------------------------------------------------------------------------------
# The stand check
# ---------------------------------------------------------------------------------------

def measure_stand(robot_name: str, controller_spec: str, seed: int | None, seconds: float = STAND_S) -> dict:
    """Stand command for ``seconds`` straight after reset; what moved, how low, how tilted.

    ``seed`` None runs the nominal robot; otherwise the variation is drawn from the
    velocity protocol's ``sim`` ranges with that seed, as a trial's is. Drift is the
    horizontal distance of the base from its reset position (at the end and the largest
    on the way); height and tilt are the base body's; a step is a foot lifting more than
    2 cm and touching down again (the push procedure's step counter).
    """
    from sawbench.protocols import load_protocol
    from sawbench.sim.procedures import Episode, StepCounter
    from sawbench.sim.registry import resolve_controller
    from sawbench.sim.robot import SimRobot
    from sawbench.sim.variation import Variation

    if seed is None:
        variation = Variation()
    else:
        variation = Variation.draw(load_protocol(ROOT / "protocols" / "velocity.yaml").sim, seed)
    robot = SimRobot.from_profile(robot_name, variation)
    controller = resolve_controller(controller_spec, robot)
    ep = Episode(robot, controller, 0 if seed is None else seed)
    start = robot.base_position()
    feet0 = {k: float(np.min(v[:, 2])) for k, v in robot.foot_points().items()}
    counter = StepCounter(robot.foot_points())
    track = {"height": [], "tilt": [], "drift": [], "lift": [], "fall": None}

    def sample(e) -> None:
        pos = e.robot.base_position()
        feet = e.robot.foot_points()
        counter.update(feet)
        track["height"].append(float(pos[2]))
        track["tilt"].append(e.robot.base_tilt_deg())
        track["drift"].append(float(np.hypot(*(pos - start)[:2])))
        track["lift"].append(max(float(np.min(v[:, 2])) - feet0[k] for k, v in feet.items()))
        if track["fall"] is None and e.robot.fall_reason() is not None:
            track["fall"] = {"time_s": e.time_s, "reason": e.robot.fall_reason()}

    ep.run(ep.steps_for(seconds), sample)
    heights = np.array(track["height"])
    last = heights[len(heights) // 2:]  # the second half: after the drop from the reset height
    return {
        "robot": robot_name, "controller": controller_spec, "seed": seed, "variation": variation.as_dict(),
        "seconds": seconds, "fell": track["fall"] is not None, "fall": track["fall"],
        "drift_end_m": track["drift"][-1], "drift_max_m": max(track["drift"]),
        "height_end_m": float(heights[-1]), "height_min_m": float(heights.min()),
        "height_second_half_mean_m": float(last.mean()),
        "height_second_half_range_m": [float(last.min()), float(last.max())],
        "tilt_max_deg": max(track["tilt"]), "steps": counter.steps, "foot_lift_max_m": max(track["lift"]),
    }


def stand_checks() -> list[dict]:
    """:func:`measure_stand` for every policy and seed of :data:`STAND_SEEDS`."""
    runs = []
    for robot, policies in (("digit", DIGIT_POLICIES), ("booster_t1", T1_POLICIES)):
        for name, spec in policies.items():
            for seed in STAND_SEEDS:
                runs.append({"name": name, **measure_stand(robot, spec, seed)})
    return runs


# ---------------------------------------------------------------------------------------
# The campaigns and the report
# ---------------------------------------------------------------------------------------

def run_campaign(name: str, folder: Path, workers: int, force: bool) -> dict:
    """Plan (or resume) and simulate campaign ``name`` of :data:`CAMPAIGNS`; returns the run's summary."""
    from sawbench.campaign import plan_campaign
    from sawbench.sim.runner import simulate_campaign

    protocols, robot, policies = CAMPAIGNS[name]
    if force or not (folder / "campaign.yaml").exists():
        plan_campaign([ROOT / "protocols" / f"{p}.yaml" for p in protocols], list(policies), folder,
                      seed=0, robot=robot, force=force)
    summary = simulate_campaign(folder, robot=robot, controller=dict(policies), workers=workers, progress=True)
    return summary.model_dump()


def write_report(folders: list[Path], report_dir: Path) -> None:
    """``sawbench report`` over ``folders`` into ``report_dir``, PNG figures only (keeps it small),
    with the records it was made from beside it (``docs/example_reports.py``)."""
    from example_reports import write_example_report

    for sub in ("figures", "tables"):
        shutil.rmtree(report_dir / sub, ignore_errors=True)
    report_dir.mkdir(parents=True, exist_ok=True)
    # The campaigns run different tests, so a controller name is one policy throughout: pool.
    # results.md is written again from the new summary.json (main).
    write_example_report(folders, report_dir, keep=("runs.json", "stand.json", "results.md"), pool_campaigns=True,
                         formats=("png",))


# ---------------------------------------------------------------------------------------
# The tables of docs/digit.md
# ---------------------------------------------------------------------------------------

def _f(x, digits: int = 2, unit: str = "") -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    return f"{x:.{digits}f}{unit}"


def _p(p) -> str:
    return "–" if p is None else f"{p:.2g}"


def _pm(mean, std, digits: int = 2) -> str:
    return _f(mean, digits) + ("" if std is None else f" ± {_f(std, digits)}")


def results_markdown(summary: dict, stand: list[dict], runs: dict) -> str:
    """The results tables (stand, walk, energy, rotation, push) from a report's ``summary.json``."""
    out = ["### Stand command, 10 s from reset", "",
           "| policy | robot | runs | fell | drift end (max), m | base height 2nd half, m | max tilt, ° | steps | max foot lift, m |",
           "|---|---|---|---|---|---|---|---|---|"]
    for name in dict.fromkeys(r["name"] for r in stand):
        rs = [r for r in stand if r["name"] == name]
        nominal = next(r for r in rs if r["seed"] is None)
        lo = min(r["height_second_half_range_m"][0] for r in rs)
        hi = max(r["height_second_half_range_m"][1] for r in rs)
        out.append(f"| {name} | {rs[0]['robot']} | {len(rs)} | {sum(r['fell'] for r in rs)} | "
                   f"{_f(nominal['drift_end_m'], 3)} ({_f(max(r['drift_max_m'] for r in rs), 3)}) | "
                   f"{_f(nominal['height_second_half_mean_m'], 3)} ({_f(lo, 3)}–{_f(hi, 3)}) | "
                   f"{_f(max(r['tilt_max_deg'] for r in rs), 1)} | "
                   f"{nominal['steps']} ({min(r['steps'] for r in rs)}–{max(r['steps'] for r in rs)}) | "
                   f"{_f(max(0.0, *(r['foot_lift_max_m'] for r in rs)), 3)} |")  # below 0: the soles sank a little
    out += ["", "Drift, height and steps: the nominal robot, in brackets the largest drift and the range over all four runs; tilt and foot lift: the largest over all four runs."]
    out += ["", "### 1 m/s × 10 s walk (velocity protocol, distance after standing 3 s)", "",
            "| policy | trials | distance, m | average velocity, m/s | ratio to 1 m/s |", "|---|---|---|---|---|"]
    for r in summary["velocity"]:
        out.append(f"| {r['controller']} | {r['trials']} | {_pm(r['distance_m_mean'], r['distance_m_std'])} | "
                   f"{_pm(r['velocity_m_s_mean'], r.get('velocity_m_s_std'), 3)} | {_f(r['ratio_to_commanded'], 3)} |")
    out += ["", "### Energy over the walking window (positive work per joint, full drive torque)", "",
            "| policy | trials | positive work, J | J/m | cost of transport |", "|---|---|---|---|---|"]
    for r in summary["energy"]:
        out.append(f"| {r['controller']} | {r['trials']} | {_pm(r['positive_work_j_mean'], r.get('positive_work_j_std'), 0)} | "
                   f"{_pm(r['energy_j_per_m_mean'], r['energy_j_per_m_std'], 1)} | "
                   f"{_pm(r.get('cost_of_transport_mean'), r.get('cost_of_transport_std'), 3)} |")
    out += ["", "### Rotation at 0.5 rad/s", "",
            "| policy | duration, s | commanded, ° | trials | abs angular error, ° | bias, ° | drift, m |",
            "|---|---|---|---|---|---|---|"]
    for r in summary["rotation"]:
        out.append(f"| {r['controller']} | {_f(r['duration_s'], 0)} | {_f(r.get('commanded_rotation_deg'), 1)} | "
                   f"{r['trials']} | {_pm(r['angle_error_deg_mean_abs'], r['angle_error_deg_std'], 1)} | "
                   f"{_f(r['angle_error_deg_bias'], 1)} | {_pm(r['drift_m_mean'], r['drift_m_std'], 3)} |")
    out += ["", "### Push grid (protocols/push.yaml), per direction", "",
            "| policy | direction | conditions run | trials run | successes | not run (stop rule) | "
            "largest impulse without a fall, N·s | smallest impulse with a fall, N·s | impulse tolerance (50 %) |",
            "|---|---|---|---|---|---|---|---|---|"]
    tol = {(t["controller"], t["direction"]): t for t in summary["impulse_tolerance"] if t["duration_ms"] is None}
    push = summary["push"]
    for ctrl in dict.fromkeys(r["controller"] for r in push):
        for d in ("+x", "-x", "+y", "-y"):
            rows = [r for r in push if r["controller"] == ctrl and r["direction"] == d]
            ran = [r for r in rows if r["trials"]]
            clean = [r["impulse_ns"] for r in ran if r["successes"] == r["trials"]]
            failed = [r["impulse_ns"] for r in ran if r["successes"] < r["trials"]]
            t = tol.get((ctrl, d), {})
            if t.get("status") == "ok":
                ci = ("no finite 95 % interval" if t["ci_low"] is None or t["ci_high"] is None
                      else f"{_f(t['ci_low'], 1)}–{_f(t['ci_high'], 1)}")
                est = f"{_f(t['impulse_ns_50'], 1)} N·s ({ci})"
            elif t.get("status") == "separated":
                est = f"separated: {_f(t['bracket_low_ns'], 1)}–{_f(t['bracket_high_ns'], 1)} N·s"
            elif t.get("status") == "no_failures":
                est = f"no failures (≥ {_f(t['bracket_low_ns'], 1)} N·s)"
            else:
                est = t.get("status", "–")
            out.append(f"| {ctrl} | {d} | {len(ran)}/{len(rows)} | {sum(r['trials'] for r in rows)} | "
                       f"{sum(r['successes'] for r in rows)} | {sum(r.get('not_run', 0) for r in rows)} | "
                       f"{_f(max(clean), 1) if clean else '–'} | {_f(min(failed), 1) if failed else '–'} | {est} |")
    found = [r for r in summary["verdict"] if r["kind"] == "controllers" and r["claim"] in ("finding", "suggestive")]
    if found:
        out += ["", "### The verdict's findings (controller pairs; Holm's adjustment over the family)", "",
                "| claim | statement |", "|---|---|"]
        for r in found:
            out.append(f"| {r['claim']} | {r['statement']} |")
    out += ["", "### Wall time (this machine, `--workers` as given)", "",
            "| part | trials run | simulated, s | wall, s |", "|---|---|---|---|"]
    for part, r in runs.items():
        out.append(f"| {part} | {r.get('trials_run', '–')} | {_f(r.get('simulated_time_s'), 0)} | {_f(r.get('wall_time_s'), 0)} |")
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------------------

def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--digit-dir", type=Path, required=True, help="folder with model/ and policies/ of Digit")
    parser.add_argument("--t1-dir", type=Path, required=True, help="folder with model/ and policy/ of the T1")
    parser.add_argument("--campaigns", type=Path, default=ROOT / "out" / "digit",
                        help="where the campaign folders go (default: out/digit)")
    parser.add_argument("--report", type=Path, default=REPORT_DIR, help="report folder (default: docs/digit-report)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--only", action="append", choices=PARTS, help="run only this part (repeatable)")
    parser.add_argument("--force", action="store_true", help="plan the campaigns afresh")
    args = parser.parse_args()
    # The profiles and specs find the models through these; worker processes inherit them.
    os.environ["SAWBENCH_DIGIT_DIR"] = str(args.digit_dir.resolve())
    os.environ["SAWBENCH_T1_DIR"] = str(args.t1_dir.resolve())
    parts = args.only or PARTS
    args.report.mkdir(parents=True, exist_ok=True)
    runs_path = args.report / "runs.json"
    runs = json.loads(runs_path.read_text()) if runs_path.exists() else {}

    for name in CAMPAIGNS:
        if name in parts:
            runs[name] = run_campaign(name, args.campaigns / name, args.workers, args.force)
            runs_path.write_text(json.dumps(runs, indent=1) + "\n")
            print(f"{name}: {runs[name]['trials_run']} trials in {runs[name]['wall_time_s']:.0f} s")
    stand_path = args.report / "stand.json"
    if "stand" in parts:
        started = time.perf_counter()
        stand = stand_checks()
        stand_path.write_text(json.dumps(stand, indent=1) + "\n")
        runs["stand"] = {"trials_run": len(stand), "simulated_time_s": STAND_S * len(stand),
                         "wall_time_s": time.perf_counter() - started}
        runs_path.write_text(json.dumps(runs, indent=1) + "\n")
    if "report" in parts:
        write_report([args.campaigns / n for n in CAMPAIGNS], args.report)
        summary = json.loads((args.report / "summary.json").read_text())
        stand = json.loads(stand_path.read_text())
        text = results_markdown(summary, stand, runs)
        (args.report / "results.md").write_text(text)
        print(text)
        print(f"report: {args.report / 'report.html'}")


if __name__ == "__main__":
    main()
