"""The assumption behind the friction bound b2, put to the simulated robot: on an incline,
at what slope does it stop?

The paper's b2, H' = sin(0.8 atan mu) L, comes from the robot pictured on an inclined
plane: its forward motion stops once the slope exceeds 80 % of the friction angle,
0.8 atan mu. This script walks the simulated robot on flat ground with gravity tilted by
alpha (an incline of alpha, uphill toward +x; the contacts do not know the difference)
and measures its mean speed up the incline over gait cycles 2 to N. The stall angle is
where that speed crosses zero (linear interpolation between the grid's slopes). It is
reported as a fraction of the friction angle atan mu, beside the paper's 0.8, for each
controller and mu, and plotted as speed against slope.

    python benchmarks/incline_stall.py [--mu 0.3,0.5,0.7,0.9] [--controllers feedback,open-loop]
        [--cycles 5] [--step 1.25] [--workers 2] [--out docs/figures/incline_stall.png]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import multiprocessing
from pathlib import Path

import numpy as np

from climbcap.bounds import GRAVITY
from climbcap.gait import PAPER_GAIT
from climbcap.presets import preset
from sim.plots import save
from sim.trial import TrialConfig, TrialWorld, make_controller


def incline_speed(controller: str, mu: float, slope_deg: float, cycles: float = 5.0, seed: int = 0) -> float:
    """Mean speed of the preset robot up an incline of ``slope_deg`` at friction ``mu``
    under ``controller``, over gait cycles 2 to ``cycles``, m/s (negative: it slides back)."""
    design = dataclasses.replace(preset("paper"), mu=mu)
    config = TrialConfig(design, None, controller=controller, gait=PAPER_GAIT, cycles=cycles, seed=seed)
    world = TrialWorld(config)
    slope = math.radians(slope_deg)
    world.model.opt.gravity[:] = (-GRAVITY * math.sin(slope), 0.0, -GRAVITY * math.cos(slope))
    brain = make_controller(controller, design, config.gait)
    for _ in range(world.ticks):
        world.plant.write(brain.update(world.plant.read()))
        if world.step():          # on a steep incline the robot can slide off faster than the
            break                 # runaway check allows: the speed is then that of the slide
    time, x = world.times, world.centres[:, 0]
    kept = time >= min(PAPER_GAIT.period, 0.5 * time[-1])
    return float((x[kept][-1] - x[kept][0]) / (time[kept][-1] - time[kept][0]))


def stall_angle(slopes, speeds) -> float | None:
    """First slope, deg, where the speed crosses from positive to zero or below (linear
    interpolation); None if it never does on the grid."""
    for (a0, v0), (a1, v1) in zip(zip(slopes, speeds), zip(slopes[1:], speeds[1:])):
        if v0 > 0.0 >= v1:
            return a0 + (a1 - a0) * v0 / (v0 - v1)
    return None


def _job(args):
    return args, incline_speed(*args)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mu", default="0.3,0.5,0.7,0.9", help="comma-separated friction coefficients")
    parser.add_argument("--controllers", default="feedback,open-loop", help="comma-separated controllers")
    parser.add_argument("--cycles", type=float, default=5.0, help="gait cycles per run (default 5)")
    parser.add_argument("--step", type=float, default=1.25, help="slope grid step, deg (default 1.25)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("docs/figures/incline_stall.png"))
    args = parser.parse_args(argv)
    mus = [float(m) for m in args.mu.split(",")]
    controllers = args.controllers.split(",")
    grid = {mu: list(np.arange(0.0, min(45.0, math.degrees(math.atan(mu)) + 5.0) + 1e-9, args.step)) for mu in mus}
    jobs = [(c, mu, float(a), args.cycles) for c in controllers for mu in mus for a in grid[mu]]
    with multiprocessing.Pool(args.workers) as pool:
        speeds = dict(pool.map(_job, jobs))

    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(controllers), figsize=(4.6 * len(controllers), 3.6), sharey=True, squeeze=False)
    print(f"stall slope on an incline ({args.cycles:g} cycles, speed over cycles 2-{args.cycles:g}):")
    print("| controller | mu | atan mu | paper: 0.8 atan mu | simulated stall | stall / atan mu |")
    print("|---|---|---|---|---|---|")
    for ax, c in zip(axes[0], controllers):
        for mu in mus:
            slopes = grid[mu]
            v = [speeds[(c, mu, float(a), args.cycles)] for a in slopes]
            stall = stall_angle(slopes, v)
            friction_angle = math.degrees(math.atan(mu))
            line, = ax.plot(slopes, 100 * np.array(v), marker=".", label=f"mu {mu:g}")
            ax.axvline(0.8 * friction_angle, color=line.get_color(), ls="--", lw=0.8)
            if stall is not None:
                ax.plot([stall], [0.0], marker="x", ms=8, color=line.get_color())
            text = "none on the grid" if stall is None else f"{stall:.1f} deg"
            ratio = "" if stall is None else f"{stall / friction_angle:.2f}"
            print(f"| {c} | {mu:g} | {friction_angle:.1f} deg | {0.8 * friction_angle:.1f} deg | {text} | {ratio} |")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_ylim(-4.0, 8.0)                      # the crossings; past them the robot slides off
        ax.set_title(f"{c}: x = stall, dashed = the paper's 0.8 atan mu", fontsize=8)
        ax.set_xlabel("incline, deg")
    axes[0][0].set_ylabel("speed up the incline, cm/s")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    print(f"wrote {save(fig, args.out, dpi=110)}")


if __name__ == "__main__":
    main()
