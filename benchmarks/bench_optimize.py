"""Gait optimization (CasADi + IPOPT) vs a dense grid search with Pinocchio numerics.

Both maximize H_max for the paper's robot over A_v and Theta_leg (A_v <= 2 pi/9, Theta_leg
within the shoulder's range), with the static stability margin >= ``--margin`` at every
sampled phase. The grid evaluates :func:`climbcap.bounds.analyze` (Pinocchio) at every
point of a ``--resolution`` degree grid and keeps the best feasible one; the optimizer
is :func:`climbcap.optimize.optimize_gait`, timed cold (first call: building the CasADi
functions and IPOPT problem) and warm (median of ``--repeat`` calls). Both run in this
process, one after the other.

    python benchmarks/bench_optimize.py [--resolution 0.25] [--margin 0.02] [--json out.json]

Targets (issue 7): the optimum within 0.5 % of the grid's H_max and within the grid's
resolution in the variables; the solve >= 50x faster than the grid; solve < 1 s.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time

import numpy as np

from climbcap import PAPER_GAIT
from climbcap.bounds import analyze
from climbcap.optimize import PAPER_VERTICAL_LIMIT, optimize_gait
from climbcap.presets import preset


def grid_search(design, margin: float, resolution_deg: float):
    """(best H_max, A_v, Theta_leg, evaluations, seconds) over the grid."""
    step = math.radians(resolution_deg)
    a_values = np.arange(0.0, PAPER_VERTICAL_LIMIT + 1e-12, step)
    t_values = np.arange(0.0, design.limits.shoulder[1] + 1e-12, step)
    best = (-math.inf, math.nan, math.nan)
    start = time.perf_counter()
    for a in a_values:
        for t in t_values:
            report = analyze(design, PAPER_GAIT.replace(vertical_amplitude=float(a),
                                                        leg_amplitude=float(t)))
            if report.stability.min_margin >= margin and report.bounds.H_max > best[0]:
                best = (report.bounds.H_max, float(a), float(t))
    return (*best, len(a_values) * len(t_values), time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--resolution", type=float, default=0.25, help="grid step, deg")
    parser.add_argument("--margin", type=float, default=0.02, help="required margin, m")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--json", help="write the figures to this file")
    args = parser.parse_args()
    design = preset("paper")

    t0 = time.perf_counter()
    result = optimize_gait(design, margin=args.margin)
    cold = time.perf_counter() - t0
    warm = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        result = optimize_gait(design, margin=args.margin)
        warm.append(time.perf_counter() - t0)
    solve = statistics.median(warm)
    H_grid, a_grid, t_grid, n_grid, grid_time = grid_search(design, args.margin, args.resolution)

    a_opt, t_opt = result.x["vertical_amplitude"], result.x["leg_amplitude"]
    step = math.radians(args.resolution)
    figures = {
        "margin_m": args.margin, "resolution_deg": args.resolution,
        "optimizer": {"status": result.status, "H_max_m": result.H_max,
                      "A_v_deg": math.degrees(a_opt), "Theta_leg_deg": math.degrees(t_opt),
                      "min_margin_m": result.min_margin, "iterations": result.iterations,
                      "ipopt_solves": result.solves, "cold_s": cold, "warm_median_s": solve},
        "grid": {"H_max_m": H_grid, "A_v_deg": math.degrees(a_grid),
                 "Theta_leg_deg": math.degrees(t_grid), "evaluations": n_grid, "seconds": grid_time},
        "H_max_gap_percent": 100 * (H_grid - result.H_max) / H_grid,
        "distance_in_grid_steps": max(abs(a_opt - a_grid), abs(t_opt - t_grid)) / step,
        "speedup_warm": grid_time / solve, "speedup_cold": grid_time / cold,
    }
    print(f"preset, vary A_v and Theta_leg, margin >= {100 * args.margin:.1f} cm")
    print(f"  optimizer: {result.status}, H_max {100 * result.H_max:.3f} cm at A_v "
          f"{math.degrees(a_opt):.2f} deg, Theta_leg {math.degrees(t_opt):.2f} deg "
          f"(margin {100 * result.min_margin:.2f} cm); {result.solves} IPOPT solves, "
          f"{result.iterations} iterations")
    print(f"             cold {cold:.3f} s, warm {solve:.3f} s (median of {args.repeat})")
    print(f"  grid {args.resolution:g} deg: H_max {100 * H_grid:.3f} cm at A_v "
          f"{math.degrees(a_grid):.2f} deg, Theta_leg {math.degrees(t_grid):.2f} deg; "
          f"{n_grid} Pinocchio evaluations in {grid_time:.1f} s")
    print(f"  H_max gap {figures['H_max_gap_percent']:+.3f} % of the grid's (negative: the "
          f"optimizer is higher), {figures['distance_in_grid_steps']:.2f} grid steps apart")
    print(f"  speed-up {figures['speedup_warm']:.0f}x warm, {figures['speedup_cold']:.0f}x cold "
          f"(targets: gap <= 0.5 %, <= 1 step, >= 50x, solve < 1 s)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(figures, fh, indent=2)


if __name__ == "__main__":
    main()
