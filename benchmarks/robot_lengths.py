"""Why the limit check's 8-segment robot climbs nothing: with the paper's vertical wave
it makes no headway, as a plot.

The limit check (``docs/limit_check.toml``) runs the feedback controller on the preset
with 4, 5 and 8 segments. This script runs the same controller on flat ground for
``--cycles`` gait cycles (seed 0, no obstacle) for each length, with the paper's vertical
wave (A_v = pi/9) and without it (A_v = 0), and draws the head joint's forward travel
against time: a robot that stands still or walks backward never reaches the box. It
prints the speed of each run (the robot's centre, m per cycle).

    python benchmarks/robot_lengths.py [--segments 4 5 8] [--cycles 5] [--out docs/figures/robot_lengths.png]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from climbcap.gait import PAPER_GAIT
from climbcap.presets import preset
from sim.plots import save
from sim.trial import TrialConfig, run_trial


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--segments", type=int, nargs="+", default=[4, 5, 8])
    parser.add_argument("--cycles", type=float, default=5.0)
    parser.add_argument("--out", type=Path, default=Path("docs/figures/robot_lengths.png"))
    args = parser.parse_args()

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    waves = {"A_v = pi/9 (the paper's)": PAPER_GAIT.vertical_amplitude, "A_v = 0": 0.0}
    fig, axes = plt.subplots(1, len(waves), figsize=(9, 3.4), sharey=True)
    print(f"{'segments':>8} {'A_v (rad)':>10} {'m per cycle':>12}")
    for ax, (label, amplitude) in zip(axes, waves.items()):
        gait = PAPER_GAIT.replace(vertical_amplitude=amplitude)
        for n in args.segments:
            design = dataclasses.replace(preset("paper"), n_segments=n)
            trial = run_trial(TrialConfig(design, None, controller="feedback", gait=gait, cycles=args.cycles))
            t, x = trial.series.time, trial.series.head[:, 0] - trial.series.head[0, 0]
            ax.plot(t, x, label=f"{n} segments (centre {trial.speed():+.3f} m/cycle)")
            print(f"{n:8d} {amplitude:10.3f} {trial.speed():12.3f}")
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_title(f"feedback controller, flat ground, {label}", fontsize=9)
        ax.set_xlabel("time (s)")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("head joint forward travel (m)")
    fig.tight_layout()
    print(f"wrote {save(fig, args.out, dpi=110)}")


if __name__ == "__main__":
    main()
