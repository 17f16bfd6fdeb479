"""Open-loop reproduction of the paper's section IV-A in the simulator.

Box heights with and without the vertical wave, each over ``--seeds`` seeds with a
small random start offset (+/- 2 cm) and heading (+/- 3 deg), 10 gait cycles, the
paper preset. Prints one row per case and the success counts; ``--json`` writes them.

    python benchmarks/reproduce_open_loop.py --seeds 5 --workers 2
"""

from __future__ import annotations

import argparse
import json
import math
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

CASES = [
    # (label, controller, A_v, box height m, paper's result)
    ("no vertical wave", "open-loop-flat", 0.0, 0.05, "passes"),
    ("no vertical wave", "open-loop-flat", 0.0, 0.10, "stuck after two segments"),
    ("vertical wave pi/9", "open-loop", math.pi / 9, 0.05, "passes"),
    ("vertical wave pi/9", "open-loop", math.pi / 9, 0.10, "passes"),
    ("vertical wave 2pi/9", "open-loop", 2 * math.pi / 9, 0.10, "passes"),
    ("vertical wave 2pi/9", "open-loop", 2 * math.pi / 9, 0.15, "fully blocked"),
]


def _trial(args):
    label, controller, av, height, seed, cycles = args
    from climbcap.gait import PAPER_GAIT
    from climbcap.presets import preset
    from sim.obstacles import Box
    from sim.trial import TrialConfig, run_trial
    rng = np.random.default_rng(1000 + seed)
    config = TrialConfig(preset("paper"), Box(height=height), controller=controller,
                         gait=PAPER_GAIT.replace(vertical_amplitude=av), cycles=cycles, seed=seed,
                         start_offset=float(rng.uniform(-0.02, 0.02)),
                         yaw=float(rng.uniform(-1, 1) * math.radians(3)))
    r = run_trial(config)
    return dict(label=label, controller=controller, A_v=av, height=height, seed=seed, outcome=r.outcome,
                time_to_success=r.time_to_success, max_head_height=r.max_head_height(),
                head_x=float(r.series.head[-1, 0]), far_x=r.far_x)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--cycles", type=float, default=10.0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--json", metavar="PATH")
    a = p.parse_args(argv)
    jobs = [(label, c, av, h, s, a.cycles) for (label, c, av, h, _) in CASES for s in range(a.seeds)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(a.workers) as pool:
        rows = list(pool.map(_trial, jobs))
    print(f"{len(rows)} trials in {time.perf_counter() - t0:.0f} s on {a.workers} workers\n")
    print(f"{'case':22} {'box':>6}  {'paper':26} {'sim successes':>14}  outcomes (final head x - far edge, m)")
    for label, c, av, h, paper in CASES:
        mine = [r for r in rows if r["label"] == label and r["height"] == h]
        wins = sum(r["outcome"] == "success" for r in mine)
        detail = ", ".join(f"{r['outcome']}" + ("" if r["outcome"] == "success" else f" ({r['head_x'] - r['far_x']:+.2f})")
                           for r in mine)
        print(f"{label:22} {100 * h:4.0f}cm  {paper:26} {wins:>8} / {len(mine)}  {detail}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
