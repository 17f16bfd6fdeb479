"""Where the two-obstacle runs are lost: the gap between the boxes, and the heading.

Runs the ``two-obstacles`` scenario's randomized draws (the seeds of ``climbcap sim
--scenario two-obstacles --randomize --seed N``, not the reproduction's) and reports, per
draw, the outcome, when the head joint left the first box (x > 0.45 m), when it got within
15 cm of the second box's face (x > 0.80 m), whether and when it got onto the second
box's top, and the robot's heading (centre to head joint) as it reached 0.80 m. The plot
shows the head joint's x and the heading against time, one line per draw, coloured by
outcome. ``--gaps`` repeats the draws with other gaps between the boxes (the paper's is
0.5 m) and prints the successes per gap (no plot).

    python benchmarks/two_obstacles_gap.py [--controller feedback-sim] [--seeds 20] [--workers 2]
        [--gaps 0.35,0.45,0.5,0.55,0.75,1.0] [--out docs/figures/two_obstacles_gap.png]
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
from pathlib import Path

import numpy as np

from climbcap.gait import PAPER_GAIT
from climbcap.presets import preset
from sim.obstacles import parse_obstacle
from sim.plots import save
from sim.scenarios import scenario
from sim.trial import run_trial

FIRST_FAR_EDGE = 0.45
"""x of the first box's far edge, m (both boxes are 45 cm deep; the first starts at 0)."""
APPROACH = 0.15
"""How far before the second box's face the heading is read, m (x = 0.80 m with the 0.5 m gap)."""
ON_TOP = 0.16
"""Head-joint height, m, above which a head joint over the second box (13 cm) is on its top."""


def run_draw(controller: str, seed: int, gap: float | None = None) -> dict:
    """One randomized draw: its outcome and the head joint's path (see module docs)."""
    config = scenario("two-obstacles").trial(preset("paper"), PAPER_GAIT, seed, randomize=True)
    config = dataclasses.replace(config, controller=controller)
    if gap is not None:
        config = dataclasses.replace(config, obstacle=parse_obstacle(f"two-boxes:gap={gap!r}"))
    result = run_trial(config)
    series = result.series
    head, centre, time = series.head, series.centre, series.time
    second_near = FIRST_FAR_EDGE + (0.5 if gap is None else gap)
    on_second = ((head[:, 0] > second_near) & (head[:, 0] < second_near + 0.45)
                 & (np.abs(head[:, 1]) < result.half_width) & (head[:, 2] > ON_TOP))
    heading = np.degrees(np.arctan2(head[:, 1] - centre[:, 1], head[:, 0] - centre[:, 0]))

    def first(mask):
        return float(time[np.argmax(mask)]) if mask.any() else None

    near = head[:, 0] > second_near - APPROACH
    return {"seed": seed, "outcome": result.outcome, "time": time, "x": head[:, 0], "heading": heading,
            "left_first": first(head[:, 0] > FIRST_FAR_EDGE), "near_second": first(near),
            "on_second": first(on_second),
            "heading_near": float(heading[np.argmax(near)]) if near.any() else None}


def _job(args):
    return run_draw(*args)


def _fmt(v, unit="s"):
    return "-" if v is None else f"{v:.1f} {unit}".rstrip()


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controller", default="feedback-sim", help="controller (default feedback-sim)")
    parser.add_argument("--seeds", type=int, default=20, help="draws 0 .. N-1 (default 20)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--gaps", default=None, help="comma-separated gaps, m: print successes per gap instead")
    parser.add_argument("--out", type=Path, default=Path("docs/figures/two_obstacles_gap.png"))
    args = parser.parse_args(argv)
    with multiprocessing.Pool(args.workers) as pool:
        if args.gaps:
            gaps = [float(g) for g in args.gaps.split(",")]
            runs = pool.map(_job, [(args.controller, s, g) for g in gaps for s in range(args.seeds)], chunksize=1)
            print(f"| gap | successes of {args.seeds} ({args.controller}) |")
            print("|---|---|")
            for i, g in enumerate(gaps):
                chunk = runs[i * args.seeds:(i + 1) * args.seeds]
                print(f"| {g:g} m | {sum(r['outcome'] == 'success' for r in chunk)} |")
            return
        runs = pool.map(_job, [(args.controller, s) for s in range(args.seeds)], chunksize=1)

    print(f"two obstacles, {args.controller}, draws 0-{args.seeds - 1}:")
    print("| draw | outcome | head past the first box | within 15 cm of the second | on the second | heading there |")
    print("|---|---|---|---|---|---|")
    for r in runs:
        print(f"| {r['seed']} | {r['outcome']} | {_fmt(r['left_first'])} | {_fmt(r['near_second'])} | "
              f"{_fmt(r['on_second'])} | {_fmt(r['heading_near'], 'deg')} |")
    counts = {o: sum(r["outcome"] == o for r in runs) for o in sorted({r["outcome"] for r in runs})}
    print("outcomes:", ", ".join(f"{o} {n}" for o, n in counts.items()))

    import matplotlib.pyplot as plt
    colours = {"success": "tab:green", "detour": "tab:red", "side-exit": "tab:pink", "timeout": "tab:orange", "stuck": "tab:purple"}
    fig, (ax_x, ax_h) = plt.subplots(2, 1, figsize=(7.0, 6.0), sharex=True)
    for r in runs:
        c = colours.get(r["outcome"], "grey")
        ax_x.plot(r["time"], r["x"], color=c, lw=0.8)
        ax_h.plot(r["time"], r["heading"], color=c, lw=0.8)
    for x, label in ((0.0, "first box"), (FIRST_FAR_EDGE, None), (0.95, "second box"), (1.40, None)):
        ax_x.axhline(x, color="k", lw=0.5, ls=":")
        if label:
            ax_x.text(1.0, x + 0.02, label, fontsize=7)
    ax_x.axhspan(FIRST_FAR_EDGE, 0.95, color="0.9", zorder=0)
    ax_x.set_ylim(-0.4, 1.6)
    ax_x.set_ylabel("head joint x, m")
    ax_h.set_ylabel("heading (centre to head), deg")
    ax_h.set_xlabel("time, s")
    ax_h.set_ylim(-90, 90)
    for o, c in colours.items():
        if o in counts:
            ax_x.plot([], [], color=c, label=f"{o} ({counts[o]})")
    ax_x.legend(fontsize=7, loc="lower right")
    ax_x.set_title(f"two obstacles, {args.controller}, {args.seeds} draws: the gap (shaded) and the heading",
                   fontsize=9)
    fig.tight_layout()
    print(f"wrote {save(fig, args.out, dpi=110)}")


if __name__ == "__main__":
    main()
