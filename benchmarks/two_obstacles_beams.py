"""How much the two obstacles' count depends on the metal beams, which the paper does not size.

The paper covers both boxes "with metal beams to increase the complexity of the task" and
gives neither their friction nor their layout. The preset (``two-boxes``) lays 1 cm high,
3 cm wide beams every 7.5 cm with friction 0.3 (geom priority 2: the beams' friction is the
one the robot's feet feel on them). This runs the reproduction's draws (``climbcap
reproduce --trials N``: the same start offsets, headings and frictions) of the
``two-obstacles`` scenario with the beams' friction set to each of ``--frictions`` and
with no beams (bare boxes of the robot's mu), and prints, per variant and controller, the
successes with a Wilson 95 % interval, the other outcomes and the successes' median time
to cross. The plot (``--out``) shows the success rate against the beams' friction.

    python benchmarks/two_obstacles_beams.py [--trials 120] [--workers 2]
        [--frictions 0.2,0.25,0.3,0.35,0.4,0.5] [--controllers feedback-sim]
        [--out docs/figures/two_obstacles_beams.png]
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
from collections import Counter

import numpy as np

from sim.reproduce import paper_outcome, reproduction_configs
from sim.scenarios import scenario
from sim.sweep.stats import wilson_interval
from sim.trial import run_trial

NO_BEAMS = None
"""The variant without beams (in place of a friction)."""


def with_beams(config, friction):
    """``config`` with its boxes' beams at ``friction`` (:data:`NO_BEAMS`: no beams)."""
    boxes = config.obstacle
    boxes = (dataclasses.replace(boxes, beams=False) if friction is NO_BEAMS
             else dataclasses.replace(boxes, beam_friction=friction))
    return dataclasses.replace(config, obstacle=boxes)


def _trial(args):
    """(controller, beams' friction, the outcome as the reproduction reads it, time to cross)."""
    controller, friction, config = args
    r = run_trial(with_beams(config, friction))
    return controller, friction, paper_outcome(scenario("two-obstacles"), {"outcome": r.outcome}), r.time_to_success


def _label(friction) -> str:
    return "no beams" if friction is NO_BEAMS else f"{friction:g}"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=120, help="the reproduction's draws (default 120)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--frictions", default="0.2,0.25,0.3,0.35,0.4,0.5",
                        help="comma-separated beam frictions (the preset's is 0.3)")
    parser.add_argument("--controllers", default="feedback-sim", help="comma-separated: feedback-sim, feedback")
    parser.add_argument("--out", default=None, help="plot file (PNG); none if not given")
    args = parser.parse_args(argv)
    frictions = [float(f) for f in args.frictions.split(",") if f.strip()] + [NO_BEAMS]
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    jobs = [(c, f, config) for c in controllers for config in reproduction_configs("two-obstacles", args.trials, c)
            for f in frictions]
    with multiprocessing.Pool(args.workers) as pool:
        rows = pool.map(_trial, jobs, chunksize=1)
    print(f"two obstacles, the reproduction's {args.trials} draws, by the beams' friction:")
    print("| beams' friction | controller | successes | Wilson 95 % | outcomes | median time to cross |")
    print("|---|---|---|---|---|---|")
    rates = {}
    for c in controllers:
        for f in frictions:
            mine = [r for r in rows if r[0] == c and r[1] == f]
            times = [r[3] for r in mine if r[2] == "success"]
            lo, hi = wilson_interval(len(times), len(mine))
            rates[(c, f)] = (len(times) / len(mine), lo, hi)
            outcomes = ", ".join(f"{k} {v}" for k, v in Counter(r[2] for r in mine).most_common())
            median = f"{np.median(times):.1f} s" if times else "n/a"
            print(f"| {_label(f)} | {c} | {len(times)} / {len(mine)} | {100 * lo:.0f} to {100 * hi:.0f} % "
                  f"| {outcomes} | {median} |")
    if args.out:
        _plot(rates, controllers, [f for f in frictions if f is not NO_BEAMS], args.out, args.trials)


def _plot(rates, controllers, frictions, out, trials) -> None:
    import matplotlib.pyplot as plt

    from sim.plots import save
    fig, ax = plt.subplots(figsize=(5, 3.4))
    for k, c in enumerate(controllers):
        p, lo, hi = (np.array([rates[(c, f)][i] for f in frictions]) for i in range(3))
        shift = 0.004 * (k - (len(controllers) - 1) / 2)
        line = ax.errorbar(np.array(frictions) + shift, 100 * p, yerr=[100 * (p - lo), 100 * (hi - p)],
                           marker="o", capsize=3, label=c)
        bare = rates[(c, NO_BEAMS)][0]
        ax.axhline(100 * bare, color=line[0].get_color(), ls=":", lw=1, label=f"{c}, no beams")
    ax.axhline(80, color="k", ls="--", lw=0.8, label="4 of 5 (the issue's bar)")
    ax.axvline(0.3, color="0.6", lw=0.8)
    ax.set_xlabel("the beams' friction (the preset: 0.3)")
    ax.set_ylabel("successes, % (Wilson 95 %)")
    ax.set_ylim(0, 100)
    ax.set_title(f"two obstacles: the reproduction's {trials} draws", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    print(f"plot: {save(fig, out)}")


if __name__ == "__main__":
    main()
