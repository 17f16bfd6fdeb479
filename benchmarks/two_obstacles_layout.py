"""How much the two obstacles' count depends on what the paper leaves open: the beams, the gap.

The paper covers both boxes "with metal beams to increase the complexity of the task" and
gives neither their friction nor their layout. The preset (``two-boxes``) lays 1 cm high,
3 cm wide beams every 7.5 cm with friction 0.3 (geom priority 2: the beams' friction is the
one the robot's feet feel on them), with the paper's 0.5 m between the boxes. This runs the
reproduction's draws (``climbcap reproduce --trials N``: the same start offsets, headings
and frictions) of the ``two-obstacles`` scenario with the beams' friction set to each of
``--frictions`` and with no beams (bare boxes of the robot's mu), and with the gap set to
each of ``--gaps``, and with the beams laid out as each of ``--beams`` (their height, width
and spacing, at the preset's friction). It prints, per variant and controller, the
successes with a Wilson 95 % interval, the other outcomes and the successes' median time
to cross. The plot (``--out``) shows the success rate against the beams' friction.

    python benchmarks/two_obstacles_layout.py [--trials 120] [--workers 2]
        [--frictions 0.2,0.25,0.3,0.35,0.4,0.5] [--gaps 0.45,0.55,0.6]
        [--beams 0.005x0.03@0.075,0.02x0.03@0.075,0.01x0.03@0.15]
        [--controllers feedback-sim] [--out docs/figures/two_obstacles_layout.png]
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
from collections import Counter

import numpy as np

from sim.obstacles import ObstacleError
from sim.reproduce import FEEDBACK_CONTROLLERS, format_outcomes, paper_outcome, reproduction_configs
from sim.scenarios import scenario
from sim.sweep.stats import wilson_interval
from sim.trial import run_trial

NO_BEAMS = {"beams": False}
"""The variant without beams."""


def with_boxes(config, changes: dict):
    """``config`` with its boxes' fields (:class:`sim.obstacles.TwoBoxes`) changed."""
    return dataclasses.replace(config, obstacle=dataclasses.replace(config.obstacle, **changes))


_BEAM_LAYOUT = ("beam_thickness", "beam_width", "beam_pitch")


def beam_layout(text: str) -> dict:
    """``"THICKNESS x WIDTH @ PITCH"`` (m, e.g. ``"0.02x0.03@0.075"``) as the boxes' beam fields."""
    try:
        size, pitch = text.split("@")
        thickness, width = size.split("x")
        values = [float(v) for v in (thickness, width, pitch)]
    except ValueError:
        raise ValueError(f"a beam layout is THICKNESSxWIDTH@PITCH in m (e.g. 0.02x0.03@0.075), "
                         f"got {text!r}") from None
    return dict(zip(_BEAM_LAYOUT, values))


def label(changes: dict) -> str:
    """A variant in words."""
    if changes == NO_BEAMS:
        return "no beams"
    if set(changes) == set(_BEAM_LAYOUT):
        t, w, p = (100 * changes[k] for k in _BEAM_LAYOUT)
        return f"beams {t:g} cm high, {w:g} cm wide, every {p:g} cm"
    return ", ".join(f"gap {v:g} m" if k == "gap" else f"beams' friction {v:g}" for k, v in changes.items())


def _trial(args):
    """(controller, variant index, the outcome as the reproduction reads it, time to cross)."""
    controller, k, changes, config = args
    r = run_trial(with_boxes(config, changes))
    return controller, k, paper_outcome(scenario("two-obstacles"), {"outcome": r.outcome}), r.time_to_success


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",") if v.strip()]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=120, help="the reproduction's draws (default 120)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--frictions", default="0.2,0.25,0.3,0.35,0.4,0.5",
                        help="comma-separated beam frictions (the preset's is 0.3), run with the no-beams "
                             "variant; empty: neither")
    parser.add_argument("--gaps", default="", help="comma-separated gaps between the boxes, m (the paper's is 0.5)")
    parser.add_argument("--beams", default="",
                        help="comma-separated beam layouts THICKNESSxWIDTH@PITCH, m (the preset's is "
                             "0.01x0.03@0.075), at the preset's friction")
    parser.add_argument("--controllers", default="feedback-sim", help="comma-separated: feedback-sim, feedback")
    parser.add_argument("--out", default=None, help="plot of the frictions (PNG); none if not given")
    args = parser.parse_args(argv)
    frictions, gaps = _floats(args.frictions), _floats(args.gaps)
    try:
        layouts = [beam_layout(v) for v in args.beams.split(",") if v.strip()]
    except ValueError as e:
        parser.error(f"--beams: {e}")
    variants = ([{"beam_friction": f} for f in frictions] + ([NO_BEAMS] if frictions else [])
                + [{"gap": g} for g in gaps] + layouts)
    if not variants:
        parser.error("nothing to run: give --frictions, --gaps or --beams")
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    if not controllers or not set(controllers) <= set(FEEDBACK_CONTROLLERS):
        parser.error(f"--controllers: give one or more of {', '.join(FEEDBACK_CONTROLLERS)}, "
                     f"got {args.controllers!r}")
    configs = {c: reproduction_configs("two-obstacles", args.trials, c) for c in controllers}
    for changes in variants:            # an impossible variant is told here, not from a worker
        try:
            with_boxes(configs[controllers[0]][0], changes)
        except ObstacleError as e:
            parser.error(f"{label(changes)}: {e}")
    jobs = [(c, k, changes, config) for c in controllers for config in configs[c]
            for k, changes in enumerate(variants)]
    with multiprocessing.Pool(args.workers) as pool:
        rows = pool.map(_trial, jobs, chunksize=1)
    print(f"two obstacles, the reproduction's {args.trials} draws:")
    print("| variant | controller | successes | Wilson 95 % | outcomes | median time to cross |")
    print("|---|---|---|---|---|---|")
    rates = {}
    for c in controllers:
        for k, changes in enumerate(variants):
            mine = [r for r in rows if r[0] == c and r[1] == k]
            times = [r[3] for r in mine if r[2] == "success"]
            lo, hi = wilson_interval(len(times), len(mine))
            rates[(c, label(changes))] = (len(times) / len(mine), lo, hi)
            outcomes = format_outcomes(Counter(r[2] for r in mine))
            median = f"{np.median(times):.1f} s" if times else "n/a"
            print(f"| {label(changes)} | {c} | {len(times)} / {len(mine)} | {100 * lo:.0f} to {100 * hi:.0f} % "
                  f"| {outcomes} | {median} |")
    if args.out and frictions:
        _plot(rates, controllers, frictions, args.out, args.trials)


def _plot(rates, controllers, frictions, out, trials) -> None:
    """Successes against the beams' friction, and the no-beams variant as a dotted line
    (``rates`` by controller and :func:`label`)."""
    import matplotlib.pyplot as plt

    from sim.plots import save
    fig, ax = plt.subplots(figsize=(5, 3.4))
    for n, c in enumerate(controllers):
        p, lo, hi = (np.array([rates[(c, label({"beam_friction": f}))][i] for f in frictions]) for i in range(3))
        shift = 0.004 * (n - (len(controllers) - 1) / 2)
        line = ax.errorbar(np.array(frictions) + shift, 100 * p, yerr=[100 * (p - lo), 100 * (hi - p)],
                           marker="o", capsize=3, label=c)
        ax.axhline(100 * rates[(c, label(NO_BEAMS))][0], color=line[0].get_color(), ls=":", lw=1,
                   label=f"{c}, no beams")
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
