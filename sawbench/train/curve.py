"""The reward curve: episode reward and length against training steps, from ``reward_log.csv``."""
from __future__ import annotations

import csv
from pathlib import Path


#: From this many rollouts on, a moving mean over :data:`SMOOTH_WINDOW` rollouts is drawn over the raw line.
SMOOTH_FROM, SMOOTH_WINDOW = 20, 10


def _moving_mean(values: list[float], window: int) -> list[float]:
    """Mean of each value and the ``window - 1`` before it (fewer at the start)."""
    out = []
    for i in range(len(values)):
        part = values[max(0, i - window + 1):i + 1]
        out.append(sum(part) / len(part))
    return out


def read_reward_log(path: Path) -> list[dict]:
    """Rows of a reward log with numbers as floats (an empty cell is None)."""
    with path.open(newline="", encoding="utf-8") as f:
        return [{k: (float(v) if v not in ("", None) else None) for k, v in row.items()} for row in csv.DictReader(f)]


def plot_reward_curve(log: Path, out: Path, title: str) -> Path:
    """Draw the mean episode reward and length per rollout against steps to the PNG ``out`` (with a
    moving mean over :data:`SMOOTH_WINDOW` rollouts from :data:`SMOOTH_FROM` rollouts on)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    rows = read_reward_log(log) if log.exists() else []
    rows = [r for r in rows if r.get("episode_reward_mean") is not None]
    steps = [r["step"] for r in rows]
    fig = Figure(figsize=(7, 5), dpi=110)
    top, bottom = fig.subplots(2, 1, sharex=True)
    for ax, key, color, label in ((top, "episode_reward_mean", "tab:blue", "episode reward (mean)"),
                                  (bottom, "episode_length_mean", "tab:orange", "episode length (steps)")):
        values = [r[key] for r in rows]
        many = len(rows) >= SMOOTH_FROM
        ax.plot(steps, values, color=color, marker=None if many else ".", alpha=0.35 if many else 1.0,
                linewidth=0.8 if many else 1.5)
        if many:
            ax.plot(steps, _moving_mean(values, SMOOTH_WINDOW), color=color, linewidth=2,
                    label=f"mean of {SMOOTH_WINDOW} rollouts")
            ax.legend(loc="best", fontsize=8)
        ax.set_ylabel(label)
    top.set_title(title, fontsize=10)
    bottom.set_xlabel("environment steps")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    if not rows:
        top.text(0.5, 0.5, "no episode finished", transform=top.transAxes, ha="center", va="center")
    fig.tight_layout()
    fig.savefig(out)
    return out
