"""The reward curve: episode reward and length against training steps, from ``reward_log.csv``;
with the log's command phases, also the velocity-tracking terms per walking and per standing step."""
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


def velocity_tracking(row: dict, phase: str) -> float | None:
    """The x and y velocity terms (weighted) per control step of ``phase`` in a reward log row
    (None when the row has no such steps or the log no such columns)."""
    x, y = row.get(f"{phase}_term_x_velocity"), row.get(f"{phase}_term_y_velocity")
    return None if x is None or y is None else x + y


def _series(ax, steps: list, values: list, color: str, label: str) -> None:
    many = len(values) >= SMOOTH_FROM
    ax.plot(steps, values, color=color, marker=None if many else ".", alpha=0.35 if many else 1.0,
            linewidth=0.8 if many else 1.5, label=None if many else (label.rstrip(": ") or None))
    if many:
        ax.plot(steps, _moving_mean(values, SMOOTH_WINDOW), color=color, linewidth=2,
                label=f"{label}mean of {SMOOTH_WINDOW} rollouts")
    if many or label:
        ax.legend(loc="best", fontsize=8)


def plot_reward_curve(log: Path, out: Path, title: str) -> Path:
    """Draw the mean episode reward and length per rollout against steps to the PNG ``out`` (with a
    moving mean over :data:`SMOOTH_WINDOW` rollouts from :data:`SMOOTH_FROM` rollouts on), and,
    when the log splits the terms by command phase, a third panel: the x + y velocity terms per
    step of walking and of standing commands (:func:`velocity_tracking`)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    every = read_reward_log(log) if log.exists() else []
    rows = [r for r in every if r.get("episode_reward_mean") is not None]
    steps = [r["step"] for r in rows]
    phased = any(velocity_tracking(r, "walking") is not None for r in every)
    fig = Figure(figsize=(7, 7 if phased else 5), dpi=110)
    axes = fig.subplots(3 if phased else 2, 1, sharex=True)
    top, bottom = axes[0], axes[-1]
    for ax, key, color, label in ((axes[0], "episode_reward_mean", "tab:blue", "episode reward (mean)"),
                                  (axes[1], "episode_length_mean", "tab:orange", "episode length (steps)")):
        _series(ax, steps, [r[key] for r in rows], color, "")
        ax.set_ylabel(label)
    if phased:
        for phase, color in (("walking", "tab:green"), ("standing", "tab:gray")):
            pts = [(r["step"], velocity_tracking(r, phase)) for r in every if velocity_tracking(r, phase) is not None]
            _series(axes[2], [p[0] for p in pts], [p[1] for p in pts], color, f"{phase} commands: ")
        axes[2].set_ylabel("x + y velocity terms\nper step")
    top.set_title(title, fontsize=10)
    bottom.set_xlabel("environment steps")
    for ax in axes:
        ax.grid(alpha=0.3)
    if not rows:
        top.text(0.5, 0.5, "no episode finished", transform=top.transAxes, ha="center", va="center")
    fig.tight_layout()
    fig.savefig(out)
    return out
