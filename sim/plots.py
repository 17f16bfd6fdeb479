"""Plots in the style of the paper's Fig. 5 (displacement vs time) and Fig. 8 (decisions).

Both take trial results (:class:`sim.trial.TrialResult`) or, for Fig. 8, any
:class:`controller.log.DecisionLog` (e.g. from a hardware replay), and return a
matplotlib ``Figure`` (the Agg backend: no screen needed); ``save`` writes it.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["plot_displacement", "plot_decisions", "save"]


def plot_displacement(results, labels=None):
    """Fig. 5 style: forward (x) and vertical (z) displacement of the robot's centre vs time,
    one line per trial (cm, s)."""
    fig, (ax_x, ax_z) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 5.2))
    for i, result in enumerate(results):
        s = result.series
        label = labels[i] if labels else f"{result.config.controller}, {result.outcome}"
        ax_x.plot(s.time, 100 * s.forward_displacement(), label=label)
        ax_z.plot(s.time, 100 * s.vertical_displacement(), label=label)
    ax_x.set_ylabel("x (cm)")
    ax_z.set_ylabel("z (cm)")
    ax_z.set_xlabel("time (s)")
    ax_x.legend(fontsize="small")
    for ax in (ax_x, ax_z):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_decisions(log, series=None, floating_below: float = 0.2, events=()):
    """Fig. 8 style from a decision log: A the centre's trajectory (with ``series``),
    B Z_max / Z_min (empty shown as 0, as in the paper) and the commanded head angle,
    C the duty factor of every segment over time, black below ``floating_below``, with the
    floating segment the pitch-down controller chose in red. ``events``: (label, time s)
    pairs drawn as dashed lines across B and C (e.g. when the head passed the far edge)."""
    a = log.arrays()
    rows = 4 if series is not None else 3
    fig, axes = plt.subplots(rows, 1, figsize=(6.4, 2.3 * rows),
                             gridspec_kw={"height_ratios": [1.2] * (rows - 3) + [1, 1, 1.3]})
    axes = list(np.atleast_1d(axes))
    t = a["time"]
    if series is not None:
        ax = axes.pop(0)
        ax.plot(100 * series.centre[:, 0], 100 * series.centre[:, 1])
        ax.set_xlabel("x (cm)")
        ax.set_ylabel("y (cm)")
        ax.set_title("A  trajectory of the centre", loc="left", fontsize="medium")
        ax.set_aspect("equal", adjustable="datalim")
    ax = axes[0]
    ax.plot(t, 100 * np.nan_to_num(a["z_max"]), label="Z_max")
    ax.plot(t, 100 * np.nan_to_num(a["z_min"]), label="Z_min")
    ax.set_ylabel("Z (cm)")
    ax.legend(fontsize="small")
    ax.set_title("B  obstacle height from the antenna", loc="left", fontsize="medium")
    ax = axes[1]
    ax.plot(t, np.degrees(a["head_angle"]), color="k")
    ax.set_ylabel("head joint (deg)")
    ax = axes[2]
    duty = np.asarray(a["duty"], float)
    if duty.ndim == 2 and duty.size:
        floating = np.where(np.isnan(duty), 0.0, (duty < floating_below).astype(float))
        n = duty.shape[1]
        ax.imshow(floating.T, aspect="auto", cmap="Greys", interpolation="nearest", origin="lower",
                  extent=(t[0], t[-1], 0.5, n + 0.5), vmin=0, vmax=1)
        chosen = np.where(a["floating"] > 0, a["floating"], np.nan).astype(float)
        ax.plot(t, chosen, color="red", lw=2)
        ax.set_yticks(range(1, n + 1))
    ax.set_ylabel("segment")
    ax.set_xlabel("time (s)")
    ax.set_title(f"C  duty factor < {floating_below:g} in black; chosen segment in red", loc="left",
                 fontsize="medium")
    for ax in axes:
        ax.grid(alpha=0.3)
        for label, time in events:
            ax.axvline(time, color="tab:green", ls="--", lw=1)
    for label, time in events:
        axes[0].annotate(label, (time, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -3),
                         textcoords="offset points", va="top", fontsize="small", color="tab:green")
    fig.tight_layout()
    return fig


def save(fig, path, dpi: int = 120) -> Path:
    """Write ``fig`` (PNG, PDF or SVG by suffix; the folder made if missing) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
