"""Why the simulated limit rises from mu = 0.5 to 0.7 while the bound stays: the first raise.

The limit check (docs/limit_check_report.md) climbs the 17.5 cm box in 1 of 4 seeds at
mu = 0.5 and in 4 of 4 at 0.7, while H_max stays 24.8 cm (b1, which has no mu in it).
This runs the same trial at both frictions (the paper preset, seed 0, no randomization,
so the start is the same) and plots what differs: where the antenna's tip touches the
face and how high that puts the first estimate Z_max, the head angle the law then
commands, and the head box's leading corner against the top edge.

    python benchmarks/friction_first_raise.py [--height 0.175] [--out docs/figures/friction_first_raise.png]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np

from climbcap.presets import preset
from head_ceiling import FIGURE_GAIT, FIGURE_SETTINGS, CornerRecorder
from sim.mjcf import ANTENNA_TIP_GEOM
from sim.obstacles import Box
from sim.trial import TrialConfig, run_trial

FRICTIONS = (0.5, 0.7)


class _TipRecorder(CornerRecorder):
    """:class:`CornerRecorder` plus the antenna tip's position and whether it touches (tip_x, tip_z m, tip_touch)."""

    def __init__(self):
        super().__init__()
        self.tips = []
        self._tip = None

    def __call__(self, model, data):
        super().__call__(model, data)
        if self._tip is None:
            self._tip = model.geom(ANTENNA_TIP_GEOM).id
        touching = any(self._tip in (c.geom1, c.geom2) for c in data.contact[:data.ncon])
        x, _, z = data.geom_xpos[self._tip]
        self.tips.append((x, z, touching))


def run(mu: float, height: float, seed: int):
    design = dataclasses.replace(preset("paper"), mu=mu)
    config = TrialConfig(design=design, obstacle=Box(height=height), controller="feedback",
                         gait=FIGURE_GAIT, cycles=14, seed=seed, settings=FIGURE_SETTINGS)
    recorder = _TipRecorder()
    result = run_trial(config, observer=recorder)
    rows = recorder.arrays()
    tip = np.array(recorder.tips)
    rows.update(tip_x=tip[:, 0], tip_z=tip[:, 1], tip_touch=tip[:, 2].astype(bool))
    return rows, result


def _first_raise(result) -> tuple[float, float, float]:
    """(time s, Z_max m, commanded head angle rad) of the first decision on the raise branch."""
    log = result.log.arrays()
    raise_ = np.flatnonzero(log["decision"] & (log["branch"] == "raise") & np.isfinite(log["z_max"]))
    best = raise_[np.argmax(log["z_max"][raise_[:4]])] if len(raise_) else None   # its first second
    if best is None:
        return math.nan, math.nan, math.nan
    return float(log["time"][best]), float(log["z_max"][best]), float(log["head_angle"][best])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--height", type=float, default=0.175, help="box height, m (default 0.175)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("docs/figures/friction_first_raise.png"))
    args = parser.parse_args()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from sim.plots import save

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    for mu, colour in zip(FRICTIONS, ("C0", "C3")):
        rows, result = run(mu, args.height, args.seed)
        t = rows["time"]
        t_raise, z_max, angle = _first_raise(result)
        outcome = (f"success at {result.time_to_success:.1f} s" if result.time_to_success is not None
                   else result.outcome)
        label = f"mu = {mu:g}: {outcome}"
        early = t < 8.0
        touch = rows["tip_touch"] & early & (rows["tip_x"] > -0.02) & (rows["tip_x"] < 0.02)
        axes[0].scatter(t[touch], 100 * rows["tip_z"][touch], s=5, color=colour, label=f"mu = {mu:g}: tip on the face")
        axes[0].plot([t_raise], [100 * (z_max + rows["joint_z"][np.searchsorted(t, t_raise)])], "*", ms=12,
                     color=colour, label=f"mu = {mu:g}: Z_max {100 * z_max:.1f} cm over the head joint")
        axes[1].plot(t[early], rows["head_angle"][early], color=colour,
                     label=f"mu = {mu:g}: law {math.degrees(angle):.0f} deg at {t_raise:.1f} s")
        axes[2].plot(t, 100 * rows["lead_z"], color=colour, lw=0.9, label=label)
        face = rows["tip_z"][touch]
        print(f"mu = {mu:g}: {outcome}; the tip touched the face up to {100 * face.max():.1f} cm "
              f"before 8 s; first raise at {t_raise:.2f} s with Z_max = {100 * z_max:.1f} cm, "
              f"head law {math.degrees(angle):.1f} deg; leading corner at most {100 * rows['lead_z'][early].max():.1f} cm")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.set_xlabel("time (s)")
    axes[0].axhline(100 * args.height, color="k", ls=":", lw=1, label=f"top edge {100 * args.height:.1f} cm")
    axes[0].set_ylabel("height (cm)")
    axes[0].set_title("antenna tip on the face, and the first raise's estimate", fontsize=10)
    axes[0].set_xlim(0, 8)
    axes[1].set_ylabel("head joint angle (deg)")
    axes[1].set_title("the head joint in the first 8 s", fontsize=10)
    axes[2].axhline(100 * args.height, color="k", ls=":", lw=1, label="top edge")
    axes[2].set_ylabel("head's leading corner (cm)")
    axes[2].set_title(f"{100 * args.height:.1f} cm box, seed {args.seed}, 14 cycles", fontsize=10)
    for ax in axes:
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    print(f"wrote {save(fig, args.out, dpi=110)}")


if __name__ == "__main__":
    main()
