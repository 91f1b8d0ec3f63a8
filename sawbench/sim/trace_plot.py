"""A trial drawn from its trace: base height, tilt, foot contacts, motor power and push (PNG)."""
from __future__ import annotations

from pathlib import Path


from .trace import Trace
from .trace_summary import push_magnitude_n, tilt_deg, total_power_w

#: Figure size (inches) and resolution of the PNG.
FIGSIZE_IN = (9.0, 9.0)
DPI = 100


def trace_figure(trace: Trace):
    """A matplotlib Figure of the trial: five panels over time, the windows shaded.

    The base and contact panels use the rows with the full state; power and push every
    row. The energy window (walk to stand command) is shaded in grey, the push in red.
    """
    from matplotlib.figure import Figure

    c, t, meta = trace.columns, trace.time_s, trace.meta
    full = trace.full_rows()
    tf = t[full]
    fig = Figure(figsize=FIGSIZE_IN, dpi=DPI, layout="constrained")
    axes = fig.subplots(5, 1, sharex=True)
    title = f"{meta.get('trial_id', trace.path.stem)} ({meta.get('status', '?')})"
    if meta.get("fall_reason") or meta.get("error_kind") == "fell":
        title += " - fell"
    fig.suptitle(title)

    axes[0].plot(tf, c["base.z_m"][full], color="tab:blue")
    axes[0].set_ylabel("base height (m)")
    axes[1].plot(tf, tilt_deg(c["base.qx"][full], c["base.qy"][full]), color="tab:purple")
    axes[1].set_ylabel("tilt (deg)")
    for k, foot in enumerate(trace.feet):
        on = c[f"{foot}.contact"][full] > 0.5
        axes[2].fill_between(tf, k + 0.1, k + 0.9, where=on, step="post", color=f"C{k}", label=foot)
    axes[2].set_yticks([k + 0.5 for k in range(len(trace.feet))], trace.feet)
    axes[2].set_ylim(0, max(1, len(trace.feet)))
    axes[2].set_ylabel("foot contact")
    axes[3].plot(t, total_power_w(trace), color="tab:green", linewidth=0.8)
    axes[3].axhline(0.0, color="0.6", linewidth=0.5)
    axes[3].set_ylabel("motor power (W)")
    axes[4].step(t, push_magnitude_n(trace), where="post", color="tab:red")
    axes[4].set_ylabel("push |F| (N)")
    axes[4].set_xlabel("time (s)")
    for ax in axes:
        if meta.get("energy_window_s"):
            ax.axvspan(*meta["energy_window_s"], color="0.85", zorder=0)
        if meta.get("push_window_s"):
            ax.axvspan(*meta["push_window_s"], color="tab:red", alpha=0.12, zorder=0)
        if meta.get("fall_time_s") is not None:
            ax.axvline(float(meta["fall_time_s"]), color="black", linestyle="--", linewidth=0.8)
        ax.grid(True, linewidth=0.3)
    if t.size:
        axes[-1].set_xlim(float(t[0]), float(t[-1]))
    return fig


def write_trace_png(trace: Trace, out: str | Path) -> Path:
    """Draw the trial (see :func:`trace_figure`) to a PNG file; returns its path."""
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = trace_figure(trace)
    fig.savefig(path, format="png")
    return path


