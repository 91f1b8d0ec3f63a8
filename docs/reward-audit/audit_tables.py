"""Print the reward audit of a simulated campaign as Markdown tables (docs/reward.md, "Reward audit").

Usage: .venv/bin/python docs/reward-audit/audit_tables.py out/reward-audit
"""
from __future__ import annotations

import sys

import numpy as np

from sawbench.report.render.reward_audit import TABLE_PHASES, audit_campaign, controller_tables


def _cell(term: str, v: float) -> str:
    if not np.isfinite(v):
        return "—"
    return f"{v:.0f}" if term == "steps" else f"{v:.3f}"


def main(campaign_dir: str) -> None:
    """Per-controller term × phase tables, then the after-push phase of each push trial."""
    audit = audit_campaign(campaign_dir)
    for ctrl, table in controller_tables(audit).items():
        print(f"\n**{ctrl}**\n")
        print("| term | " + " | ".join(p.replace("_", " ") for p in TABLE_PHASES) + " |")
        print("|---" * (len(TABLE_PHASES) + 1) + "|")
        for term, row in table.iterrows():
            print(f"| {term} | " + " | ".join(_cell(term, v) for v in row) + " |")
    push = audit[(audit["test"] == "push") & (audit["phase"] == "after_push")]
    if len(push):
        terms = ["x_velocity", "y_velocity", "roll_pitch_orientation", "total"]
        wide = push[push["term"].isin(terms)].pivot_table(index=["controller", "trial_id"], columns="term", values="mean")
        steps = push[push["term"] == "total"].set_index(["controller", "trial_id"])["steps"]
        print("\n| controller | trial | " + " | ".join(terms) + " | steps |")
        print("|---" * (len(terms) + 3) + "|")
        for (ctrl, tid), row in wide.iterrows():
            print(f"| {ctrl} | `{tid}` | " + " | ".join(f"{row[t]:.3f}" for t in terms) + f" | {steps[(ctrl, tid)]} |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "out/reward-audit")
