"""Why ``feedback-sim`` walks without the horizontal body wave (Theta_body).

Two measurements (docs/sim_model.md, "The horizontal body wave"):

1. Flat ground: the centre's speed (m per gait cycle, a line fitted from the second
   cycle on, 12 cycles, seed 0) of the feedback controller and of the open loop with and
   without the vertical wave, at Theta_body = 0, 5, 10 (the paper's pi/18) and 20 deg.
2. The reproduction's draws (``climbcap reproduce --trials N --feedback feedback-sim``:
   the same start offsets, headings, frictions and obstacle layouts) of the named
   scenarios, run with ``feedback-sim`` as it is (no body wave) and with the paper's wave
   put back (``FeedbackConfig.body_wave=True``, every other choice the same): successes,
   the other outcomes (as the reproduction reads them: on the pile, an exit whose head
   never went over the summit is not a success), and the successes' median time to cross.

    python benchmarks/body_wave.py [--trials 40] [--workers 2]
        [--scenarios two-obstacles,pipe] [--no-flat]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import multiprocessing
from collections import Counter

import numpy as np

from climbcap.gait import PAPER_GAIT
from climbcap.presets import preset
from controller import FeedbackController, sim_feedback_config
from sim.reproduce import format_outcomes, reproduction_configs
from sim.trial import TrialConfig, run_trial

FLAT_AMPLITUDES_DEG = (0.0, 5.0, 10.0, 20.0)
FLAT_CONTROLLERS = ("feedback", "open-loop", "open-loop-flat")


def flat_speed(controller: str, amplitude_deg: float) -> float:
    """The centre's speed on flat ground, m per cycle (12 cycles, seed 0, fit from cycle 2)."""
    gait = PAPER_GAIT.replace(body_amplitude=math.radians(amplitude_deg))
    result = run_trial(TrialConfig(design=preset("paper"), obstacle=None, controller=controller, gait=gait,
                                   cycles=12, seed=0))
    time, x = result.series.time, result.series.centre[:, 0]
    late = time >= 2 * gait.period
    return float(np.polyfit(time[late], x[late], 1)[0] * gait.period)


def run_with_wave(config: TrialConfig, body_wave: bool):
    """One trial with ``feedback-sim``'s configuration, its body wave as given."""
    feedback = dataclasses.replace(sim_feedback_config(config.design), body_wave=body_wave)
    return run_trial(config, controller=FeedbackController(config.design, config.gait, feedback))


def _trial(args):
    """(scenario, body wave, the outcome as the reproduction reads it, time to cross)."""
    from sim.reproduce import paper_outcome
    from sim.scenarios import scenario
    name, config, body_wave = args
    r = run_with_wave(config, body_wave)
    outcome = paper_outcome(scenario(name), {"outcome": r.outcome, "summit_time": r.summit_time,
                                             "summit_height": r.summit_height})
    return name, body_wave, outcome, r.time_to_success


def _flat(args):
    return args, flat_speed(*args)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=40, help="the reproduction's draws per scenario (default 40)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scenarios", default="two-obstacles,pipe", help="comma-separated scenario names")
    parser.add_argument("--no-flat", action="store_true", help="skip the flat-ground speeds")
    args = parser.parse_args(argv)
    names = [n.strip() for n in args.scenarios.split(",") if n.strip()]
    with multiprocessing.Pool(args.workers) as pool:
        if not args.no_flat:
            speeds = dict(pool.map(_flat, [(c, a) for c in FLAT_CONTROLLERS for a in FLAT_AMPLITUDES_DEG]))
            print("flat ground, m per cycle, by Theta_body:")
            print("| controller | " + " | ".join(f"{a:g} deg" for a in FLAT_AMPLITUDES_DEG) + " |")
            print("|---|" + "---|" * len(FLAT_AMPLITUDES_DEG))
            for c in FLAT_CONTROLLERS:
                print(f"| {c} | " + " | ".join(f"{speeds[(c, a)]:.3f}" for a in FLAT_AMPLITUDES_DEG) + " |")
            print()
        jobs = [(n, config, wave) for n in names for config in reproduction_configs(n, args.trials, "feedback-sim")
                for wave in (True, False)]
        rows = pool.map(_trial, jobs, chunksize=1)
    print(f"the reproduction's {args.trials} draws, feedback-sim with and without the paper's body wave:")
    print("| scenario | body wave | successes | outcomes | median time to cross |")
    print("|---|---|---|---|---|")
    for n in names:
        for wave in (True, False):
            mine = [r for r in rows if r[0] == n and r[1] == wave]
            times = [r[3] for r in mine if r[2] == "success"]
            outcomes = format_outcomes(Counter(r[2] for r in mine))
            median = f"{np.median(times):.1f} s" if times else "n/a"
            print(f"| {n} | {'pi/18 (the paper)' if wave else 'none (feedback-sim)'} | {len(times)} / {len(mine)} "
                  f"| {outcomes} | {median} |")


if __name__ == "__main__":
    main()
